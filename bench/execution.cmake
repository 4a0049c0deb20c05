# Execution benchmark (plain program printing Markdown tables; results in RESULTS.md).
add_executable(roar_bench_execution execution_bench.cc)
target_link_libraries(roar_bench_execution PRIVATE roar::options roar::exec roar::common)
target_compile_definitions(roar_bench_execution PRIVATE
  ROAR_EXEC_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data/exec")

# Video benchmark: an execution filmed (render + encode) against the same without a video.
add_executable(roar-bench-video video_bench.cc)
target_link_libraries(roar-bench-video PRIVATE roar::options roar::exec roar::common absl::strings)
target_compile_definitions(roar-bench-video PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Benchmarks; each program measures ROAR side by side with its baseline.

# roar-bench-learners: both learners on planted synthetic tensors next to a
# dense SVD and a full-kernel dual solve (writes the table in RESULTS.md).
add_executable(roar-bench-learners learners_bench.cc)
target_link_libraries(roar-bench-learners PRIVATE roar::options roar::learners roar::common
                      absl::strings)

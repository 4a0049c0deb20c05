# The PDDL planner benchmark (results in bench/RESULTS.md, section Planner).
add_executable(roar-planner-bench
  planner_bench.cc
  "${PROJECT_SOURCE_DIR}/tests/planner/pddl_generators.cc")
target_include_directories(roar-planner-bench PRIVATE "${PROJECT_SOURCE_DIR}/tests/planner")
target_compile_definitions(roar-planner-bench PRIVATE
  ROAR_PDDL_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/pddl")
target_link_libraries(roar-planner-bench PRIVATE roar::options roar::planner roar::common)

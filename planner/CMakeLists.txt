# roar::planner: a general PDDL planner (parser, grounding, search algorithms,
# heuristics, plan validation, problem edits). Depends on roar::common only.
add_library(roar_planner STATIC
  src/add_heuristic.cc
  src/ast.cc
  src/astar_search.cc
  src/blind_heuristic.cc
  src/ff_heuristic.cc
  src/gbfs_search.cc
  src/grounding.cc
  src/hmax_heuristic.cc
  src/lama_search.cc
  src/landmarks.cc
  src/limits.cc
  src/lmcut_heuristic.cc
  src/normalize.cc
  src/parser.cc
  src/plan_improvement.cc
  src/plan.cc
  src/planner.cc
  src/problem_edit.cc
  src/registry.cc
  src/relaxation.cc
  src/search_common.cc
  src/symmetry.cc
  src/validator.cc
)
target_include_directories(roar_planner
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_planner
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options absl::strings)
set_target_properties(roar_planner PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Search algorithms and heuristics register themselves by name in their own
# .cc; consumers link the whole archive so that no registration is dropped.
add_library(roar_planner_whole INTERFACE)
target_link_libraries(roar_planner_whole INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,roar_planner>")
add_library(roar::planner ALIAS roar_planner_whole)

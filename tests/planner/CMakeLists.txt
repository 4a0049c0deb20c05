# Tests of the PDDL planner (planner/src/): only the core fixture, no server or client.
set(ROAR_PDDL_TEST_DATA "${PROJECT_SOURCE_DIR}/tests/data/pddl")

function(roar_planner_test name source)
  roar_test(${name} CORE SOURCES ${source} ${ARGN} DEPENDS roar::planner
            INCLUDES "${PROJECT_SOURCE_DIR}/planner/src" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE ROAR_PDDL_DATA_DIR="${ROAR_PDDL_TEST_DATA}")
endfunction()

roar_planner_test(planner_parser_test parser_test.cc)
roar_planner_test(planner_grounding_test grounding_test.cc)
roar_planner_test(planner_search_test search_test.cc pddl_generators.cc)
roar_planner_test(planner_symmetry_test symmetry_test.cc pddl_generators.cc)
roar_planner_test(planner_landmarks_test landmarks_test.cc pddl_generators.cc)
roar_planner_test(planner_lmcut_heuristic_test lmcut_heuristic_test.cc pddl_generators.cc)
roar_planner_test(planner_state_registry_test state_registry_test.cc)
roar_planner_test(planner_validator_test validator_test.cc)
roar_planner_test(planner_plan_test plan_test.cc)
roar_planner_test(planner_problem_edit_test problem_edit_test.cc)

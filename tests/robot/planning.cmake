# Tests of the PDDL planner (robot/src/pddl/, robot/src/cli/plan_command.cc).
set(ROAR_PDDL_TEST_DATA "${PROJECT_SOURCE_DIR}/tests/data/pddl")

function(roar_planner_test name source)
  roar_test(${name} SOURCES ${source} ${ARGN} DEPENDS roar::robot
            INCLUDES "${PROJECT_SOURCE_DIR}/robot/src" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE ROAR_PDDL_DATA_DIR="${ROAR_PDDL_TEST_DATA}")
endfunction()

roar_planner_test(robot_pddl_parser_test pddl/parser_test.cc)
roar_planner_test(robot_pddl_grounding_test pddl/grounding_test.cc)
roar_planner_test(robot_pddl_search_test pddl/search_test.cc pddl_generators.cc)
roar_planner_test(robot_pddl_landmarks_test pddl/landmarks_test.cc pddl_generators.cc)
roar_planner_test(robot_pddl_state_registry_test pddl/state_registry_test.cc)
roar_planner_test(robot_pddl_validator_test pddl/validator_test.cc)
roar_planner_test(robot_pddl_plan_test pddl/plan_test.cc)
roar_planner_test(robot_pddl_problem_edit_test pddl/problem_edit_test.cc)
roar_planner_test(robot_plan_command_test cli/plan_command_test.cc pddl_generators.cc)
target_compile_definitions(robot_plan_command_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_plan_command_test roar-robot)

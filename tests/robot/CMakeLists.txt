# Tests of roar::robot (substitution, plan execution, perception, the closed loop) and of the
# roar-robot commands (robot/src/cli/; these run the program and link only the core fixture).
roar_test(robot_substitution_test SOURCES substitution_test.cc
          DEPENDS roar::robot roar::client roar::server)
target_compile_definitions(robot_substitution_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_substitution_test roar-robot)
# The salad experiments executed end to end (plan, substitution, MuJoCo, outcomes in ROAR).
roar_test(robot_run_test SOURCES run_test.cc
          DEPENDS roar::robot roar::client roar::server nlohmann_json::nlohmann_json)
target_compile_definitions(robot_run_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_run_test roar-robot roar)
# The world as the planning state (robot/src/perception.cc) on the real simulation.
roar_test(robot_perception_test SOURCES perception_test.cc DEPENDS roar::robot)
# The closed loop (robot/src/closed_loop.cc) with the fault scenes, against a real server.
roar_test(robot_closed_loop_test SOURCES closed_loop_test.cc TIMEOUT 900
          DEPENDS roar::robot roar::client roar::server nlohmann_json::nlohmann_json)
# `roar-robot plan` (robot/src/cli/plan_command.cc), on the planner's generated problems.
roar_test(robot_plan_command_test CORE SOURCES cli/plan_command_test.cc
          "${PROJECT_SOURCE_DIR}/tests/planner/pddl_generators.cc"
          INCLUDES "${PROJECT_SOURCE_DIR}/tests/planner")
target_compile_definitions(robot_plan_command_test PRIVATE
  ROAR_PDDL_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/pddl"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_plan_command_test roar-robot)
# `roar-robot exec` (robot/src/cli/exec_command.cc): its columns, files and exit codes.
roar_test(robot_exec_command_test CORE SOURCES cli/exec_command_test.cc)
target_compile_definitions(robot_exec_command_test PRIVATE
  ROAR_EXEC_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data/exec"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_exec_command_test roar-robot)

# Tests of execution (robot/src/exec/): SECs, DMPs, the action library, the MuJoCo world and
# arm, the FSM executor on the real simulation, and `roar-robot exec`.
set(ROAR_EXEC_TEST_DATA "${PROJECT_SOURCE_DIR}/tests/data/exec")
set(ROAR_EXEC_PRIVATE "${PROJECT_SOURCE_DIR}/robot/src/exec")

roar_test(robot_exec_sec_test SOURCES exec/sec_test.cc DEPENDS roar::robot)
roar_test(robot_exec_dmp_test SOURCES exec/dmp_test.cc DEPENDS roar::robot)
roar_test(robot_exec_action_library_test SOURCES exec/action_library_test.cc DEPENDS roar::robot)
target_compile_definitions(robot_exec_action_library_test PRIVATE
  ROAR_ACTIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/robot/actions")
roar_test(robot_exec_mujoco_world_test SOURCES exec/mujoco_world_test.cc DEPENDS roar::robot
  INCLUDES ${ROAR_EXEC_PRIVATE})
target_compile_definitions(robot_exec_mujoco_world_test PRIVATE
  ROAR_MODELS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/robot/models")
roar_test(robot_exec_mujoco_arm_test SOURCES exec/mujoco_arm_test.cc DEPENDS roar::robot)
target_compile_definitions(robot_exec_mujoco_arm_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}")
roar_test(robot_exec_executor_test SOURCES exec/executor_test.cc
  DEPENDS roar::robot nlohmann_json::nlohmann_json)
target_compile_definitions(robot_exec_executor_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}")
roar_test(robot_exec_command_test SOURCES exec/exec_command_test.cc DEPENDS roar::robot)
target_compile_definitions(robot_exec_command_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_exec_command_test roar-robot)
roar_test(robot_exec_learn_test SOURCES exec/learn_test.cc
  DEPENDS roar::robot nlohmann_json::nlohmann_json)
target_compile_definitions(robot_exec_learn_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_exec_learn_test roar-robot)
# Videos: the encoder and the font, read back with FFmpeg; and `roar-robot exec --video`.
roar_test(robot_exec_video_test SOURCES exec/video_test.cc DEPENDS roar::robot PkgConfig::FFMPEG)
target_compile_definitions(robot_exec_video_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_exec_video_test roar-robot)

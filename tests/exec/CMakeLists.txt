# Tests of scenes and execution (robot/exec/src/): SECs, DMPs, the action library, the MuJoCo
# world and arm, the FSM executor on the real simulation, videos, learning from demonstrations.
# Only the core fixture, no server or client; some also run roar-robot as a program.
set(ROAR_EXEC_TEST_DATA "${PROJECT_SOURCE_DIR}/tests/data/exec")
set(ROAR_EXEC_PRIVATE "${PROJECT_SOURCE_DIR}/robot/exec/src")

roar_test(exec_scene_test CORE SOURCES scene_test.cc DEPENDS roar::exec)
target_compile_definitions(exec_scene_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(exec_scene_test roar-robot)
roar_test(exec_sec_test CORE SOURCES sec_test.cc DEPENDS roar::exec)
roar_test(exec_dmp_test CORE SOURCES dmp_test.cc DEPENDS roar::exec)
roar_test(exec_action_library_test CORE SOURCES action_library_test.cc DEPENDS roar::exec)
target_compile_definitions(exec_action_library_test PRIVATE
  ROAR_ACTIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/robot/actions")
roar_test(exec_mujoco_world_test CORE SOURCES mujoco_world_test.cc DEPENDS roar::exec
  INCLUDES ${ROAR_EXEC_PRIVATE})
target_compile_definitions(exec_mujoco_world_test PRIVATE
  ROAR_MODELS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/robot/models")
roar_test(exec_mujoco_arm_test CORE SOURCES mujoco_arm_test.cc DEPENDS roar::exec)
target_compile_definitions(exec_mujoco_arm_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}")
roar_test(exec_executor_test CORE SOURCES executor_test.cc
  DEPENDS roar::exec nlohmann_json::nlohmann_json)
target_compile_definitions(exec_executor_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}")
roar_test(exec_learn_test CORE SOURCES learn_test.cc
  DEPENDS roar::exec nlohmann_json::nlohmann_json)
target_compile_definitions(exec_learn_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(exec_learn_test roar-robot)
# Videos: the encoder and the font, read back with FFmpeg; and `roar-robot exec --video`.
roar_test(exec_video_test CORE SOURCES video_test.cc DEPENDS roar::exec PkgConfig::FFMPEG)
target_compile_definitions(exec_video_test PRIVATE
  ROAR_EXEC_TEST_DATA="${ROAR_EXEC_TEST_DATA}"
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(exec_video_test roar-robot)

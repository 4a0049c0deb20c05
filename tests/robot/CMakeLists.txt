roar_test(robot_scene_test SOURCES scene_test.cc DEPENDS roar::robot)
target_compile_definitions(robot_scene_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_scene_test roar-robot)
include(execution.cmake)
include(planning.cmake)

roar_test(robot_scene_test SOURCES scene_test.cc DEPENDS roar::robot)
target_compile_definitions(robot_scene_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_scene_test roar-robot)
include(execution.cmake)
include(planning.cmake)
roar_test(robot_substitution_test SOURCES substitution_test.cc
          DEPENDS roar::robot roar::client roar::server)
target_compile_definitions(robot_substitution_test PRIVATE
  ROAR_ROBOT_BINARY="$<TARGET_FILE:roar-robot>")
add_dependencies(robot_substitution_test roar-robot)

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

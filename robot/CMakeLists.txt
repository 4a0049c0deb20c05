# roar::robot: ROAR's Algorithm 1 — object substitution, plan execution,
# perception of the world as planning state, the closed loop; and the
# roar-robot program. Depends on roar::planner, roar::exec and roar::client,
# never on the server.
add_subdirectory(exec)

add_library(roar_robot STATIC
  src/substitution.cc
  src/plan_execution.cc
  src/perception.cc
  src/closed_loop.cc
)
target_include_directories(roar_robot
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_robot
  PUBLIC roar::planner roar::exec roar::common absl::status absl::statusor
  PRIVATE roar::options roar::client absl::strings nlohmann_json::nlohmann_json)
set_target_properties(roar_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(roar::robot ALIAS roar_robot)

add_executable(roar-robot
  src/cli/main.cc
  src/cli/command_util.cc
  src/cli/scene_command.cc
  src/cli/plan_command.cc
  src/cli/exec_command.cc
  src/cli/run_command.cc
  src/cli/learn_command.cc
  src/cli/video_option.cc
)
target_include_directories(roar-robot PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src/cli")
target_link_libraries(roar-robot PRIVATE roar::options roar::robot roar::planner roar::exec
  roar::client roar::common nlohmann_json::nlohmann_json)

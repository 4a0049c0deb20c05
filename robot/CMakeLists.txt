# roar::robot: scene files, PDDL planner, object substitution, execution; and
# the roar-robot program. Depends on roar::client, never on the server.
include(planning.cmake)
include(execution.cmake)

add_library(roar_robot STATIC
  src/scene.cc
  src/substitution.cc
  src/plan_execution.cc
  src/perception.cc
  src/closed_loop.cc
  ${ROAR_ROBOT_PLANNING_SOURCES}
  ${ROAR_ROBOT_EXECUTION_SOURCES}
)
target_include_directories(roar_robot
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_robot
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options roar::client absl::strings nlohmann_json::nlohmann_json)
target_link_libraries(roar_robot PRIVATE ${ROAR_ROBOT_EXECUTION_LIBS})
set_target_properties(roar_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Implementations (search algorithms, heuristics, arm backends) register
# themselves by name in their own .cc; consumers link the whole archive so that
# no registration is dropped.
add_library(roar_robot_whole INTERFACE)
target_link_libraries(roar_robot_whole INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,roar_robot>")
add_library(roar::robot ALIAS roar_robot_whole)

add_executable(roar-robot
  src/cli/main.cc
  src/cli/command_util.cc
  src/cli/scene_command.cc
  ${ROAR_ROBOT_PLANNING_CLI_SOURCES}
  ${ROAR_ROBOT_EXECUTION_CLI_SOURCES}
)
target_include_directories(roar-robot PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src/cli")
target_link_libraries(roar-robot PRIVATE roar::options roar::robot roar::client roar::common
  nlohmann_json::nlohmann_json)

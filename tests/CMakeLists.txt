# Test suites, mirroring the module folders, and their shared fixture.
include(GoogleTest)

add_library(roar_testing STATIC fixture/roar_testing.cc)
add_library(roar::testing ALIAS roar_testing)
target_include_directories(roar_testing
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/fixture"
  PRIVATE "${PROJECT_SOURCE_DIR}/server/src")
target_link_libraries(roar_testing
  PUBLIC roar::server roar::client roar::common GTest::gtest absl::status absl::statusor
  PRIVATE roar::options PkgConfig::PQXX)
target_compile_definitions(roar_testing PRIVATE
  ROAR_SERVER_BINARY="$<TARGET_FILE:roar-server>"
  ROAR_CLI_BINARY="$<TARGET_FILE:roar>"
  ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(roar_testing roar-server roar)

# roar_test(NAME SOURCES a.cc b.cc DEPENDS lib...): one test executable whose
# GoogleTest cases are discovered into CTest. Private module headers are
# reachable through the module's src/ include directory where a test needs them.
function(roar_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPENDS;INCLUDES" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE roar::options roar::testing GTest::gtest_main ${ARG_DEPENDS})
  target_include_directories(${name} PRIVATE ${ARG_INCLUDES})
  gtest_discover_tests(${name}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT})
endfunction()

add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(robot)
add_subdirectory(learners)

# The deployment file, parsed with a YAML parser (no Docker engine here).
add_test(NAME deploy.compose_file
         COMMAND python3 "${PROJECT_SOURCE_DIR}/scripts/check-compose"
                 "${PROJECT_SOURCE_DIR}/docker-compose.yml")
# ... and the check fails on a deployment where one site does not subscribe.
add_test(NAME deploy.compose_check_rejects_a_one_way_deployment
         COMMAND python3 "${PROJECT_SOURCE_DIR}/scripts/check-compose"
                 "${PROJECT_SOURCE_DIR}/tests/data/compose/one-way.yml")
set_tests_properties(deploy.compose_check_rejects_a_one_way_deployment PROPERTIES WILL_FAIL TRUE)

# The module walls (scripts/check-layers): what each folder includes and each
# target links, from the link graph CMake writes at configure time ...
add_test(NAME layers.walls_hold
         COMMAND python3 "${PROJECT_SOURCE_DIR}/scripts/check-layers"
                 --source "${PROJECT_SOURCE_DIR}"
                 --links "${PROJECT_BINARY_DIR}/layers/links.txt")
# ... and every rule of the check fails when it is broken.
add_test(NAME layers.every_rule_fails_when_broken
         COMMAND python3 "${PROJECT_SOURCE_DIR}/scripts/check-layers" --self-test)

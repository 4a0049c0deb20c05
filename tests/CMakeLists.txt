# Test suites, mirroring the module folders, and their shared fixtures.
include(GoogleTest)

# The core fixture: temporary directories, subprocesses, source paths, status
# assertions; no server, client or database.
add_library(roar_testing_core STATIC fixture/roar_testing_core.cc)
add_library(roar::testing_core ALIAS roar_testing_core)
target_include_directories(roar_testing_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/fixture")
target_link_libraries(roar_testing_core
  PUBLIC GTest::gtest absl::status absl::statusor
  PRIVATE roar::options)
target_compile_definitions(roar_testing_core PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The server fixture: the embedded PostgreSQL cluster, in-process and
# out-of-process servers; it includes the core fixture.
add_library(roar_testing STATIC fixture/roar_testing.cc)
add_library(roar::testing ALIAS roar_testing)
target_include_directories(roar_testing
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/fixture"
  PRIVATE "${PROJECT_SOURCE_DIR}/server/src")
target_link_libraries(roar_testing
  PUBLIC roar::testing_core roar::server roar::client roar::common GTest::gtest absl::status
         absl::statusor
  PRIVATE roar::options PkgConfig::PQXX)
target_compile_definitions(roar_testing PRIVATE
  ROAR_SERVER_BINARY="$<TARGET_FILE:roar-server>"
  ROAR_CLI_BINARY="$<TARGET_FILE:roar>")
add_dependencies(roar_testing roar-server roar)

# roar_test(NAME [CORE] SOURCES a.cc b.cc DEPENDS lib...): one test executable
# whose GoogleTest cases are discovered into CTest. It links the server fixture
# (roar::testing), or with CORE only the core fixture (roar::testing_core), so
# that the tests of a module that never uses the server link none of it.
# Private module headers are reachable through the module's src/ include
# directory where a test needs them.
function(roar_test name)
  cmake_parse_arguments(ARG "CORE" "TIMEOUT" "SOURCES;DEPENDS;INCLUDES" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(ARG_CORE)
    set(fixture roar::testing_core)
  else()
    set(fixture roar::testing)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE roar::options ${fixture} GTest::gtest_main ${ARG_DEPENDS})
  target_include_directories(${name} PRIVATE ${ARG_INCLUDES})
  gtest_discover_tests(${name}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT})
endfunction()

add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(planner)
add_subdirectory(exec)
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

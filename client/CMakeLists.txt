# roar::client: the typed C++ client; and the roar command-line program.
add_library(roar_client STATIC
  src/client.cc
  src/grpc_status.cc
)
add_library(roar::client ALIAS roar_client)
target_include_directories(roar_client
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_client
  PUBLIC roar::proto absl::status absl::statusor
  PRIVATE roar::options absl::strings gRPC::grpc++)

# One file per command under src/commands/; each registers itself (roar/common/command.h).
add_executable(roar
  src/main.cc
  src/cli_util.cc
  src/commands/command_util.cc
  src/commands/affordances.cc
  src/commands/features.cc
  src/commands/health.cc
  src/commands/import.cc
  src/commands/learn.cc
  src/commands/list.cc
  src/commands/objects.cc
  src/commands/observe.cc
  src/commands/predicates.cc
  src/commands/score.cc
  src/commands/sites.cc
  src/commands/substitutes.cc
  src/commands/token.cc
  src/commands/watch.cc
)
target_include_directories(roar PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src"
                           "${CMAKE_CURRENT_SOURCE_DIR}/src/commands")
target_link_libraries(roar PRIVATE roar::options roar::client roar::common absl::strings
                      protobuf::libprotobuf Threads::Threads)
add_subdirectory(python)

# roar::server: the ROAR server in layers, each a library of its own whose
# files include only its own layer and the layers below it (the test
# layers.walls_hold, scripts/check-layers, holds them to it):
#   options   roar/server/options.h: the settings and their checks
#   read      the read model and its queries (no PostgreSQL, no gRPC)
#   db        everything that talks to PostgreSQL; the only one linking libpq(xx)
#   learning  training jobs and the training worker process (on options, read, db)
#   rpc       the gRPC services and the assembly, roar/server/server.h (on all)
# and the programs roar-server and roar-train-worker. Public headers are in
# include/roar/server; a layer's headers are included as "LAYER/file.h" from
# src/ (tests that need them add server/src to their include path).
set(ROAR_SERVER_INCLUDE "${CMAKE_CURRENT_SOURCE_DIR}/include")
set(ROAR_SERVER_SRC "${CMAKE_CURRENT_SOURCE_DIR}/src")
add_subdirectory(src/options)
add_subdirectory(src/read)
add_subdirectory(src/db)
add_subdirectory(src/learning)
add_subdirectory(src/rpc)

# What tests, benchmarks and programs link: every layer.
add_library(roar_server INTERFACE)
add_library(roar::server ALIAS roar_server)
target_link_libraries(roar_server INTERFACE roar_server_rpc roar_server_learning roar_server_db
                      roar_server_read roar_server_options)

add_executable(roar-server src/main.cc)
target_link_libraries(roar-server PRIVATE roar::options roar::server roar::common roar::learners
                      absl::strings)

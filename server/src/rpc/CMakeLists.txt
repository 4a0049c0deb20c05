# roar_server_rpc: the gRPC services (thin: unpack, call a layer below, map
# the status), the token check, health, metrics, and the assembly of a
# server (roar/server/server.h).
add_library(roar_server_rpc STATIC
  affordance_service.cc
  auth.cc
  health_service.cc
  knowledge_service.cc
  learner_service.cc
  metrics.cc
  server.cc
  sites_service.cc
  token_service.cc
)
target_include_directories(roar_server_rpc
  PUBLIC "${ROAR_SERVER_INCLUDE}"
  PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar_server_rpc
  PUBLIC roar_server_options roar::common absl::status absl::statusor
  PRIVATE roar::options roar_server_read roar_server_db roar_server_learning roar::proto
          gRPC::grpc++ gRPC::grpc++_reflection Boost::headers absl::synchronization
          absl::strings absl::str_format absl::flat_hash_map absl::flat_hash_set
          OpenSSL::Crypto prometheus-cpp::pull prometheus-cpp::core Threads::Threads)

# roar_server_read: the read model (belief rule, snapshots), its queries,
# input checks, the change log, the write fence and the lexical inference
# of objects never observed (roar::learners' lexicon). Protobuf messages, no
# PostgreSQL and no gRPC.
add_library(roar_server_read STATIC
  affordance_queries.cc
  belief.cc
  change_log.cc
  lexical_inference.cc
  read_model.cc
  source_proto.cc
  validation.cc
  write_fence.cc
)
target_include_directories(roar_server_read
  PUBLIC "${ROAR_SERVER_INCLUDE}"
  PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar_server_read
  PUBLIC roar::proto absl::status absl::flat_hash_map absl::inlined_vector absl::function_ref
  PRIVATE roar::options roar::common roar::learners absl::strings absl::str_format
          absl::flat_hash_set)

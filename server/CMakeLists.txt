# roar::server: store (libpqxx), schema migrations, embedded PostgreSQL, gRPC
# services; and the roar-server program.
# Migrations, in order; a new one is added here and to sql/migrations/.
set(ROAR_MIGRATION_FILES
  "${PROJECT_SOURCE_DIR}/sql/migrations/001_core.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/002_sites.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/003_tokens.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/004_learning.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/005_prediction_writes.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/006_calibrated_knowledge.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/007_names.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/008_execution_evidence.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/009_site_resilience.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/010_every_change.sql"
)
roar_embed_files(migrations_cc NAME embedded_migrations NAMESPACE roar::sql
                 FILES ${ROAR_MIGRATION_FILES})

# The training worker: a job's learning in a process of its own
# (training_worker.h); the server spawns roar-train-worker.
add_library(roar_training_worker STATIC src/training_worker.cc)
target_include_directories(roar_training_worker
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_training_worker
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options roar::learners absl::strings absl::str_format absl::flat_hash_map)
# Where the build tree's worker is, for programs run from the build tree
# (tests, benchmarks); an installed roar-server finds the one next to it.
target_compile_definitions(roar_training_worker PRIVATE
  ROAR_TRAIN_WORKER_BUILD_PATH="$<TARGET_FILE:roar-train-worker>")

add_executable(roar-train-worker src/train_worker_main.cc)
target_link_libraries(roar-train-worker PRIVATE roar::options roar_training_worker)

add_library(roar_server STATIC
  src/affordance_queries.cc
  src/affordance_service.cc
  src/auth.cc
  src/belief.cc
  src/change_feed.cc
  src/change_log.cc
  src/write_fence.cc
  src/duties.cc
  src/embedded_postgres.cc
  src/health_service.cc
  src/knowledge_service.cc
  src/learner_service.cc
  src/learning.cc
  src/learning_store.cc
  src/metrics.cc
  src/migrations.cc
  src/pg_status.cc
  src/read_model.cc
  src/server.cc
  src/sites.cc
  src/sites_service.cc
  src/store.cc
  src/supervisor.cc
  src/token_service.cc
  src/validation.cc
  ${migrations_cc}
)
add_library(roar::server ALIAS roar_server)
target_include_directories(roar_server
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_server
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options roar::proto roar::learners roar_training_worker absl::flat_hash_map
          absl::synchronization
          gRPC::grpc++ gRPC::grpc++_reflection
          PkgConfig::PQXX PkgConfig::LIBPQ
          absl::strings absl::str_format nlohmann_json::nlohmann_json Boost::headers
          Threads::Threads OpenSSL::Crypto prometheus-cpp::pull prometheus-cpp::core)

add_executable(roar-server src/main.cc)
target_link_libraries(roar-server PRIVATE roar::options roar::server roar::common)
# Whatever runs a server runs jobs in the worker: it is built with the library.
add_dependencies(roar_server roar-train-worker)

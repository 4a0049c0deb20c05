# roar_server_db: everything the server asks PostgreSQL (the store, the change
# feed of the read model, schema migrations, sites, tokens, duty logins,
# learning's tables), SQLSTATE mapping, the embedded cluster and its
# supervisor. The only layer that links libpqxx and libpq; none of their
# types is in its headers.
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
  "${PROJECT_SOURCE_DIR}/sql/migrations/011_execution_totals.sql"
  "${PROJECT_SOURCE_DIR}/sql/migrations/012_cell_changes.sql"
)
roar_embed_files(migrations_cc NAME embedded_migrations NAMESPACE roar::sql
                 FILES ${ROAR_MIGRATION_FILES})

add_library(roar_server_db STATIC
  change_feed.cc
  duties.cc
  embedded_postgres.cc
  learning_store.cc
  migrations.cc
  pg_status.cc
  sites.cc
  store.cc
  supervisor.cc
  tokens.cc
  ${migrations_cc}
)
target_include_directories(roar_server_db
  PUBLIC "${ROAR_SERVER_INCLUDE}"
  PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar_server_db
  PUBLIC roar_server_read roar::proto absl::status absl::statusor absl::flat_hash_map
  PRIVATE roar::options roar::common PkgConfig::PQXX PkgConfig::LIBPQ absl::strings
          absl::str_format nlohmann_json::nlohmann_json Boost::headers Threads::Threads)

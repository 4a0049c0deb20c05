roar_test(server_embedded_postgres_test SOURCES embedded_postgres_test.cc
          DEPENDS roar::server PkgConfig::PQXX)
roar_test(server_migrations_test SOURCES migrations_test.cc
          DEPENDS roar::server PkgConfig::PQXX)
roar_test(server_server_test SOURCES server_test.cc
          DEPENDS roar::server roar::client)
roar_test(server_belief_test SOURCES belief_test.cc
          DEPENDS roar::server PkgConfig::PQXX INCLUDES "${PROJECT_SOURCE_DIR}/server/src")
roar_test(server_read_model_test SOURCES read_model_test.cc
          DEPENDS roar::server INCLUDES "${PROJECT_SOURCE_DIR}/server/src")
roar_test(server_affordance_service_test SOURCES affordance_service_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX)
roar_test(server_knowledge_service_test SOURCES knowledge_service_test.cc
          DEPENDS roar::server roar::client roar::proto gRPC::grpc++ PkgConfig::PQXX)
roar_test(server_duties_test SOURCES duties_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX)
roar_test(server_names_test SOURCES names_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX
          INCLUDES "${PROJECT_SOURCE_DIR}/server/src")
roar_test(server_change_feed_test SOURCES change_feed_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX)
roar_test(server_sites_test SOURCES sites_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX
          INCLUDES "${PROJECT_SOURCE_DIR}/server/src" TIMEOUT 900)
roar_test(server_learning_test SOURCES learning_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX
          INCLUDES "${PROJECT_SOURCE_DIR}/server/src" TIMEOUT 900)
roar_test(server_training_worker_test SOURCES training_worker_test.cc
          DEPENDS roar::server INCLUDES "${PROJECT_SOURCE_DIR}/server/src")
roar_test(server_learning_store_test SOURCES learning_store_test.cc
          DEPENDS roar::server roar::client PkgConfig::PQXX)
roar_test(server_learner_service_test SOURCES learner_service_test.cc
          DEPENDS roar::server roar::client)
roar_test(server_operation_test SOURCES operation_test.cc
          DEPENDS roar::server roar::client TIMEOUT 600)
roar_test(server_auth_test SOURCES auth_test.cc
          DEPENDS roar::server roar::client)
roar_test(server_metrics_test SOURCES metrics_test.cc
          DEPENDS roar::server roar::client gRPC::grpc++)

roar_test(server_lexical_inference_test SOURCES lexical_inference_test.cc
          DEPENDS roar::server roar::client roar::learners
          INCLUDES "${PROJECT_SOURCE_DIR}/server/src" TIMEOUT 900)
roar_test(server_options_test SOURCES options_test.cc DEPENDS roar::server roar::learners)
roar_test(server_store_test SOURCES store_test.cc
          DEPENDS roar::server PkgConfig::PQXX INCLUDES "${PROJECT_SOURCE_DIR}/server/src")

roar_test(server_embedded_postgres_test SOURCES embedded_postgres_test.cc
          DEPENDS roar::server PkgConfig::PQXX)
roar_test(server_migrations_test SOURCES migrations_test.cc
          DEPENDS roar::server PkgConfig::PQXX)
roar_test(server_server_test SOURCES server_test.cc
          DEPENDS roar::server roar::client)

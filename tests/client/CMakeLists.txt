roar_test(client_cli_test SOURCES cli_test.cc DEPENDS roar::client)

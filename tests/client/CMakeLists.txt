roar_test(client_cli_test SOURCES cli_test.cc DEPENDS roar::client)

# The Python client's tests (pytest with Debian's python3-pytest), one CTest test per file,
# against real roar-server processes; they import the built package (target roar-python).
foreach(name queries writes connection auth learn examples)
  add_test(NAME python.client.${name}
           COMMAND ${ROAR_PYTHON} -m pytest -p no:cacheprovider -q -rs
                   "${CMAKE_CURRENT_SOURCE_DIR}/python/test_${name}.py")
  set_tests_properties(python.client.${name} PROPERTIES
    TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${ROAR_PYTHON_SITE};PYTHONDONTWRITEBYTECODE=1;ROAR_SERVER_BINARY=$<TARGET_FILE:roar-server>;ROAR_CLI_BINARY=$<TARGET_FILE:roar>;ROAR_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()

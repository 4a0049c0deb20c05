# roar for Python: the importable package tree ${CMAKE_CURRENT_BINARY_DIR}/site/roar, made of
# the sources here and the stubs generated from proto/ with Debian's protoc and
# grpc_python_plugin (never committed). Target roar-python; scripts/install-python
# installs the tree for /usr/bin/python3.
set(ROAR_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python that runs the roar package and its tests")
find_program(ROAR_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(ROAR_PYTHON_SOURCES
  roar/__init__.py
  roar/_api.py
  roar/_convert.py
  roar/_errors.py
  roar/_ops.py
  roar/_settings.py
  roar/aio.py
  roar/client.py
  roar/types.py
  roar/py.typed
)
set(site "${CMAKE_CURRENT_BINARY_DIR}/site")
set(proto_root "${PROJECT_SOURCE_DIR}/proto")
set(outputs "")
foreach(file IN LISTS ROAR_PYTHON_SOURCES)
  add_custom_command(
    OUTPUT "${site}/${file}"
    COMMAND ${CMAKE_COMMAND} -E copy "${CMAKE_CURRENT_SOURCE_DIR}/${file}" "${site}/${file}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${file}"
    VERBATIM)
  list(APPEND outputs "${site}/${file}")
endforeach()

# roar.v1: the wire contract, at the import path its proto files name (roar/v1/...).
set(v1_outputs "${site}/roar/v1/__init__.py")
foreach(name common affordance knowledge learner sites tokens)
  list(APPEND v1_outputs "${site}/roar/v1/${name}_pb2.py" "${site}/roar/v1/${name}_pb2_grpc.py")
  list(APPEND v1_protos "roar/v1/${name}.proto")
  list(APPEND v1_depends "${proto_root}/roar/v1/${name}.proto")
endforeach()
add_custom_command(
  OUTPUT ${v1_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory "${site}/roar/v1"
  COMMAND ${ROAR_PROTOC} --proto_path=${proto_root} --python_out=${site} --grpc_python_out=${site}
          --plugin=protoc-gen-grpc_python=${ROAR_GRPC_PYTHON_PLUGIN} ${v1_protos}
  COMMAND ${CMAKE_COMMAND} -E touch "${site}/roar/v1/__init__.py"
  DEPENDS ${v1_depends}
  WORKING_DIRECTORY ${proto_root}
  COMMENT "protoc (Python) roar/v1"
  VERBATIM)

# grpc.health.v1 compiled as roar/_grpc_health/health.proto: at its own path the
# generated code would import from grpc.health.v1, inside grpcio's `grpc` package.
set(health_src "${CMAKE_CURRENT_BINARY_DIR}/health-proto")
set(health_outputs "${site}/roar/_grpc_health/__init__.py" "${site}/roar/_grpc_health/health_pb2.py"
                   "${site}/roar/_grpc_health/health_pb2_grpc.py")
add_custom_command(
  OUTPUT ${health_outputs}
  COMMAND ${CMAKE_COMMAND} -E copy "${proto_root}/grpc/health/v1/health.proto"
          "${health_src}/roar/_grpc_health/health.proto"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${site}/roar/_grpc_health"
  COMMAND ${ROAR_PROTOC} --proto_path=${health_src} --python_out=${site} --grpc_python_out=${site}
          --plugin=protoc-gen-grpc_python=${ROAR_GRPC_PYTHON_PLUGIN} roar/_grpc_health/health.proto
  COMMAND ${CMAKE_COMMAND} -E touch "${site}/roar/_grpc_health/__init__.py"
  DEPENDS "${proto_root}/grpc/health/v1/health.proto"
  COMMENT "protoc (Python) grpc health"
  VERBATIM)

add_custom_target(roar-python ALL DEPENDS ${outputs} ${v1_outputs} ${health_outputs})
set(ROAR_PYTHON_SITE "${site}" CACHE INTERNAL "Directory holding the built roar Python package")

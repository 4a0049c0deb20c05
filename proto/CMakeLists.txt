# roar::proto: the wire contract roar.v1, and the messages between the server
# and its training worker (roar.worker), generated once.
set(ROAR_PROTOS
  roar/v1/common.proto
  roar/v1/affordance.proto
  roar/v1/knowledge.proto
  roar/v1/learner.proto
  roar/v1/sites.proto
  roar/v1/tokens.proto
  roar/worker/training_worker.proto
  grpc/health/v1/health.proto
)
set(gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${gen_dir}")
set(gen_sources "")
foreach(proto IN LISTS ROAR_PROTOS)
  string(REGEX REPLACE "\\.proto$" "" base "${proto}")
  set(outs "${gen_dir}/${base}.pb.cc" "${gen_dir}/${base}.pb.h"
           "${gen_dir}/${base}.grpc.pb.cc" "${gen_dir}/${base}.grpc.pb.h")
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${ROAR_PROTOC}
            --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --cpp_out=${gen_dir}
            --grpc_out=${gen_dir}
            --plugin=protoc-gen-grpc=${ROAR_GRPC_CPP_PLUGIN}
            ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${proto}"
    VERBATIM)
  list(APPEND gen_sources ${outs})
endforeach()

add_library(roar_proto STATIC ${gen_sources})
add_library(roar::proto ALIAS roar_proto)
# Generated code: build it with the standard but without our warning flags.
target_compile_features(roar_proto PUBLIC cxx_std_20)
target_include_directories(roar_proto SYSTEM PUBLIC "${gen_dir}")
target_link_libraries(roar_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(roar_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

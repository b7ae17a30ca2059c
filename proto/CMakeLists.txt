# Generated C++ for every .proto under proto/dehp/. Output mirrors the source
# tree, so code includes "dehp/v1/checkpoint.pb.h".
file(GLOB_RECURSE DEHP_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dehp/*.proto)

set(DEHP_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${DEHP_PROTO_OUT})
set(DEHP_PROTO_SRCS "")
set(DEHP_PROTO_HDRS "")
foreach(proto ${DEHP_PROTO_FILES})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  set(src ${DEHP_PROTO_OUT}/${stem}.pb.cc)
  set(hdr ${DEHP_PROTO_OUT}/${stem}.pb.h)
  add_custom_command(
    OUTPUT ${src} ${hdr}
    COMMAND protobuf::protoc --cpp_out=${DEHP_PROTO_OUT} -I${CMAKE_CURRENT_SOURCE_DIR} ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc ${rel}")
  list(APPEND DEHP_PROTO_SRCS ${src})
  list(APPEND DEHP_PROTO_HDRS ${hdr})
endforeach()

add_library(dehp_proto ${DEHP_PROTO_SRCS})
add_library(dehp::proto ALIAS dehp_proto)
set_target_properties(dehp_proto PROPERTIES EXPORT_NAME proto)
target_include_directories(dehp_proto PUBLIC
  $<BUILD_INTERFACE:${DEHP_PROTO_OUT}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dehp_proto PUBLIC protobuf::libprotobuf)

install(TARGETS dehp_proto EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${DEHP_PROTO_OUT}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.pb.h")
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/dehp DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp/proto
        FILES_MATCHING PATTERN "*.proto")

# gRPC stubs for the actor-learner service (service.proto's messages are in
# dehp_proto above). A separate library so that code that only reads configs
# and checkpoints does not link gRPC.
set(DEHP_SERVICE_GRPC_SRC ${DEHP_PROTO_OUT}/dehp/v1/service.grpc.pb.cc)
set(DEHP_SERVICE_GRPC_HDR ${DEHP_PROTO_OUT}/dehp/v1/service.grpc.pb.h)
add_custom_command(
  OUTPUT ${DEHP_SERVICE_GRPC_SRC} ${DEHP_SERVICE_GRPC_HDR}
  COMMAND protobuf::protoc --grpc_out=${DEHP_PROTO_OUT}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          -I${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/dehp/v1/service.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dehp/v1/service.proto protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "grpc_cpp_plugin dehp/v1/service.proto")
add_library(dehp_service_proto ${DEHP_SERVICE_GRPC_SRC})
target_link_libraries(dehp_service_proto PUBLIC dehp_proto gRPC::grpc++)

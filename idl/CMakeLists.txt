# Wire types. Both generators run at build time; their output lives in the build tree only.

# --- DDS types (fastddsgen) ---
set(DDQ_IDL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/training.idl)
set(DDQ_IDL_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(DDQ_IDL_SOURCES)
foreach(idl ${DDQ_IDL_FILES})
  get_filename_component(stem ${idl} NAME_WE)
  set(outs ${DDQ_IDL_OUT}/${stem}.h ${DDQ_IDL_OUT}/${stem}.cxx
           ${DDQ_IDL_OUT}/${stem}PubSubTypes.h ${DDQ_IDL_OUT}/${stem}PubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${DDQ_IDL_OUT}
    COMMAND ${FASTDDSGEN} -replace -cs -d ${DDQ_IDL_OUT} ${idl}
    DEPENDS ${idl}
    COMMENT "fastddsgen ${stem}.idl"
    VERBATIM)
  list(APPEND DDQ_IDL_SOURCES ${outs})
endforeach()
add_library(ddq_idl STATIC ${DDQ_IDL_SOURCES})
target_include_directories(ddq_idl PUBLIC ${DDQ_IDL_OUT})
target_link_libraries(ddq_idl PUBLIC fastrtps fastcdr)
# Generated code is not ours to fix; keep it out of the warning gate.
target_compile_options(ddq_idl PRIVATE -w)
set_target_properties(ddq_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- Snapshot / checkpoint files (protoc) ---
add_library(ddq_proto STATIC snapshot.proto checkpoint.proto)
protobuf_generate(TARGET ddq_proto LANGUAGE cpp PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/proto)
target_include_directories(ddq_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/proto)
target_link_libraries(ddq_proto PUBLIC protobuf::libprotobuf)
target_compile_options(ddq_proto PRIVATE -w)

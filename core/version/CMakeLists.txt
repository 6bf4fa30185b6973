# ddq_version: the project version and the git hash of the build (core/version/version.h).
set(DDQ_GIT_HEADER ${CMAKE_BINARY_DIR}/generated/ddq_git.h)
add_custom_target(ddq_git_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${DDQ_GIT_HEADER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/git_version.cmake
  BYPRODUCTS ${DDQ_GIT_HEADER}
  COMMENT "Recording the git hash"
  VERBATIM)
add_library(ddq_version STATIC version.cc)
add_dependencies(ddq_version ddq_git_header)
target_include_directories(ddq_version PUBLIC ${PROJECT_SOURCE_DIR}
                           PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(ddq_version PRIVATE DDQ_VERSION="${PROJECT_VERSION}")
target_link_libraries(ddq_version PRIVATE ddq_flags)

# ddq_security: the DDS Security files (a CA, identities, signed governance and permissions),
# made with libcrypto.
add_library(ddq_security STATIC pki.cc)
target_include_directories(ddq_security PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_security PUBLIC ddq_io PRIVATE OpenSSL::Crypto ddq_flags)
ddq_add_test(security_tests SOURCES pki_test.cc LIBS ddq_security)

# A project of someone else's: built against an installed ddq (tests/package_test.sh), it loads a
# snapshot and acts, with tests/deps/policy_probe.cc as its one source file.
cmake_minimum_required(VERSION 3.25)
project(ddq_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(ddq 0.1 REQUIRED)
add_executable(consumer ${PROBE_SOURCE})
target_link_libraries(consumer PRIVATE ddq::policy ddq::observation ddq::io)

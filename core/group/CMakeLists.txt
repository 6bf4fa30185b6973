# ddq_group: the learner group's collectives (group.h), on Open MPI (mpi_group.h). The C API only:
# the deprecated C++ bindings stay out.
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI REQUIRED COMPONENTS CXX)
add_library(ddq_group STATIC mpi_group.cc launch.cc)
target_include_directories(ddq_group PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_group PUBLIC MPI::MPI_CXX PRIVATE ddq_flags)

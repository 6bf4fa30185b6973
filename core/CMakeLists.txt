# ddq_core: what several roles share: config, arena geometry and physics, the oracle, rendering.
add_library(ddq_core STATIC
  config.cc
  arena_def.cc
  geometry.cc
  layout.cc
  arena.cc
  vec_arena.cc
  parallel.cc
  oracle.cc
  render.cc
  run_config.cc
  evaluate.cc)
target_include_directories(ddq_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_core
  PUBLIC box2d::box2d yaml-cpp spdlog::spdlog Threads::Threads Eigen3::Eigen ddq_proto
  PRIVATE PkgConfig::CAIRO ddq_flags)

ddq_add_test(core_tests
  SOURCES geometry_test.cc config_test.cc layout_test.cc arena_test.cc vec_arena_test.cc
          oracle_test.cc render_test.cc
  LIBS ddq_core)

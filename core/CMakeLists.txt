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
  evaluate.cc
  learner_def.cc
  nn.cc
  sha256.cc
  snapshot_io.cc
  plot.cc
  nn_snapshot.cc
  service_def.cc
  q_policy.cc)
target_include_directories(ddq_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_core
  PUBLIC box2d::box2d yaml-cpp spdlog::spdlog Threads::Threads Eigen3::Eigen ddq_proto
  PRIVATE PkgConfig::CAIRO ddq_flags)

# ddq_dds: DDS participants, QoS and the training topics' validation (needs the fastddsgen types).
add_library(ddq_dds STATIC dds.cc wire_check.cc)
target_include_directories(ddq_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_dds PUBLIC ddq_core ddq_idl fastrtps fastcdr PRIVATE ddq_flags)

ddq_add_test(core_tests
  SOURCES geometry_test.cc config_test.cc layout_test.cc arena_test.cc vec_arena_test.cc
          oracle_test.cc render_test.cc
  LIBS ddq_core)

ddq_add_test(nn_tests SOURCES nn_test.cc LIBS ddq_core)
ddq_add_test(snapshot_tests SOURCES sha256_test.cc snapshot_io_test.cc plot_test.cc LIBS ddq_core)
ddq_add_test(wire_check_tests SOURCES wire_check_test.cc service_def_test.cc LIBS ddq_dds)

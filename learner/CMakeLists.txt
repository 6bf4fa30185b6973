# ddq_learner: the learning core (optimizer, replay, DQN, Deep Dyna-Q, trainer, study).
add_library(ddq_learner STATIC
  adam.cc
  gemm.cc
  replay.cc
  dqn_update.cc
  world_model.cc
  dyna_q.cc
  agent_state.cc
  trainer.cc
  study.cc
  service.cc)
target_include_directories(ddq_learner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_learner PUBLIC ddq_core ddq_dds Eigen3::Eigen PRIVATE ddq_flags)

ddq_add_test(learner_tests SOURCES adam_test.cc replay_test.cc dyna_q_test.cc trainer_test.cc trainer_pin_test.cc
             LIBS ddq_learner)

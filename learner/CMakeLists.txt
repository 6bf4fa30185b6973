# ddq_learner: the learning core: replay, DQN, the world models, Deep Dyna-Q, the agent's
# checkpoint state, and the synchronous trainer (the acting loop plus this learner in one
# process). No DDS.
add_library(ddq_learner STATIC
  replay.cc
  dqn_update.cc
  world_model.cc
  planning_thread.cc
  dyna_q.cc
  agent_state.cc
  checkpoint_dir.cc
  learner.cc
  trainer.cc)
target_include_directories(ddq_learner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_learner PUBLIC ddq_acting ddq_roles ddq_sim ddq_io ddq_policy ddq_nn
                      Eigen3::Eigen PRIVATE ddq_version ddq_flags)

# ddq_study: the paper's study (Tables 1-2, Fig. 13, trajectories) over the synchronous trainer.
add_library(ddq_study STATIC study.cc)
target_include_directories(ddq_study PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_study PUBLIC ddq_learner ddq_report spdlog::spdlog PRIVATE ddq_flags)

# actors/actor_test.cc runs here too: this binary links ddq_acting already (through
# ddq_learner), and one binary fewer is one link and one test discovery less in CI.
ddq_add_test(learner_tests SOURCES replay_test.cc dqn_update_test.cc world_model_test.cc
             dyna_q_test.cc planning_thread_test.cc learner_test.cc trainer_test.cc trainer_pin_test.cc
             ${PROJECT_SOURCE_DIR}/actors/actor_test.cc
             LIBS ddq_study)

add_subdirectory(service)

# The learner group's equivalence tests: one binary, run as two MPI ranks (scripts/mpirun-local).
if(BUILD_TESTING)
  add_executable(group_tests group_test.cc)
  if(DDQ_SANITIZE)
    target_sources(group_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
  endif()
  target_link_libraries(group_tests PRIVATE ddq_learner ddq_group GTest::gtest ddq_flags)
  set_target_properties(group_tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME LearnerGroup.EquivalenceWithOneLearner
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/mpirun-local -np 2 $<TARGET_FILE:group_tests>)
  # No leak check here: Open MPI's and PMIx's components keep allocations until exit and are
  # unloaded by then, so LeakSanitizer can name neither module nor frame to suppress (tried:
  # mca_base_component_disable_dlclose). Every other ASan and UBSan check stays on.
  set_tests_properties(LearnerGroup.EquivalenceWithOneLearner PROPERTIES
                       ENVIRONMENT "${DDQ_TEST_ENV};ASAN_OPTIONS=detect_leaks=0"
                       FIXTURES_REQUIRED ddq_leftovers TIMEOUT 600)
endif()

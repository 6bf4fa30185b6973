# End-to-end tests: the wire generators and every ddq command, run as real processes.
ddq_add_test(wire_tests SOURCES wire_test.cc LIBS ddq_idl ddq_proto)
ddq_add_test(cli_tests SOURCES cli_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(cli_tests ddq)
ddq_add_test(service_tests SOURCES service_test.cc LIBS ddq_learner_service ddq_actor PkgConfig::HTTPLIB)
ddq_add_test(fault_tests SOURCES fault_test.cc LIBS ddq_dds ddq_policy nlohmann_json::nlohmann_json)
add_dependencies(fault_tests ddq)
ddq_add_test(train_tests SOURCES train_test.cc LIBS nlohmann_json::nlohmann_json)
# Once, in Release: whole runs of MPI groups are minutes under ASan; the group's own code runs
# under ASan in LearnerGroup.EquivalenceWithOneLearner.
ddq_add_test(learner_group_tests SOURCES learner_group_test.cc LIBS nlohmann_json::nlohmann_json
             LABELS once)
add_dependencies(learner_group_tests ddq)
ddq_add_test(secure_default_tests SOURCES secure_default_test.cc
             LIBS ddq_dds ddq_policy ddq_ros2_idl nlohmann_json::nlohmann_json)
add_dependencies(secure_default_tests ddq)
add_dependencies(train_tests ddq)
ddq_add_test(model_server_tests SOURCES model_server_test.cc
             LIBS ddq_io ddq_config ddq_policy ddq_proto PkgConfig::HTTPLIB
                  nlohmann_json::nlohmann_json)
add_dependencies(model_server_tests ddq)
ddq_add_test(twin_tests SOURCES twin_test.cc
             LIBS ddq_dds ddq_ros2_idl nlohmann_json::nlohmann_json)
add_dependencies(twin_tests ddq)
ddq_add_test(bridge_tests SOURCES bridge_test.cc
             LIBS ddq_bridge ddq_sim ddq_dds ddq_ros2_idl ddq_model_server ddq_model_client
                  ddq_io nlohmann_json::nlohmann_json)
add_dependencies(bridge_tests ddq)
ddq_add_test(malformed_cdr_tests SOURCES malformed_cdr_test.cc LIBS ddq_dds ddq_idl ddq_ros2_idl)

# The libraries' dependency rules (docs/ARCHITECTURE.md): a program built against just the
# observation and policy libraries, and checks that it and the roles keep their distance.
add_executable(policy_probe deps/policy_probe.cc)
target_link_libraries(policy_probe PRIVATE ddq_policy ddq_observation ddq_flags)
if(DDQ_SANITIZE)
  target_sources(policy_probe PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
endif()
set_target_properties(policy_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME Deps.PolicyAndObservationLinkNeitherBox2dNorTheLearner
         COMMAND ${PROJECT_SOURCE_DIR}/tests/deps/check.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:policy_probe>
                 ${PROJECT_SOURCE_DIR}/docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq)
set_tests_properties(Deps.PolicyAndObservationLinkNeitherBox2dNorTheLearner PROPERTIES
                     ENVIRONMENT "${DDQ_TEST_ENV}")

# cmake --install, then a consumer project built with find_package(ddq) against the install.
add_test(NAME Package.AConsumerBuiltAgainstTheInstallLoadsASnapshotAndActs
         COMMAND ${PROJECT_SOURCE_DIR}/tests/package_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}
                 $<TARGET_FILE:policy_probe>
                 ${PROJECT_SOURCE_DIR}/docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq)
set_tests_properties(Package.AConsumerBuiltAgainstTheInstallLoadsASnapshotAndActs PROPERTIES
                     ENVIRONMENT "${DDQ_TEST_ENV}" TIMEOUT 600)

# Configure-time: the observation and policy targets' link closures hold no Box2D and no
# learner target (a new link that breaks the rule fails the configure step).
function(ddq_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(t IN_LIST seen OR NOT TARGET ${t})
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(libs ${t} INTERFACE_LINK_LIBRARIES)
    get_target_property(type ${t} TYPE)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND libs ${direct})
      endif()
    endif()
    foreach(l ${libs})
      if(l AND NOT l MATCHES "^\\$<")
        list(APPEND todo ${l})
      endif()
    endforeach()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()
foreach(t ddq_observation ddq_policy)
  ddq_link_closure(${t} closure)
  foreach(banned box2d::box2d ddq_sim ddq_learner ddq_learner_service ddq_dds)
    if(banned IN_LIST closure)
      message(FATAL_ERROR "${t} must not link ${banned} (docs/ARCHITECTURE.md)")
    endif()
  endforeach()
endforeach()

# The systemd units in deploy/systemd pass systemd-analyze verify.
add_test(NAME deploy_units_verify
         COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy_units_test.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:ddq>)
set_tests_properties(deploy_units_verify PROPERTIES SKIP_RETURN_CODE 77)
ddq_add_test(security_dds_tests SOURCES security_dds_test.cc
             LIBS ddq_dds ddq_security ddq_idl ddq_ros2_idl)

# The network-namespace security test and its intruder, a helper of its own.
add_executable(dds_intruder dds_intruder.cc)
target_link_libraries(dds_intruder PRIVATE ddq_dds ddq_policy ddq_idl ddq_ros2_idl ddq_config
                                           nlohmann_json::nlohmann_json ddq_flags)
if(DDQ_SANITIZE)
  target_sources(dds_intruder PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
endif()
set_target_properties(dds_intruder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
ddq_add_test(security_netns_tests SOURCES security_netns_test.cc
             LIBS nlohmann_json::nlohmann_json)
add_dependencies(security_netns_tests ddq dds_intruder)

# Operations: Prometheus scraping a run, promtool, logs.
ddq_add_test(ops_tests SOURCES ops_test.cc LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(ops_tests ddq)

# deploy/slurm/ddq-train.sbatch on a single-node Slurm that the test starts (slurm-wlm, munge).
add_test(NAME deploy_slurm_job
         COMMAND ${PROJECT_SOURCE_DIR}/tests/slurm_test.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:ddq>)
set_tests_properties(deploy_slurm_job PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                     ENVIRONMENT "${DDQ_TEST_ENV}")

# deploy/k8s validated against the Kubernetes schemas (npm kubernetes-models).
add_test(NAME deploy_k8s_manifests
         COMMAND ${PROJECT_SOURCE_DIR}/tests/k8s_test.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:ddq>)
set_tests_properties(deploy_k8s_manifests PROPERTIES SKIP_RETURN_CODE 77)

# What a killed test leaves (namespaces, temp folders, shared memory) is swept before the first
# test and after the last (every test requires the fixture; tests/sweep.sh says what it removes),
# and a test shows that a test killed midway leaves nothing after the sweep.
add_test(NAME Leftovers.SweepBefore COMMAND ${PROJECT_SOURCE_DIR}/tests/sweep.sh)
add_test(NAME Leftovers.SweepAfter COMMAND ${PROJECT_SOURCE_DIR}/tests/sweep.sh)
set_tests_properties(Leftovers.SweepBefore PROPERTIES FIXTURES_SETUP ddq_leftovers)
set_tests_properties(Leftovers.SweepAfter PROPERTIES FIXTURES_CLEANUP ddq_leftovers)
add_test(NAME Leftovers.AKilledTestLeavesNothingAfterTheSweep
         COMMAND ${PROJECT_SOURCE_DIR}/tests/leftovers_test.sh $<TARGET_FILE:fault_tests>
                 ${PROJECT_SOURCE_DIR}/tests/sweep.sh)
set_tests_properties(Leftovers.AKilledTestLeavesNothingAfterTheSweep PROPERTIES
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300 ENVIRONMENT "${DDQ_TEST_ENV}")

# Debian 12's stock /etc/hosts (::1 localhost first), in a mount namespace of the test's own.
add_test(NAME Hosts.StockDebianLocalhostIsServedAndDialledOnOneFamily
         COMMAND ${PROJECT_SOURCE_DIR}/tests/stock_hosts_test.sh ${CMAKE_BINARY_DIR}
                 $<TARGET_FILE:ddq>
                 ${PROJECT_SOURCE_DIR}/docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq)
set_tests_properties(Hosts.StockDebianLocalhostIsServedAndDialledOnOneFamily PROPERTIES
                     SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT "${DDQ_TEST_ENV}")

# The README's sh examples parse, and every ddq command in them names real options.
add_test(NAME Readme.ShExamplesParseAndNameRealOptions
         COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/readme_test.py ${PROJECT_SOURCE_DIR}/README.md
                 $<TARGET_FILE:ddq>)
set_tests_properties(Readme.ShExamplesParseAndNameRealOptions PROPERTIES ENVIRONMENT "${DDQ_TEST_ENV}")

# docs/results/ keeps what the docs cite (docs/RESULTS.md, "What docs/results/ keeps").
add_test(NAME Results.EveryFolderIsCitedAndEveryCitationExists
         COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/results_test.py ${PROJECT_SOURCE_DIR})

# Manifest, install and machine checks: what they check is the same in every build tree, so
# scripts/test runs them once, in Release (label "once"; the sanitizer trees run -LE once).
set_property(TEST Deps.PolicyAndObservationLinkNeitherBox2dNorTheLearner
                  Package.AConsumerBuiltAgainstTheInstallLoadsASnapshotAndActs deploy_units_verify
                  deploy_slurm_job deploy_k8s_manifests Leftovers.AKilledTestLeavesNothingAfterTheSweep
                  Hosts.StockDebianLocalhostIsServedAndDialledOnOneFamily
                  Readme.ShExamplesParseAndNameRealOptions
                  Results.EveryFolderIsCitedAndEveryCitationExists
             APPEND PROPERTY LABELS once)

# The script tests of this folder need the sweep too (ddq_add_test's gtest ones have it already).
get_property(ddq_script_tests DIRECTORY PROPERTY TESTS)
foreach(t ${ddq_script_tests})
  if(NOT t MATCHES "^Leftovers\\.Sweep")
    set_property(TEST ${t} APPEND PROPERTY FIXTURES_REQUIRED ddq_leftovers)
  endif()
endforeach()

# ddq train's supervision (docs/SERVICE.md, "Supervision"): a crash loop in every tree; the
# soak, two training runs, in Release only (label "soak"; the sanitizer trees run -LE soak).
ddq_add_test(supervision_tests SOURCES supervision_test.cc LIBS nlohmann_json::nlohmann_json)
ddq_add_test(soak_tests SOURCES soak_test.cc LIBS nlohmann_json::nlohmann_json LABELS soak)
foreach(t supervision_tests soak_tests)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR})
  add_dependencies(${t} ddq)
endforeach()

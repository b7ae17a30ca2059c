include(GoogleTest)

# One binary per source folder mirror; tests read configs relative to the
# source tree through DEHP_SOURCE_DIR.
function(dehp_test name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${DEHP_WARNINGS})
  target_compile_definitions(${name} PRIVATE DEHP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE dehp_common GTest::gtest_main)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

dehp_test(common_test
  common/chunk_shape_test.cc
  common/metrics_file_test.cc
  common/npy_test.cc
  common/rng_test.cc
  common/text_config_test.cc
  common/thread_pool_test.cc)

dehp_test(common_nn_test
  common/nn/gemm_test.cc
  common/nn/half_test.cc
  common/nn/layers_test.cc
  common/nn/optim_test.cc
  common/nn/packed_matrix_test.cc)

dehp_test(common_diffusion_test
  common/diffusion/chunk_sampler_test.cc
  common/diffusion/diffusion_mlp_test.cc
  common/diffusion/diffusion_trainer_test.cc
  common/diffusion/noise_schedule_test.cc
  common/diffusion/normalizer_test.cc
  common/diffusion/policy_checkpoint_test.cc)

dehp_test(common_dehp_test
  common/dehp/distributional_critic_test.cc
  common/dehp/execution_horizon_head_test.cc
  common/dehp/transition_codec_test.cc
  common/dehp/head_checkpoint_test.cc
  common/dehp/episode_tally_test.cc
  common/dehp/train_config_test.cc)

dehp_test(learner_test
  learner/ppo_loss_test.cc
  learner/ppo_updater_test.cc
  learner/dehp_learner_test.cc
  learner/known_answer_test.cc
  learner/step_discounted_gae_test.cc)
target_link_libraries(learner_test PRIVATE dehp_learner)

dehp_test(common_dataset_test common/dataset/demo_file_test.cc)
target_link_libraries(common_dataset_test PRIVATE dehp_dataset)

dehp_test(tools_test tools/restart_policy_test.cc tools/progress_test.cc tools/horizon_trace_test.cc
  ${PROJECT_SOURCE_DIR}/tools/dehp/progress.cc ${PROJECT_SOURCE_DIR}/tools/dehp/horizon_trace.cc)
target_include_directories(tools_test PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tools_test PRIVATE dehp_actor absl::time absl::strings)

dehp_test(actor_test actor/point_insert_test.cc actor/speed_cut_horizon_test.cc
  actor/strategies_test.cc
  actor/stage_oracle_test.cc
  actor/task_facts_test.cc
  actor/rollout_test.cc)
target_link_libraries(actor_test PRIVATE dehp_actor)

add_executable(learner_reference_dump learner/reference_dump.cc)
target_compile_options(learner_reference_dump PRIVATE ${DEHP_WARNINGS})
target_link_libraries(learner_reference_dump PRIVATE dehp_learner absl::str_format)
add_test(NAME gae_matches_python_reference
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/gae_reference_test.sh
                 $<TARGET_FILE:learner_reference_dump>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# End-to-end checks through the dehp binary and the PyTorch reference.
add_test(NAME parity_with_pytorch
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/parity_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME pipeline_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/pipeline_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME robomimic_layout
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/robomimic_layout_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME table1_builder
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/table1_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME system_study_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/system_study_test.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:dehp>)
set_tests_properties(system_study_end_to_end PROPERTIES TIMEOUT 300)
add_test(NAME demo_scale_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/demo_scale_test.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:dehp>)
set_tests_properties(demo_scale_end_to_end PROPERTIES TIMEOUT 300)
add_test(NAME experiment_session
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/session_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(experiment_session PROPERTIES TIMEOUT 60)
add_test(NAME experiment_summaries
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/experiment_summaries_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(parity_with_pytorch cli_end_to_end pipeline_end_to_end PROPERTIES TIMEOUT 600)
add_test(NAME install_and_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 300)

add_executable(expert_probe actor/expert_probe.cc)
target_compile_options(expert_probe PRIVATE ${DEHP_WARNINGS})
target_link_libraries(expert_probe PRIVATE dehp_actor)
add_executable(policy_probe actor/policy_probe.cc)
target_compile_options(policy_probe PRIVATE ${DEHP_WARNINGS})
target_link_libraries(policy_probe PRIVATE dehp_actor)

dehp_test(actor_multi_insertion_test actor/multi_insertion_test.cc)
target_link_libraries(actor_multi_insertion_test PRIVATE dehp_actor)

# Every task against the contract of actor/task.h and actor/env.h.
dehp_test(actor_task_contract_test actor/task_contract_test.cc)
target_link_libraries(actor_task_contract_test PRIVATE dehp_actor)

# The arm experts' golden traces hold for the default x86-64-v3 build only.
dehp_test(actor_golden_trace_test actor/golden_trace_test.cc)
target_link_libraries(actor_golden_trace_test PRIVATE dehp_actor)
if(DEHP_ARCH_FLAGS STREQUAL "-march=x86-64-v3")
  target_compile_definitions(actor_golden_trace_test PRIVATE DEHP_GOLDEN_TRACES_HOLD=1)
endif()

# Two-process actor-learner test over gRPC on localhost.
add_executable(service_probe learner/service_probe.cc)
target_compile_options(service_probe PRIVATE ${DEHP_WARNINGS})
target_link_libraries(service_probe PRIVATE dehp_actor_client)
add_test(NAME service_two_process
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/service_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
                 $<TARGET_FILE:service_probe>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(service_two_process PROPERTIES TIMEOUT 300)
# Async mode (max_policy_lag, SIGKILLed actors: restart and eviction) and
# credentials (bearer token, --status_open, mTLS with openssl-made certs).
add_test(NAME service_async
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/service_async_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME service_security
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/service_security_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
                 $<TARGET_FILE:service_probe>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# Stalled and impersonating peers: SIGSTOPped actor evicted and back, the
# iteration deadline, a live id not taken over, weights-only subscribers.
add_test(NAME service_stalls
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/service_stall_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
                 $<TARGET_FILE:service_probe>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# Descriptor exhaustion: the listener is rebuilt once gRPC stops accepting.
add_test(NAME service_fd_exhaustion
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/service_fd_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(service_stalls service_fd_exhaustion PROPERTIES TIMEOUT 300)
# `dehp train`: supervised learner + actors, crash restarts, Ctrl-C and resume.
add_test(NAME train_two_process
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/train_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(service_async service_security train_two_process PROPERTIES TIMEOUT 300)
# tools/python/dehp_status.py against a real learner and actor (skips, printing
# SKIPPED, when python3 lacks grpc), and a learner and two actors in separate
# network namespaces joined by veths (needs root; otherwise SKIPPED).
add_test(NAME python_status_client
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/python_status_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME service_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/netns_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(python_status_client service_netns PROPERTIES TIMEOUT 300
                     SKIP_REGULAR_EXPRESSION "SKIPPED:")

dehp_test(actor_bimanual_insertion_test actor/bimanual_insertion_test.cc)
target_link_libraries(actor_bimanual_insertion_test PRIVATE dehp_actor)

dehp_test(actor_leg_assembly_test actor/leg_assembly_test.cc)
target_link_libraries(actor_leg_assembly_test PRIVATE dehp_actor)

dehp_test(learner_service_test
  learner/service/iteration_buffer_test.cc
  learner/service/transition_validator_test.cc
  learner/service/checkpoint_dir_test.cc
  learner/service/server_security_test.cc
  learner/service/listener_watchdog_test.cc
  learner/service/evaluation_board_test.cc
  learner/service/serial_worker_test.cc)
target_link_libraries(learner_service_test PRIVATE dehp_learner_service)

# The service against an in-process server, with the actor's real client.
dehp_test(learner_service_inprocess_test learner/service/learner_service_test.cc)
target_link_libraries(learner_service_inprocess_test PRIVATE dehp_learner_service dehp_actor_client)
dehp_test(actor_client_inprocess_test actor/client/dehp_actor_test.cc)
target_link_libraries(actor_client_inprocess_test PRIVATE dehp_learner_service dehp_actor_client)

# deploy/: the Slurm batch script on a one-node Slurm cluster the test starts
# (needs root and slurm-wlm + munge; otherwise it prints SKIPPED and exits 0),
# and an offline check of the Kubernetes manifests and the Containerfile.
add_test(NAME deploy_slurm_requeue_resume
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/slurm_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_slurm_requeue_resume PROPERTIES TIMEOUT 300
                     SKIP_REGULAR_EXPRESSION "SKIPPED:")
# Four slurmd nodes in network namespaces, the job on three, one actor node killed:
# requeue, resume, nothing double-counted (tests/tools/slurm_multinode_test.sh; ~2 min).
add_test(NAME deploy_slurm_multinode
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/slurm_multinode_test.sh $<TARGET_FILE:dehp>
                 $<TARGET_FILE:dehp-learner> $<TARGET_FILE:dehp-actor>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_slurm_multinode PROPERTIES TIMEOUT 600
                     SKIP_REGULAR_EXPRESSION "SKIPPED:" RUN_SERIAL TRUE)
# The image built for real and trained in containers (tests/tools/container_test.sh):
# opt-in, DEHP_CONTAINER_TEST=1 (it compiles the project inside the image); otherwise
# SKIPPED.
add_test(NAME deploy_container
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/container_test.sh $<TARGET_FILE:dehp>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_container PROPERTIES TIMEOUT 3600
                     SKIP_REGULAR_EXPRESSION "SKIPPED:")
add_test(NAME deploy_k8s_manifests
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/k8s_manifests_test.py
                 ${PROJECT_SOURCE_DIR}/deploy)
set_tests_properties(deploy_k8s_manifests PROPERTIES TIMEOUT 60)

# Abseil's thread-safety annotations, checked by clang -Wthread-safety over
# every translation unit that uses them (GCC ignores them).
add_test(NAME thread_safety_annotations
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/thread_safety_check.py
                 ${CMAKE_BINARY_DIR}/compile_commands.json ${PROJECT_SOURCE_DIR})
set_tests_properties(thread_safety_annotations PROPERTIES TIMEOUT 600
                     SKIP_REGULAR_EXPRESSION "SKIPPED:")

# The learner does not link the simulator (issue 19 item 1).
add_test(NAME learner_links_no_mujoco
         COMMAND sh -c "! ldd \"$1\" | grep -i mujoco" sh $<TARGET_FILE:dehp-learner>)

# Headless rendering (EGL on Mesa) of every task.
dehp_test(actor_render_test actor/render_test.cc actor/sim_state_test.cc)
target_link_libraries(actor_render_test PRIVATE dehp_actor dehp_render)

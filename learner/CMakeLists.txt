# The DEHP learner: chunk-level GAE, the PPO loss and updater (transport-
# independent, shared by the single-process trainer and the gRPC service).
add_library(dehp_learner
  service/checkpoint_dir.cc
  dehp_learner.cc
  metrics_row.cc
  ppo_loss.cc
  ppo_updater.cc
  step_discounted_gae.cc
)
add_library(dehp::learner ALIAS dehp_learner)
set_target_properties(dehp_learner PROPERTIES EXPORT_NAME learner)
target_compile_options(dehp_learner PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_learner PUBLIC dehp_common)
install(TARGETS dehp_learner EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dehp/learner
        FILES_MATCHING PATTERN "*.h")

# The gRPC learner service (sync mode) and the dehp-learner executable.
add_library(dehp_learner_service
  service/iteration_buffer.cc
  service/serial_worker.cc
  service/server_security.cc
  service/evaluation_board.cc
  service/learner_service.cc
  service/listener_watchdog.cc
  service/training_loop.cc
  service/transition_validator.cc
  service/weights_publisher.cc
)
target_compile_options(dehp_learner_service PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_learner_service PUBLIC dehp_learner dehp_service_proto
                      PRIVATE absl::str_format absl::time)
add_executable(dehp-learner dehp_learner_main.cc)
target_compile_options(dehp-learner PRIVATE ${DEHP_WARNINGS})
# No dehp_actor: the learner never links the simulator (its shapes come from
# the base policy, the task's facts from common/dehp/task_setup.h).
target_link_libraries(dehp-learner PRIVATE dehp_learner_service gRPC::grpc++_reflection absl::flags absl::flags_reflection
                      absl::flags_parse absl::flags_usage absl::time)
install(TARGETS dehp-learner RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(dehp
  dehp/bench.cc
  dehp/bench_envs.cc
  dehp/bench_service.cc
  dehp/collect.cc
  dehp/demo.cc
  dehp/eval_commands.cc
  dehp/evaluate.cc
  dehp/head_file.cc
  dehp/flags.cc
  dehp/main.cc
  dehp/parity_dump.cc
  dehp/pretrain.cc
  dehp/progress.cc
  dehp/status.cc
  dehp/task_flags.cc
  dehp/train.cc
  dehp/train_local.cc
  dehp/weights_commands.cc
  dehp/weights_dir.cc
)
target_compile_options(dehp PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp PRIVATE dehp_common dehp_actor dehp_actor_client dehp_dataset dehp_learner dehp_learner_service absl::flags absl::flags_parse absl::flags_usage
                                   absl::str_format absl::time)
install(TARGETS dehp EXPORT dehpTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/reference/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp/reference
        PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp/configs)

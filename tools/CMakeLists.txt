add_executable(dehp
  dehp/bench.cc
  dehp/bench_envs.cc
  dehp/bench_learner.cc
  dehp/bench_load.cc
  dehp/bench_record.cc
  dehp/bench_service.cc
  dehp/collect.cc
  dehp/demo.cc
  dehp/eval_commands.cc
  dehp/horizon_trace.cc
  dehp/evaluate.cc
  dehp/head_file.cc
  dehp/live_eval.cc
  dehp/supervisor.cc
  dehp/train_comparison.cc
  dehp/train_processes.cc
  dehp/video.cc
  dehp/flags.cc
  dehp/main.cc
  dehp/parity_dump.cc
  dehp/pretrain.cc
  dehp/replay.cc
  dehp/progress.cc
  dehp/status.cc
  dehp/task_flags.cc
  dehp/train.cc
  dehp/train_local.cc
  dehp/weights_commands.cc
  dehp/weights_dir.cc
)
target_compile_options(dehp PRIVATE ${DEHP_WARNINGS})
# The commit this binary is built from, for benchmark records (bench_record.cc):
# regenerated at every build, rewritten only when it changes.
add_custom_target(dehp_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/dehp_build_info.h
          -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/dehp_build_info.h
  COMMENT "dehp: recording the source commit")
add_dependencies(dehp dehp_build_info)
target_include_directories(dehp PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# Where `dehp eval --head` finds its heatmap plotter when not run from the
# repository root (DEHP_PLOT_HEATMAP overrides both).
target_compile_definitions(dehp PRIVATE
  DEHP_PLOT_HEATMAP_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/dehp/plot_heatmap.py")
target_link_libraries(dehp PRIVATE dehp_common dehp_actor dehp_render dehp_actor_client dehp_dataset dehp_learner dehp_learner_service absl::flags absl::flags_parse absl::flags_reflection absl::flags_usage
                                   absl::str_format absl::time)
install(TARGETS dehp EXPORT dehpTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/reference/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp/reference
        PATTERN "__pycache__" EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/tools/experiments/plot_heatmap.py DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dehp/configs)

add_library(dehp_common
  checkpoint.cc
  chunk_shape.cc
  crc32c.cc
  file_io.cc
  log.cc
  metrics_file.cc
  npy.cc
  rng.cc
  text_config.cc
  thread_pool.cc
  nn/adamw.cc
  nn/ema.cc
  nn/gemm.cc
  nn/layer_norm.cc
  nn/linear.cc
  nn/lr_schedule.cc
  nn/mish.cc
  nn/mlp.cc
  nn/packed_matrix.cc
  nn/tensor_codec.cc
  nn/half.cc
  nn/residual_mlp.cc
  nn/time_embedding.cc
  dehp/categorical.cc
  dehp/distributional_critic.cc
  dehp/execution_horizon_head.cc
  dehp/episode_tally.cc
  dehp/obs_bounds.cc
  dehp/head_checkpoint.cc
  dehp/task_setup.cc
  dehp/transition_codec.cc
  diffusion/chunk_sampler.cc
  diffusion/diffusion_mlp.cc
  diffusion/diffusion_trainer.cc
  diffusion/noise_schedule.cc
  diffusion/normalizer.cc
  diffusion/policy.cc
  diffusion/policy_checkpoint.cc
  diffusion/synthetic_reach.cc
)
add_library(dehp::common ALIAS dehp_common)
set_target_properties(dehp_common PROPERTIES EXPORT_NAME common)
target_compile_options(dehp_common PRIVATE ${DEHP_WARNINGS} PUBLIC ${DEHP_ARCH_FLAGS})
target_include_directories(dehp_common PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/dehp>)
target_link_libraries(dehp_common
  PUBLIC dehp_proto Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
         absl::synchronization Threads::Threads
  PRIVATE absl::str_format)
if(DEHP_USE_OPENBLAS)
  target_compile_definitions(dehp_common PRIVATE DEHP_HAVE_OPENBLAS)
  target_include_directories(dehp_common PRIVATE ${OpenBLAS_INCLUDE_DIRS})
  target_link_libraries(dehp_common PUBLIC ${OpenBLAS_LIBRARIES})
endif()

install(TARGETS dehp_common EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dehp/common
        FILES_MATCHING PATTERN "*.h")
add_subdirectory(dataset)

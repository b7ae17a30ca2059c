# The DEHP learner: chunk-level GAE, the PPO loss and updater (transport-
# independent, shared by the single-process trainer and the gRPC service).
add_library(dehp_learner
  dehp_learner.cc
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
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/learner
        FILES_MATCHING PATTERN "*.h")

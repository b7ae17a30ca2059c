# The actor library: MuJoCo tasks (one file each under tasks/; the arm tasks
# keep their scripted experts in a *_expert.cc beside it), the Gymnasium-like
# Env wrapper and the batched env runner.
add_library(dehp_actor
  batched_envs.cc
  env.cc
  mujoco_util.cc
  task.cc
  rollout.cc
  speed_cut_horizon.cc
  horizon_strategy.cc
  strategies.cc
  stage_oracle.cc
  run_setup.cc
  tasks/capsule_arm.cc
  tasks/bimanual_insertion.cc
  tasks/bimanual_insertion_expert.cc
  tasks/leg_assembly.cc
  tasks/leg_assembly_expert.cc
  tasks/multi_insertion.cc
  tasks/multi_insertion_expert.cc
  tasks/point_insert.cc
)
add_library(dehp::actor ALIAS dehp_actor)
set_target_properties(dehp_actor PROPERTIES EXPORT_NAME actor)
target_compile_options(dehp_actor PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_actor PUBLIC dehp_common mujoco::mujoco PRIVATE absl::str_format)
install(TARGETS dehp_actor EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dehp/actor
        FILES_MATCHING PATTERN "*.h")

# Headless rendering (EGL on Mesa's surfaceless platform), for the dehp CLI's
# videos; the actor process does not link it.
find_library(DEHP_EGL_LIBRARY EGL REQUIRED)
add_library(dehp_render render/offscreen_renderer.cc)
target_compile_options(dehp_render PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_render PUBLIC dehp_common mujoco::mujoco absl::status absl::strings
                      PRIVATE ${DEHP_EGL_LIBRARY})

# The gRPC actor client (sync and async mode) and the dehp-actor executable.
add_library(dehp_actor_client
  client/iteration_collector.cc
  client/learner_client.cc
  client/dehp_actor.cc
  client/security_flags.cc
)
target_compile_options(dehp_actor_client PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_actor_client PUBLIC dehp_actor dehp_service_proto
                      PRIVATE absl::flags absl::time)
add_executable(dehp-actor dehp_actor_main.cc)
target_compile_options(dehp-actor PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp-actor PRIVATE dehp_actor_client absl::flags absl::flags_parse absl::flags_reflection
                      absl::flags_usage absl::time)
install(TARGETS dehp-actor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

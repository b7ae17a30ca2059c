# The actor library: MuJoCo tasks (one file each under tasks/), scripted
# experts, the Gymnasium-like Env wrapper and the batched env runner.
add_library(dehp_actor
  batched_envs.cc
  env.cc
  mujoco_util.cc
  task.cc
  rollout.cc
  tasks/multi_insertion.cc
  tasks/point_insert.cc
)
add_library(dehp::actor ALIAS dehp_actor)
set_target_properties(dehp_actor PROPERTIES EXPORT_NAME actor)
target_compile_options(dehp_actor PRIVATE ${DEHP_WARNINGS})
target_link_libraries(dehp_actor PUBLIC dehp_common mujoco::mujoco PRIVATE absl::str_format)
install(TARGETS dehp_actor EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/actor
        FILES_MATCHING PATTERN "*.h")

# The actor library (MuJoCo tasks, batched envs, rollout, gRPC client) lands
# with the task-suite and service issues; until then it only carries the
# dependency edge actor -> common so that dependents link the right things.
add_library(dehp_actor INTERFACE)
add_library(dehp::actor ALIAS dehp_actor)
set_target_properties(dehp_actor PROPERTIES EXPORT_NAME actor)
target_link_libraries(dehp_actor INTERFACE dehp_common)
install(TARGETS dehp_actor EXPORT dehpTargets)

# The learner library (GAE, PPO, gRPC service) lands with the learning-core
# and service issues; until then it only carries the edge learner -> common.
add_library(dehp_learner INTERFACE)
add_library(dehp::learner ALIAS dehp_learner)
set_target_properties(dehp_learner PROPERTIES EXPORT_NAME learner)
target_link_libraries(dehp_learner INTERFACE dehp_common)
install(TARGETS dehp_learner EXPORT dehpTargets)

// Defaults of a DEHP TrainConfig (dehp.proto), resolved in one place so that
// the distributed learner and its actors agree on what a run collects.
// Mirrors tools/dehp/train_local.cc's resolution.
#ifndef DEHP_COMMON_DEHP_TRAIN_CONFIG_H_
#define DEHP_COMMON_DEHP_TRAIN_CONFIG_H_

#include "dehp/v1/dehp.pb.h"

namespace dehp {

inline v1::TrainConfig ResolveTrainConfig(v1::TrainConfig c) {
  if (c.envs() <= 0) c.set_envs(32);
  if (c.steps_per_env() <= 0) c.set_steps_per_env(64);
  if (c.iterations() <= 0) c.set_iterations(50);
  if (c.eval_every() == 0) c.set_eval_every(10);
  if (c.eval_episodes() <= 0) c.set_eval_episodes(100);
  if (c.checkpoint_every() <= 0) c.set_checkpoint_every(5);
  if (c.keep_checkpoints() <= 0) c.set_keep_checkpoints(3);
  if (c.seed() == 0) c.set_seed(1);
  return c;
}

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_TRAIN_CONFIG_H_

// A small random policy for sampler, trainer and checkpoint tests.
#ifndef DEHP_TESTS_COMMON_DIFFUSION_TEST_POLICY_H_
#define DEHP_TESTS_COMMON_DIFFUSION_TEST_POLICY_H_

#include <memory>

#include "common/diffusion/policy.h"
#include "common/rng.h"
#include "gtest/gtest.h"

namespace dehp::diffusion {

inline v1::PolicySpec TestSpec(bool layernorm = false) {
  v1::PolicySpec spec;
  v1::DiffusionMlpConfig* m = spec.mutable_model();
  *m->mutable_shape() = ToProto(ChunkShape{5, 3, 4});
  m->set_time_dim(16);
  for (int i = 0; i < 3; ++i) m->add_mlp_dims(48);
  m->add_cond_mlp_dims(32);
  m->add_cond_mlp_dims(8);
  m->set_use_layernorm(layernorm);
  return spec;
}

inline v1::NormStats TestStats(int obs_dim, int action_dim) {
  v1::NormStats n;
  for (int i = 0; i < obs_dim; ++i) {
    n.add_obs_min(-1.0f - i);
    n.add_obs_max(1.0f + i);
  }
  for (int i = 0; i < action_dim; ++i) {
    n.add_action_min(-0.5f);
    n.add_action_max(0.25f * (i + 1));
  }
  return n;
}

// TestSpec's network for the given shapes (e.g. a task's), randomly
// initialised from seed.
inline std::unique_ptr<DiffusionPolicy> MakeTestPolicy(int obs_dim, int action_dim, int horizon,
                                                       uint64_t seed, bool layernorm = false) {
  v1::PolicySpec spec = TestSpec(layernorm);
  *spec.mutable_model()->mutable_shape() = ToProto(ChunkShape{obs_dim, action_dim, horizon});
  auto policy =
      DiffusionPolicy::Create(spec.model(), spec.sampler(), TestStats(obs_dim, action_dim));
  EXPECT_TRUE(policy.ok()) << policy.status();
  Rng rng(seed);
  (*policy)->model().InitializeDefault(&rng);
  return std::move(*policy);
}

inline std::unique_ptr<DiffusionPolicy> MakeTestPolicy(uint64_t seed, bool layernorm = false) {
  const ChunkShape s = ChunkShapeOf(TestSpec(layernorm).model());
  return MakeTestPolicy(s.obs_dim, s.action_dim, s.horizon, seed, layernorm);
}

}  // namespace dehp::diffusion

#endif  // DEHP_TESTS_COMMON_DIFFUSION_TEST_POLICY_H_

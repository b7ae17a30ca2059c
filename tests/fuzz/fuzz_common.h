// The fixed run the fuzz targets check inputs against: point_insert-like
// shapes, small networks, and an abort() for every broken invariant (an
// abort is what libFuzzer reports as a finding).
#ifndef DEHP_TESTS_FUZZ_FUZZ_COMMON_H_
#define DEHP_TESTS_FUZZ_FUZZ_COMMON_H_

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "common/diffusion/normalizer.h"
#include "dehp/v1/dehp.pb.h"
#include "learner/dehp_learner.h"

namespace dehp::fuzz {

constexpr int kObsDim = 4, kActionDim = 2, kHorizon = 4;

inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
    std::abort();
  }
}

inline v1::TrainConfig TinyTrainConfig() {
  v1::TrainConfig tc;
  tc.mutable_head()->add_hidden_dims(8);
  tc.mutable_critic()->add_hidden_dims(8);
  tc.mutable_critic()->set_atoms(11);
  tc.mutable_critic()->set_v_min(0);
  tc.mutable_critic()->set_v_max(1);
  tc.mutable_ppo()->set_epochs(1);
  tc.mutable_ppo()->set_minibatch_size(8);
  tc.set_envs(8);
  tc.set_steps_per_env(4);
  return tc;
}

inline std::unique_ptr<DehpLearner> TinyLearner() {
  absl::StatusOr<diffusion::MinMaxNormalizer> norm = diffusion::MinMaxNormalizer::Create(
      std::vector<float>(kObsDim, -1.0f), std::vector<float>(kObsDim, 1.0f));
  Require(norm.ok(), "normaliser");
  absl::StatusOr<std::unique_ptr<DehpLearner>> l =
      DehpLearner::Create(LearnerSpecFor(kObsDim, kActionDim, kHorizon, TinyTrainConfig()), *norm);
  Require(l.ok(), "tiny learner");
  return std::move(*l);
}

template <typename List>
bool AllFinite(const List& params) {
  for (const auto* p : params) {
    if (!p->value.allFinite()) return false;
  }
  return true;
}

}  // namespace dehp::fuzz

#endif  // DEHP_TESTS_FUZZ_FUZZ_COMMON_H_

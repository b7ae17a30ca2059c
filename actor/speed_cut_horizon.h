// A training-free horizon strategy (issue 14, item 2): cut the chunk at a
// slow point of its own predicted motion, as PACE does (the robot is about to
// stop or turn there, so replanning costs least). It needs no extra base-policy
// calls.
//
// Source: the speed-profile cut described for PACE in issue 14 (a chunk is cut
// where the commanded speed drops). Simplification, ours: the "speed" of step
// i is the norm of the chunk's position command at step i, actions
// [0, position_dims) unnormalised (the Δposition of multi_insertion and
// point_insert); the cut is the first step i >= min_h whose speed is a local
// minimum (not above both neighbours' speed) and at most `fraction` of the
// chunk's peak speed; without one, the whole chunk (h = H) runs.
#ifndef DEHP_ACTOR_SPEED_CUT_HORIZON_H_
#define DEHP_ACTOR_SPEED_CUT_HORIZON_H_

#include <vector>

#include "actor/rollout.h"
#include "common/diffusion/normalizer.h"

namespace dehp::actor {

// h in 1..H for one unnormalised chunk (H rows, action_dim columns).
int SpeedCut(const nn::MatrixF& chunk, int position_dims, double fraction, int min_h);

class SpeedCutHorizon : public HorizonPolicy {
 public:
  // action_norm is borrowed (the base policy's); horizon = H.
  SpeedCutHorizon(const diffusion::MinMaxNormalizer* action_norm, int horizon, int position_dims,
                  double fraction, int min_h)
      : action_norm_(action_norm),
        horizon_(horizon),
        position_dims_(position_dims),
        fraction_(fraction),
        min_h_(min_h) {}
  void Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n, const std::vector<Rng*>& rngs,
              std::vector<int>* h, std::vector<double>* logp) override;

 private:
  const diffusion::MinMaxNormalizer* action_norm_;
  int horizon_, position_dims_;
  double fraction_;
  int min_h_;
  nn::MatrixF rows_n_, rows_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_SPEED_CUT_HORIZON_H_

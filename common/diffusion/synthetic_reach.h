// A built-in synthetic chunk dataset for the quick start and tests: a point
// at p in [-1, 1]^2 reaches for a goal g with a speed-limited proportional
// step, a_j = clip(0.25 (g - p_j), +-0.08), p_{j+1} = p_j + a_j.
// obs = [p, g] (4), action = a_j (2), chunk = H consecutive actions.
#ifndef DEHP_COMMON_DIFFUSION_SYNTHETIC_REACH_H_
#define DEHP_COMMON_DIFFUSION_SYNTHETIC_REACH_H_

#include "common/nn/tensor.h"
#include "common/rng.h"

namespace dehp::diffusion {

inline constexpr int kReachObsDim = 4;
inline constexpr int kReachActionDim = 2;

struct ChunkDataset {
  nn::MatrixF obs;     // (N, obs_dim) raw
  nn::MatrixF chunks;  // (N, H * action_dim) raw, row-major over (H, A)
};

ChunkDataset MakeSyntheticReach(int num_samples, int horizon, Rng* rng);

// The expert's chunk for each observation row (N, H * 2).
nn::MatrixF ReachExpertChunks(const nn::MatrixF& obs, int horizon);

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_SYNTHETIC_REACH_H_

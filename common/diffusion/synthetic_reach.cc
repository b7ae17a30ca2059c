#include "common/diffusion/synthetic_reach.h"

#include <algorithm>

namespace dehp::diffusion {

nn::MatrixF ReachExpertChunks(const nn::MatrixF& obs, int horizon) {
  nn::MatrixF chunks(obs.rows(), horizon * kReachActionDim);
  for (Eigen::Index n = 0; n < obs.rows(); ++n) {
    float p[2] = {obs(n, 0), obs(n, 1)};
    const float g[2] = {obs(n, 2), obs(n, 3)};
    for (int j = 0; j < horizon; ++j) {
      for (int d = 0; d < 2; ++d) {
        const float a = std::clamp(0.25f * (g[d] - p[d]), -0.08f, 0.08f);
        chunks(n, j * kReachActionDim + d) = a;
        p[d] += a;
      }
    }
  }
  return chunks;
}

ChunkDataset MakeSyntheticReach(int num_samples, int horizon, Rng* rng) {
  ChunkDataset data;
  data.obs.resize(num_samples, kReachObsDim);
  for (Eigen::Index i = 0; i < data.obs.size(); ++i) {
    data.obs.data()[i] = static_cast<float>(2.0 * rng->Uniform() - 1.0);
  }
  data.chunks = ReachExpertChunks(data.obs, horizon);
  return data;
}

}  // namespace dehp::diffusion

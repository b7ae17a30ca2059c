// A downstream project: find_package(dehp), link dehp::common, sample a chunk.
#include <cstdio>

#include "common/diffusion/chunk_sampler.h"

int main() {
  dehp::v1::DiffusionMlpConfig m;
  *m.mutable_shape() = dehp::ToProto(dehp::ChunkShape{3, 2, 4});
  m.set_time_dim(16);
  for (int i = 0; i < 3; ++i) m.add_mlp_dims(32);
  dehp::v1::NormStats n;
  for (int i = 0; i < 3; ++i) n.add_obs_min(-1), n.add_obs_max(1);
  for (int i = 0; i < 2; ++i) n.add_action_min(-1), n.add_action_max(1);
  auto policy = dehp::diffusion::DiffusionPolicy::Create(m, {}, n);
  if (!policy.ok()) return 1;
  dehp::Rng init(1);
  (*policy)->model().InitializeDefault(&init);
  dehp::diffusion::ChunkSampler sampler(policy->get());
  std::vector<dehp::Rng> rngs = {dehp::Rng(2)};
  dehp::nn::MatrixF obs = dehp::nn::MatrixF::Zero(1, 3), chunk;
  sampler.SampleDdim(obs, absl::MakeSpan(rngs), &chunk);
  std::printf("consumer sampled a %ldx%ld chunk\n", static_cast<long>(chunk.rows()),
              static_cast<long>(chunk.cols()));
  return chunk.allFinite() ? 0 : 1;
}

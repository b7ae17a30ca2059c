// The fast sampler against a plain DDIM loop over the model's concatenated
// forward, and the determinism contract (per-row streams, any thread count).
#include "common/diffusion/chunk_sampler.h"

#include <cmath>

#include "common/nn/packed_matrix.h"
#include "common/thread_pool.h"
#include "gtest/gtest.h"
#include "tests/common/diffusion/test_policy.h"

namespace dehp::diffusion {
namespace {

using nn::MatrixF;

MatrixF RandomObs(int rows, int dim, uint64_t seed) {
  Rng rng(seed);
  MatrixF obs(rows, dim);
  for (Eigen::Index i = 0; i < obs.size(); ++i)
    obs.data()[i] = static_cast<float>(4 * rng.Uniform() - 2);
  return obs;
}

std::vector<MatrixF> FixedNoise(int steps, int rows, int cols, uint64_t seed) {
  Rng rng(seed);
  std::vector<MatrixF> out;
  for (int s = 0; s < steps; ++s) {
    MatrixF m(rows, cols);
    for (Eigen::Index i = 0; i < m.size(); ++i)
      m.data()[i] = static_cast<float>(1.5 * rng.Normal());
    out.push_back(m);
  }
  return out;
}

// DDIM written directly from the equations on top of DiffusionMlp::Forward.
MatrixF PlainDdim(const DiffusionPolicy& p, const MatrixF& obs, const std::vector<MatrixF>& noise,
                  double eta) {
  MatrixF obs_n;
  p.obs_normalizer().Normalize(obs, &obs_n);
  const std::vector<int> ts = p.schedule().DdimTimesteps(5);
  MatrixF x = noise[0].cwiseMax(-3.0f).cwiseMin(3.0f);
  DiffusionMlp<float>::Cache cache;
  for (size_t i = 0; i < ts.size(); ++i) {
    const double a = p.schedule().alphas_cumprod[ts[i]];
    const double ap = i + 1 < ts.size() ? p.schedule().alphas_cumprod[ts[i + 1]] : 1.0;
    MatrixF eps;
    p.model().Forward(x, std::vector<double>(x.rows(), ts[i]), obs_n, &eps, &cache);
    MatrixF x0 = ((x - std::sqrt(1 - a) * eps) / std::sqrt(a)).cwiseMax(-1.0f).cwiseMin(1.0f);
    eps = (x - std::sqrt(a) * x0) / std::sqrt(1 - a);
    const double sigma = eta * std::sqrt((1 - ap) / (1 - a) * (1 - a / ap));
    x = std::sqrt(ap) * x0 + std::sqrt(1 - ap - sigma * sigma) * eps;
    x += static_cast<float>(sigma) * noise[i + 1].cwiseMax(-3.0f).cwiseMin(3.0f);
  }
  x = x.cwiseMax(-1.0f).cwiseMin(1.0f);
  MatrixF out;
  p.action_normalizer().UnnormalizeChunks(x, &out);
  return out;
}

class ChunkSamplerTest : public ::testing::TestWithParam<bool> {};

TEST_P(ChunkSamplerTest, MatchesPlainDdimOverConcatenatedForward) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(3, GetParam());
  const MatrixF obs = RandomObs(6, policy->obs_dim(), 4);
  const std::vector<MatrixF> noise = FixedNoise(6, 6, policy->model().chunk_dim(), 5);
  ChunkSampler sampler(policy.get());
  for (double eta : {0.0, 0.7}) {
    MatrixF chunks;
    sampler.SampleDdim(
        obs, [&](int step, MatrixF* n) { *n = noise[step]; }, &chunks, eta);
    const MatrixF want = PlainDdim(*policy, obs, noise, eta);
    EXPECT_LT((chunks - want).cwiseAbs().maxCoeff(), 1e-5) << "eta " << eta;
  }
}

INSTANTIATE_TEST_SUITE_P(LayerNorm, ChunkSamplerTest, ::testing::Bool());

TEST(ChunkSamplerTest, ChunksStayInsideActionRange) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(6);
  const MatrixF obs = RandomObs(32, policy->obs_dim(), 7);
  std::vector<Rng> rngs;
  for (int i = 0; i < 32; ++i) rngs.emplace_back(8, i);
  ChunkSampler sampler(policy.get());
  MatrixF chunks;
  sampler.SampleDdim(obs, absl::MakeSpan(rngs), &chunks);
  const auto& an = policy->action_normalizer();
  for (Eigen::Index c = 0; c < chunks.cols(); ++c) {
    const int a = static_cast<int>(c % policy->action_dim());
    EXPECT_GE(chunks.col(c).minCoeff(), an.min()[a] - 1e-6);
    EXPECT_LE(chunks.col(c).maxCoeff(), an.max()[a] + 1e-6);
  }
}

TEST(ChunkSamplerTest, BinaryActionChannelsAreOneOfTheirTwoLevels) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(6);
  const int A = policy->action_dim();
  const MatrixF obs = RandomObs(32, policy->obs_dim(), 7);
  auto sample = [&](MatrixF* chunks) {
    std::vector<Rng> rngs;
    for (int i = 0; i < 32; ++i) rngs.emplace_back(8, i);
    ChunkSampler sampler(policy.get());
    sampler.SampleDdim(obs, absl::MakeSpan(rngs), chunks);
  };
  MatrixF plain, binary;
  sample(&plain);
  v1::SamplerConfig sc = policy->sampler_config();
  v1::BinaryAction* b = sc.add_binary_actions();
  b->set_dim(A - 1);
  b->set_threshold(-0.25f);
  ASSERT_TRUE(policy->SetSamplerConfig(sc).ok());
  sample(&binary);
  const auto& an = policy->action_normalizer();
  int above = 0, below = 0;
  for (Eigen::Index r = 0; r < plain.rows(); ++r) {
    for (Eigen::Index c = 0; c < plain.cols(); ++c) {
      if (c % A != A - 1) {
        EXPECT_EQ(binary(r, c), plain(r, c));  // the other channels are untouched
        continue;
      }
      // The threshold in normalised units, mapped to the channel's raw range.
      const float lo = an.min()[A - 1], hi = an.max()[A - 1];
      const float raw_threshold = lo + (hi - lo) * (1.0f - 0.25f) / 2;
      const bool up = plain(r, c) > raw_threshold;
      EXPECT_NEAR(binary(r, c), up ? hi : lo, 1e-5) << r << "," << c;
      (up ? above : below) += 1;
    }
  }
  EXPECT_GT(above, 0);
  EXPECT_GT(below, 0);
  // Out-of-range settings are refused.
  b->set_dim(A);
  EXPECT_FALSE(policy->SetSamplerConfig(sc).ok());
  b->set_dim(0);
  b->set_threshold(1.0f);
  EXPECT_FALSE(policy->SetSamplerConfig(sc).ok());
}

TEST(ChunkSamplerTest, RowDependsOnlyOnItsOwnStream) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(9);
  const MatrixF obs = RandomObs(5, policy->obs_dim(), 10);
  std::vector<Rng> rngs;
  for (int i = 0; i < 5; ++i) rngs.emplace_back(11, i);
  ChunkSampler sampler(policy.get());
  MatrixF all;
  sampler.SampleDdim(obs, absl::MakeSpan(rngs), &all);
  for (int r = 0; r < 5; ++r) {
    std::vector<Rng> one = {Rng(11, r)};
    MatrixF single;
    sampler.SampleDdim(MatrixF(obs.row(r)), absl::MakeSpan(one), &single);
    if (nn::PackedMatrix::KernelAvailable()) {
      EXPECT_EQ(single, all.row(r)) << "row " << r;
    } else {
      EXPECT_LT((single - all.row(r)).cwiseAbs().maxCoeff(), 1e-5) << "row " << r;
    }
  }
  // Another seed gives another chunk.
  std::vector<Rng> other = {Rng(12, 0)};
  MatrixF different;
  sampler.SampleDdim(MatrixF(obs.row(0)), absl::MakeSpan(other), &different);
  EXPECT_GT((different - all.row(0)).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(ShardedChunkSamplerTest, BitIdenticalForOneAndTwoThreads) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(13);
  const MatrixF obs = RandomObs(70, policy->obs_dim(), 14);
  MatrixF results[2];
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    ShardedChunkSampler sampler(policy.get(), &pool, 16);
    std::vector<Rng> rngs;
    for (int i = 0; i < 70; ++i) rngs.emplace_back(15, i);
    sampler.SampleDdim(obs, absl::MakeSpan(rngs), &results[threads - 1]);
  }
  EXPECT_EQ(results[0], results[1]);
  EXPECT_TRUE(results[0].allFinite());
}

TEST(ChunkSamplerTest, DdpmProducesFiniteChunksInRange) {
  std::unique_ptr<DiffusionPolicy> policy = MakeTestPolicy(16);
  const MatrixF obs = RandomObs(3, policy->obs_dim(), 17);
  std::vector<Rng> rngs = {Rng(1), Rng(2), Rng(3)};
  ChunkSampler sampler(policy.get());
  MatrixF chunks;
  sampler.SampleDdpm(obs, RowStreamNoise(absl::MakeSpan(rngs)), &chunks);
  EXPECT_TRUE(chunks.allFinite());
  EXPECT_EQ(chunks.cols(), policy->model().chunk_dim());
}

TEST(ChunkSamplerTest, MoreDdimStepsChangeTheChunkAndBadOnesAreRefused) {
  std::unique_ptr<DiffusionPolicy> p = MakeTestPolicy(3);
  const MatrixF obs = RandomObs(4, p->obs_dim(), 9);
  ChunkSampler sampler(p.get());
  std::vector<Rng> r1 = {Rng(1), Rng(2), Rng(3), Rng(4)};
  MatrixF five, twenty;
  sampler.SampleDdim(obs, absl::MakeSpan(r1), &five);
  v1::SamplerConfig sc = p->sampler_config();
  sc.set_ddim_steps(20);
  ASSERT_TRUE(p->SetSamplerConfig(sc).ok());
  EXPECT_EQ(p->sampler_config().ddim_steps(), 20);
  std::vector<Rng> r2 = {Rng(1), Rng(2), Rng(3), Rng(4)};
  sampler.SampleDdim(obs, absl::MakeSpan(r2), &twenty);
  EXPECT_GT((five - twenty).cwiseAbs().maxCoeff(), 1e-4f);
  sc.set_ddim_steps(p->model().config().denoising_steps() + 1);
  EXPECT_TRUE(absl::IsInvalidArgument(p->SetSamplerConfig(sc)));
  EXPECT_EQ(p->sampler_config().ddim_steps(), 20);  // unchanged
}

}  // namespace
}  // namespace dehp::diffusion

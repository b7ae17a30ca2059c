// Pretraining reduces the epsilon loss and learns the synthetic expert;
// resuming from saved state continues bit-identically.
#include "common/diffusion/diffusion_trainer.h"

#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/diffusion/synthetic_reach.h"
#include "gtest/gtest.h"

namespace dehp::diffusion {
namespace {

using nn::MatrixF;

struct ReachSetup {
  std::unique_ptr<DiffusionPolicy> policy;
  MatrixF obs_n, chunks_n;
  ChunkDataset data;
};

ReachSetup MakeReachSetup(int horizon) {
  ReachSetup s;
  Rng rng(1);
  s.data = MakeSyntheticReach(2000, horizon, &rng);
  v1::DiffusionMlpConfig m;
  *m.mutable_shape() = ToProto(ChunkShape{kReachObsDim, kReachActionDim, horizon});
  m.set_time_dim(16);
  for (int i = 0; i < 3; ++i) m.add_mlp_dims(64);
  m.add_cond_mlp_dims(64);
  m.add_cond_mlp_dims(16);
  v1::NormStats n;
  for (int i = 0; i < 4; ++i) {
    n.add_obs_min(-1);
    n.add_obs_max(1);
  }
  for (int i = 0; i < 2; ++i) {
    n.add_action_min(-0.08f);
    n.add_action_max(0.08f);
  }
  s.policy = std::move(*DiffusionPolicy::Create(m, {}, n));
  Rng init(2);
  s.policy->model().InitializeDefault(&init);
  s.policy->obs_normalizer().Normalize(s.data.obs, &s.obs_n);
  s.policy->action_normalizer().NormalizeChunks(s.data.chunks, &s.chunks_n);
  return s;
}

v1::PretrainConfig FastConfig(int steps) {
  v1::PretrainConfig c;
  c.set_batch_size(64);
  c.set_learning_rate(2e-3);
  c.set_warmup_steps(20);
  c.set_total_steps(steps);
  c.set_ema_decay(0.9);
  return c;
}

// Trains `steps` steps from `rng`, drawing batches from the setup's data.
std::vector<double> Train(DiffusionTrainer* t, const ReachSetup& s, int steps, Rng* rng) {
  std::vector<double> losses;
  MatrixF bo(64, 4), bx(64, s.chunks_n.cols());
  for (int i = 0; i < steps; ++i) {
    for (int b = 0; b < 64; ++b) {
      const auto r = static_cast<Eigen::Index>(rng->UniformInt(s.obs_n.rows()));
      bo.row(b) = s.obs_n.row(r);
      bx.row(b) = s.chunks_n.row(r);
    }
    losses.push_back(t->Step(bo, bx, rng));
  }
  return losses;
}

TEST(DiffusionTrainerTest, LossFallsAndSamplesApproachTheExpert) {
  ReachSetup s = MakeReachSetup(4);
  auto trainer = DiffusionTrainer::Create(s.policy.get(), FastConfig(1500));
  ASSERT_TRUE(trainer.ok()) << trainer.status();
  Rng rng(3);
  const std::vector<double> losses = Train(trainer->get(), s, 1500, &rng);
  const double first = (losses[0] + losses[1] + losses[2]) / 3;
  double last = 0;
  for (int i = 1450; i < 1500; ++i) last += losses[i] / 50;
  EXPECT_LT(last, 0.3 * first) << "first " << first << " last " << last;

  (*trainer)->PublishEma();
  ChunkSampler sampler(s.policy.get());
  const MatrixF obs = s.data.obs.topRows(200);
  std::vector<Rng> rngs;
  for (int i = 0; i < 200; ++i) rngs.emplace_back(4, i);
  MatrixF chunks;
  sampler.SampleDdim(obs, absl::MakeSpan(rngs), &chunks);
  const double err = std::sqrt((chunks - s.data.chunks.topRows(200)).squaredNorm() / chunks.size());
  const MatrixF mean = s.data.chunks.colwise().mean().replicate(200, 1);
  const double base = std::sqrt((mean - s.data.chunks.topRows(200)).squaredNorm() / chunks.size());
  EXPECT_LT(err, 0.5 * base) << "sample RMSE " << err << " vs mean-chunk RMSE " << base;
}

TEST(DiffusionTrainerTest, ResumeFromSavedStateIsBitIdentical) {
  // Uninterrupted: 30 steps, publishing the EMA at step 15 as a checkpoint would.
  ReachSetup a = MakeReachSetup(4);
  auto ta = DiffusionTrainer::Create(a.policy.get(), FastConfig(30));
  Rng rng_a(5);
  Train(ta->get(), a, 15, &rng_a);
  (*ta)->PublishEma();
  v1::PolicyCheckpoint ckpt = MakePolicyCheckpoint(*a.policy, (*ta)->step(), "");
  (*ta)->SaveState(ckpt.mutable_training());
  const Rng rng_at_save = rng_a;
  Train(ta->get(), a, 15, &rng_a);

  // Resumed: a fresh policy and trainer from the checkpoint message.
  ReachSetup b = MakeReachSetup(4);
  auto policy_b = PolicyFromCheckpoint(ckpt, "ckpt");
  ASSERT_TRUE(policy_b.ok()) << policy_b.status();
  auto tb = DiffusionTrainer::Create(policy_b->get(), FastConfig(30));
  ASSERT_TRUE((*tb)->RestoreState(ckpt.training(), "ckpt").ok());
  EXPECT_EQ((*tb)->step(), 15);
  Rng rng_b = rng_at_save;
  Train(tb->get(), b, 15, &rng_b);

  const auto& pa = (*ta)->model().parameters();
  const auto& pb = (*tb)->model().parameters();
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_EQ(pa[i]->value, pb[i]->value) << pa[i]->name;
  (*ta)->PublishEma();
  (*tb)->PublishEma();
  EXPECT_EQ(a.policy->model().parameters()[0]->value, (*policy_b)->model().parameters()[0]->value);
}

TEST(DiffusionTrainerTest, RejectsBadHyperParameters) {
  ReachSetup s = MakeReachSetup(4);
  v1::PretrainConfig c;
  c.set_learning_rate(-1);
  EXPECT_EQ(DiffusionTrainer::Create(s.policy.get(), c).status().code(),
            absl::StatusCode::kInvalidArgument);
  c = v1::PretrainConfig();
  c.set_ema_decay(1.5);
  EXPECT_FALSE(DiffusionTrainer::Create(s.policy.get(), c).ok());
  c = v1::PretrainConfig();
  EXPECT_DOUBLE_EQ((*ResolvePretrainConfig(c)).weight_decay(), 1e-6);
  c.set_weight_decay(0.0);
  EXPECT_DOUBLE_EQ((*ResolvePretrainConfig(c)).weight_decay(), 0.0);
}

}  // namespace
}  // namespace dehp::diffusion

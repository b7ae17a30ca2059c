// PpoUpdater on a problem with a known answer: a context bandit where the
// right horizon is H for context +1 and 1 for context -1. The head must learn
// both, the critic must learn the per-context success rate, and warm-up
// iterations must leave the head untouched.
#include "learner/ppo_updater.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/dehp/categorical.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

constexpr int kH = 4;

struct Problem {
  std::unique_ptr<ExecutionHorizonHead<float>> head;
  std::unique_ptr<DistributionalCritic<float>> critic;
  std::unique_ptr<PpoUpdater> updater;
};

Problem MakeProblem(int warmup, int threads = 1, int minibatch = 64) {
  Problem p;
  v1::HeadConfig hc;
  hc.add_hidden_dims(16);
  p.head = std::move(*ExecutionHorizonHead<float>::Create(1, 2, kH, hc));
  v1::CriticConfig cc;
  cc.add_hidden_dims(16);
  cc.set_atoms(51);
  p.critic = std::move(*DistributionalCritic<float>::Create(1, cc));
  Rng rng(1);
  p.head->Initialize(&rng);
  p.critic->Initialize(&rng);
  v1::PpoConfig pc;
  pc.set_epochs(4);
  pc.set_minibatch_size(minibatch);
  pc.set_head_learning_rate(3e-3);
  pc.set_critic_learning_rate(3e-3);
  pc.set_clip_epsilon(0.2);
  pc.set_critic_warmup_iterations(warmup);
  p.updater = std::move(*PpoUpdater::Create(p.head.get(), p.critic.get(), pc, threads));
  return p;
}

// Probability of the right horizon for context x.
double RightProbability(const Problem& p, float x) {
  nn::MatrixF in(1, 3), logits, logp;
  in << x, 0.5f, -0.5f;
  p.head->Forward(in, &logits, nullptr);
  LogSoftmax(logits, &logp);
  return std::exp(logp(0, x > 0 ? kH - 1 : 0));
}

ChunkBatch Collect(const Problem& p, int n, Rng* rng) {
  ChunkBatch b;
  b.head_input.resize(n, 3);
  b.critic_obs.resize(n, 1);
  nn::MatrixF logits, logp, vlogits;
  for (int i = 0; i < n; ++i) {
    const float x = rng->Uniform() < 0.5 ? -1.0f : 1.0f;
    b.head_input.row(i) << x, 0.5f, -0.5f;
    b.critic_obs(i, 0) = x;
  }
  p.head->Forward(b.head_input, &logits, nullptr);
  LogSoftmax(logits, &logp);
  p.critic->Forward(b.critic_obs, &vlogits, nullptr);
  b.values_old = p.critic->Values(vlogits);
  for (int i = 0; i < n; ++i) {
    const int a = SampleCategorical(logp, i, rng);
    const bool right = b.head_input(i, 0) > 0 ? a == kH - 1 : a == 0;
    const double reward = right ? 1.0 : 0.0;  // one-chunk episode: A = r - V
    b.horizons.push_back(a + 1);
    b.logp_old.push_back(logp(i, a));
    b.advantages.push_back(reward - b.values_old[i]);
    b.returns.push_back(reward);
  }
  return b;
}

TEST(PpoUpdaterTest, LearnsTheKnownBestHorizonPerContext) {
  Problem p = MakeProblem(0);
  EXPECT_NEAR(RightProbability(p, 1.0f), 1.0 / kH, 1e-6);
  Rng rng(2);
  UpdateStats st;
  for (int it = 0; it < 40; ++it) {
    st = p.updater->Update(Collect(p, 512, &rng), it, &rng);
  }
  EXPECT_GT(RightProbability(p, 1.0f), 0.8);
  EXPECT_GT(RightProbability(p, -1.0f), 0.8);
  EXPECT_TRUE(st.head_updated);
  // critic: V(context) tracks the success rate under the current head
  nn::MatrixF obs(2, 1), logits;
  obs << 1.0f, -1.0f;
  p.critic->Forward(obs, &logits, nullptr);
  const std::vector<double> v = p.critic->Values(logits);
  EXPECT_NEAR(v[0], RightProbability(p, 1.0f), 0.15);
  EXPECT_NEAR(v[1], RightProbability(p, -1.0f), 0.15);
}

TEST(PpoUpdaterTest, WarmupIterationsTrainOnlyTheCritic) {
  Problem p = MakeProblem(2);
  Rng rng(3);
  const nn::MatrixF head_before = p.head->parameters()[0]->value;
  const nn::MatrixF critic_before = p.critic->parameters()[0]->value;
  for (int it = 0; it < 2; ++it) {
    const UpdateStats st = p.updater->Update(Collect(p, 256, &rng), it, &rng);
    EXPECT_FALSE(st.head_updated);
  }
  EXPECT_EQ(p.head->parameters()[0]->value, head_before);
  EXPECT_NE(p.critic->parameters()[0]->value, critic_before);
  const UpdateStats st = p.updater->Update(Collect(p, 256, &rng), 2, &rng);
  EXPECT_TRUE(st.head_updated);
  EXPECT_NE(p.head->parameters()[0]->value, head_before);
}

TEST(PpoUpdaterTest, KlEarlyStopCutsEpochs) {
  Problem p = MakeProblem(0);
  v1::PpoConfig pc = p.updater->config();
  pc.set_target_kl(1e-9);  // any movement exceeds it
  pc.set_epochs(10);
  auto updater = PpoUpdater::Create(p.head.get(), p.critic.get(), pc);
  ASSERT_TRUE(updater.ok());
  Rng rng(4);
  const UpdateStats st = (*updater)->Update(Collect(p, 256, &rng), 0, &rng);
  EXPECT_EQ(st.epochs, 1);
}

bool AllFinite(const nn::ParameterList<float>& params) {
  for (const auto* q : params) {
    if (!q->value.allFinite()) return false;
  }
  return true;
}

TEST(PpoUpdaterTest, APoisonedBatchNeverReachesTheWeights) {
  // Observations of 1e30 (finite, so only a bound check would catch them)
  // overflow the critic to Inf/NaN: the steps are skipped and counted, and
  // the next clean batch trains normally.
  Problem p = MakeProblem(0);
  Rng rng(5);
  ChunkBatch bad = Collect(p, 256, &rng);
  for (int i = 0; i < 256; i += 3) bad.critic_obs(i, 0) = 1e30f, bad.head_input(i, 0) = 1e30f;
  const nn::MatrixF head_before = p.head->parameters()[0]->value;
  const nn::MatrixF critic_before = p.critic->parameters()[0]->value;
  const UpdateStats st = p.updater->Update(bad, 0, &rng);
  EXPECT_EQ(st.skipped_steps, 2 * 4 * 4);  // critic and head, 4 minibatches x 4 epochs
  EXPECT_EQ(p.head->parameters()[0]->value, head_before);
  EXPECT_EQ(p.critic->parameters()[0]->value, critic_before);
  EXPECT_TRUE(AllFinite(p.head->parameters()));
  EXPECT_TRUE(AllFinite(p.critic->parameters()));
  const UpdateStats good = p.updater->Update(Collect(p, 256, &rng), 1, &rng);
  EXPECT_EQ(good.skipped_steps, 0);
  EXPECT_TRUE(std::isfinite(good.value_loss));
  EXPECT_NE(p.critic->parameters()[0]->value, critic_before);
  EXPECT_TRUE(AllFinite(p.critic->parameters()));
}

TEST(PpoUpdaterTest, RejectsBadConfig) {
  Problem p = MakeProblem(0);
  v1::PpoConfig pc;
  pc.set_clip_epsilon(0.0);
  EXPECT_FALSE(PpoUpdater::Create(p.head.get(), p.critic.get(), pc).ok());
  pc = v1::PpoConfig();
  pc.set_gamma(1.5);
  EXPECT_NE(ResolvePpoConfig(pc).status().message().find("gamma"), absl::string_view::npos);
  const v1::PpoConfig d = *ResolvePpoConfig(v1::PpoConfig());
  EXPECT_DOUBLE_EQ(d.clip_epsilon(), 0.05);
  EXPECT_DOUBLE_EQ(d.head_learning_rate(), 1e-4);
  EXPECT_DOUBLE_EQ(d.critic_learning_rate(), 1e-3);
}

// All weights of head and critic, in order.
std::vector<float> Weights(const Problem& p) {
  std::vector<float> w;
  for (const auto* list : {&p.head->parameters(), &p.critic->parameters()}) {
    for (const nn::Parameter<float>* q : *list) {
      w.insert(w.end(), q->value.data(), q->value.data() + q->value.size());
    }
  }
  return w;
}

// Three iterations on the same batches with `threads` learner threads.
std::vector<float> TrainWith(int threads, int minibatch) {
  Problem p = MakeProblem(1, threads, minibatch);
  Rng data(5), shuffle(6);
  for (int it = 0; it < 3; ++it) p.updater->Update(Collect(p, 300, &data), it, &shuffle);
  return Weights(p);
}

TEST(PpoUpdaterTest, ShardedMinibatchesAreDeterministicPerThreadCount) {
  // 300 rows in minibatches of 100: shards of 50 (2 threads), 33/33/34 (3).
  const std::vector<float> one = TrainWith(1, 100);
  for (int threads : {2, 3}) {
    const std::vector<float> a = TrainWith(threads, 100);
    const std::vector<float> b = TrainWith(threads, 100);
    ASSERT_EQ(a, b) << threads << " threads: two runs differ";
    // The same sums in another order: equal to float rounding.
    ASSERT_EQ(a.size(), one.size());
    double max_diff = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      max_diff = std::max(max_diff, static_cast<double>(std::fabs(a[i] - one[i])));
    }
    EXPECT_LT(max_diff, 1e-4) << threads << " threads vs 1";
    EXPECT_GT(max_diff, 0.0) << "the sharded path was not taken";
  }
}

TEST(PpoUpdaterTest, ShardedLearningStillLearns) {
  Problem p = MakeProblem(0, 2);
  Rng rng(2);
  for (int it = 0; it < 40; ++it) p.updater->Update(Collect(p, 512, &rng), it, &rng);
  EXPECT_GT(RightProbability(p, 1.0f), 0.8);
  EXPECT_GT(RightProbability(p, -1.0f), 0.8);
}

TEST(PpoUpdaterTest, MoreThreadsThanMinibatchRows) {
  const std::vector<float> w = TrainWith(8, 4);  // shards of 1 row, only 4 of 8 threads busy
  for (float x : w) ASSERT_TRUE(std::isfinite(x));
}

TEST(PpoUpdaterTest, RefusesBadThreadCounts) {
  Problem p = MakeProblem(0);
  v1::PpoConfig pc;
  EXPECT_FALSE(PpoUpdater::Create(p.head.get(), p.critic.get(), pc, 0).ok());
  EXPECT_FALSE(PpoUpdater::Create(p.head.get(), p.critic.get(), pc, 65).ok());
}

}  // namespace
}  // namespace dehp

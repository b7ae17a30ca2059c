#include "learner/ppo_updater.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/types/span.h"
#include "learner/ppo_loss.h"

namespace dehp {

absl::StatusOr<v1::PpoConfig> ResolvePpoConfig(const v1::PpoConfig& in) {
  v1::PpoConfig c = in;
  if (!c.has_gamma()) c.set_gamma(0.9947);
  if (!c.has_gae_lambda()) c.set_gae_lambda(0.99);
  if (!c.has_clip_epsilon()) c.set_clip_epsilon(0.05);
  if (c.epochs() == 0) c.set_epochs(5);
  if (c.minibatch_size() == 0) c.set_minibatch_size(2048);
  if (!c.has_head_learning_rate()) c.set_head_learning_rate(1e-4);
  if (!c.has_critic_learning_rate()) c.set_critic_learning_rate(1e-3);
  if (!c.has_max_grad_norm()) c.set_max_grad_norm(1.0);
  if (!c.has_normalize_advantages()) c.set_normalize_advantages(true);
  auto bad = [](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("ppo config: ", why));
  };
  if (!(c.gamma() > 0 && c.gamma() <= 1)) return bad("gamma must be in (0, 1]");
  if (!(c.gae_lambda() >= 0 && c.gae_lambda() <= 1)) return bad("gae_lambda must be in [0, 1]");
  if (!(c.clip_epsilon() > 0 && c.clip_epsilon() < 1)) return bad("clip_epsilon must be in (0, 1)");
  if (c.epochs() < 1 || c.epochs() > 1000) return bad("epochs must be in [1, 1000]");
  if (c.minibatch_size() < 1) return bad("minibatch_size must be >= 1");
  if (!(c.head_learning_rate() > 0 && c.head_learning_rate() < 1)) {
    return bad("head_learning_rate must be in (0, 1)");
  }
  if (!(c.critic_learning_rate() > 0 && c.critic_learning_rate() < 1)) {
    return bad("critic_learning_rate must be in (0, 1)");
  }
  if (!(c.entropy_coef() >= 0) || !(c.target_kl() >= 0) || !(c.max_grad_norm() >= 0)) {
    return bad("entropy_coef, target_kl and max_grad_norm must be >= 0");
  }
  if (c.critic_warmup_iterations() < 0) return bad("critic_warmup_iterations must be >= 0");
  return c;
}

absl::StatusOr<std::unique_ptr<PpoUpdater>> PpoUpdater::Create(ExecutionHorizonHead<float>* head,
                                                               DistributionalCritic<float>* critic,
                                                               const v1::PpoConfig& config,
                                                               int threads) {
  absl::StatusOr<v1::PpoConfig> c = ResolvePpoConfig(config);
  if (!c.ok()) return c.status();
  if (threads < 1 || threads > 64) {
    return absl::InvalidArgumentError(absl::StrCat("learner threads must be 1..64, got ", threads));
  }
  return std::unique_ptr<PpoUpdater>(new PpoUpdater(head, critic, *c, threads));
}

PpoUpdater::PpoUpdater(ExecutionHorizonHead<float>* head, DistributionalCritic<float>* critic,
                       const v1::PpoConfig& config, int threads)
    : head_(head), critic_(critic), config_(config), threads_(threads) {
  if (threads_ > 1) {
    pool_ = std::make_unique<ThreadPool>(threads_);
    for (int s = 1; s < threads_; ++s) {
      head_replicas_.push_back(head_->Clone());
      critic_replicas_.push_back(critic_->Clone());
    }
    shards_.resize(threads_);
  }
  nn::AdamWOptions opt;
  opt.weight_decay = config_.weight_decay();
  head_opt_ = std::make_unique<nn::AdamW<float>>(head_->parameters(), opt);
  critic_opt_ = std::make_unique<nn::AdamW<float>>(critic_->parameters(), opt);
}

namespace {

double ExplainedVariance(const std::vector<double>& returns, const std::vector<double>& values) {
  const size_t n = returns.size();
  if (n < 2) return 0.0;
  double mr = 0, md = 0;
  for (size_t i = 0; i < n; ++i) {
    mr += returns[i] / n;
    md += (returns[i] - values[i]) / n;
  }
  double vr = 0, vd = 0;
  for (size_t i = 0; i < n; ++i) {
    vr += (returns[i] - mr) * (returns[i] - mr);
    vd += (returns[i] - values[i] - md) * (returns[i] - values[i] - md);
  }
  return vr > 0 ? 1.0 - vd / vr : 0.0;
}

}  // namespace

namespace {

// Rows [begin, end) of shard s of T over mb rows: contiguous, fixed by T.
std::pair<int, int> ShardRows(int s, int shards, int mb) {
  return {static_cast<int>(static_cast<int64_t>(mb) * s / shards),
          static_cast<int>(static_cast<int64_t>(mb) * (s + 1) / shards)};
}

// main.grad += replica.grad, replicas in shard order.
template <typename List>
void AddReplicaGrads(const nn::ParameterList<float>& main, const List& replicas) {
  for (const auto& r : replicas) {
    const nn::ParameterList<float>& rp = r->parameters();
    for (size_t i = 0; i < main.size(); ++i) main[i]->grad += rp[i]->grad;
  }
}

}  // namespace

void PpoUpdater::SyncReplicas(bool head, bool critic) {
  for (const auto& r : head_replicas_) {
    if (!head) break;
    for (size_t i = 0; i < head_->parameters().size(); ++i) {
      r->parameters()[i]->value = head_->parameters()[i]->value;
    }
  }
  if (!critic) return;
  for (const auto& r : critic_replicas_) {
    for (size_t i = 0; i < critic_->parameters().size(); ++i) {
      r->parameters()[i]->value = critic_->parameters()[i]->value;
    }
  }
}

double PpoUpdater::ShardedCriticGrad(const nn::MatrixF& cin, const std::vector<double>& ret,
                                     int mb) {
  const int shards = std::min(threads_, mb);
  pool_->ParallelFor(shards, [&](int s, int) {
    const auto [begin, end] = ShardRows(s, shards, mb);
    const int m = end - begin;
    DistributionalCritic<float>* c = s == 0 ? critic_ : critic_replicas_[s - 1].get();
    Shard& sh = shards_[s];
    sh.input = cin.middleRows(begin, m);
    sh.ret.assign(ret.begin() + begin, ret.begin() + end);
    c->Forward(sh.input, &sh.logits, &sh.cache);
    // The shard's mean, weighted to its share of the minibatch mean.
    sh.loss = c->LossAndGrad(sh.logits, sh.ret, &sh.dlogits) * m / mb;
    sh.dlogits *= static_cast<float>(m) / static_cast<float>(mb);
    nn::ZeroGrads(c->parameters());
    c->Backward(sh.cache, sh.dlogits);
  });
  double loss = 0.0;
  for (int s = 0; s < shards; ++s) loss += shards_[s].loss;
  if (shards > 1) {
    AddReplicaGrads(critic_->parameters(),
                    absl::MakeConstSpan(critic_replicas_).subspan(0, shards - 1));
  }
  return loss;
}

double PpoUpdater::ShardedHeadGrad(const nn::MatrixF& hin, const std::vector<int>& h,
                                   const std::vector<double>& lp_old,
                                   const std::vector<double>& adv, int mb, PpoLossStats* ps) {
  const int shards = std::min(threads_, mb);
  std::vector<PpoLossStats> stats(shards);
  pool_->ParallelFor(shards, [&](int s, int) {
    const auto [begin, end] = ShardRows(s, shards, mb);
    const int m = end - begin;
    ExecutionHorizonHead<float>* hd = s == 0 ? head_ : head_replicas_[s - 1].get();
    Shard& sh = shards_[s];
    sh.input = hin.middleRows(begin, m);
    sh.h.assign(h.begin() + begin, h.begin() + end);
    sh.logp_old.assign(lp_old.begin() + begin, lp_old.begin() + end);
    sh.adv.assign(adv.begin() + begin, adv.begin() + end);
    hd->Forward(sh.input, &sh.logits, &sh.cache);
    stats[s] = PpoLossAndGrad(sh.logits, sh.h, sh.logp_old, sh.adv, config_.clip_epsilon(),
                              config_.entropy_coef(), &sh.dlogits);
    sh.dlogits *= static_cast<float>(m) / static_cast<float>(mb);
    nn::ZeroGrads(hd->parameters());
    hd->Backward(sh.cache, sh.dlogits);
  });
  *ps = PpoLossStats();
  for (int s = 0; s < shards; ++s) {
    const auto [begin, end] = ShardRows(s, shards, mb);
    const double w = static_cast<double>(end - begin) / mb;
    ps->loss += w * stats[s].loss;
    ps->policy_loss += w * stats[s].policy_loss;
    ps->entropy += w * stats[s].entropy;
    ps->approx_kl += w * stats[s].approx_kl;
    ps->clip_fraction += w * stats[s].clip_fraction;
  }
  if (shards > 1) {
    AddReplicaGrads(head_->parameters(),
                    absl::MakeConstSpan(head_replicas_).subspan(0, shards - 1));
  }
  return ps->loss;
}

UpdateStats PpoUpdater::Update(const ChunkBatch& batch, int iteration, Rng* rng) {
  UpdateStats st;
  const int n = batch.size();
  if (n == 0) return st;
  st.explained_variance = ExplainedVariance(batch.returns, batch.values_old);
  const int mb = std::min(config_.minibatch_size(), n);
  const bool train_head = iteration >= config_.critic_warmup_iterations();
  st.head_updated = train_head;
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  nn::MatrixF hin, cin, logits, dlogits;
  nn::Mlp<float>::Cache cache;
  std::vector<int> h;
  std::vector<double> lp_old, adv, ret;
  int head_steps = 0, critic_steps = 0;
  bool kl_stop = false;
  for (int epoch = 0; epoch < config_.epochs(); ++epoch) {
    // Fisher-Yates with our own RNG: the same seed gives the same minibatches.
    for (int i = n - 1; i > 0; --i) std::swap(order[i], order[rng->UniformInt(i + 1)]);
    double epoch_kl = 0.0;
    int epoch_mbs = 0;
    for (int start = 0; start + mb <= n; start += mb) {
      hin.resize(mb, batch.head_input.cols());
      cin.resize(mb, batch.critic_obs.cols());
      h.resize(mb);
      lp_old.resize(mb);
      adv.resize(mb);
      ret.resize(mb);
      for (int j = 0; j < mb; ++j) {
        const int r = order[start + j];
        hin.row(j) = batch.head_input.row(r);
        cin.row(j) = batch.critic_obs.row(r);
        h[j] = batch.horizons[r];
        lp_old[j] = batch.logp_old[r];
        adv[j] = batch.advantages[r];
        ret[j] = batch.returns[r];
      }
      // critic: cross-entropy to the two-hot targets
      double value_loss = 0.0;
      if (threads_ > 1) {
        value_loss = ShardedCriticGrad(cin, ret, mb);
      } else {
        critic_->Forward(cin, &logits, &cache);
        value_loss = critic_->LossAndGrad(logits, ret, &dlogits);
        nn::ZeroGrads(critic_->parameters());
        critic_->Backward(cache, dlogits);
      }
      const double critic_norm = nn::ClipGradNorm(
          critic_->parameters(), config_.max_grad_norm() > 0 ? config_.max_grad_norm() : 1e300);
      // A non-finite loss or gradient (a poisoned input) never reaches the
      // weights or the Adam moments.
      if (std::isfinite(value_loss) && std::isfinite(critic_norm)) {
        critic_opt_->Step(config_.critic_learning_rate());
        if (threads_ > 1) SyncReplicas(/*head=*/false, /*critic=*/true);
        st.value_loss += value_loss;
        ++critic_steps;
      } else {
        ++st.skipped_steps;
      }
      if (!train_head || kl_stop) continue;
      if (config_.normalize_advantages() && mb > 1) {
        double mean = 0, sq = 0;
        for (double a : adv) mean += a / mb;
        for (double a : adv) sq += (a - mean) * (a - mean) / (mb - 1);
        const double sd = std::sqrt(sq) + 1e-8;
        for (double& a : adv) a = (a - mean) / sd;
      }
      PpoLossStats ps;
      if (threads_ > 1) {
        ShardedHeadGrad(hin, h, lp_old, adv, mb, &ps);
      } else {
        head_->Forward(hin, &logits, &cache);
        ps = PpoLossAndGrad(logits, h, lp_old, adv, config_.clip_epsilon(), config_.entropy_coef(),
                            &dlogits);
        nn::ZeroGrads(head_->parameters());
        head_->Backward(cache, dlogits);
      }
      const double head_norm = nn::ClipGradNorm(
          head_->parameters(), config_.max_grad_norm() > 0 ? config_.max_grad_norm() : 1e300);
      if (!std::isfinite(ps.policy_loss) || !std::isfinite(head_norm)) {
        ++st.skipped_steps;
        continue;
      }
      st.head_grad_norm += head_norm;
      head_opt_->Step(config_.head_learning_rate());
      if (threads_ > 1) SyncReplicas(/*head=*/true, /*critic=*/false);
      st.policy_loss += ps.policy_loss;
      st.entropy += ps.entropy;
      st.approx_kl += ps.approx_kl;
      st.clip_fraction += ps.clip_fraction;
      epoch_kl += ps.approx_kl;
      ++epoch_mbs;
      ++head_steps;
    }
    if (train_head && !kl_stop) {
      ++st.epochs;
      // Stop moving the head once the epoch's mean KL passes 1.5x the target.
      if (config_.target_kl() > 0 && epoch_mbs > 0 &&
          epoch_kl / epoch_mbs > 1.5 * config_.target_kl()) {
        kl_stop = true;
      }
    }
  }
  if (critic_steps > 0) st.value_loss /= critic_steps;
  if (head_steps > 0) {
    st.policy_loss /= head_steps;
    st.entropy /= head_steps;
    st.approx_kl /= head_steps;
    st.clip_fraction /= head_steps;
    st.head_grad_norm /= head_steps;
  }
  return st;
}

}  // namespace dehp

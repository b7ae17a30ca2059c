#include "actor/horizon_strategy.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace dehp::actor {

void PolicyStrategy::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                            std::vector<int>* chosen_h) {
  policy_->Choose(in.obs_n, in.chunks_n, in.rngs, &h_, &logp_);
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->resize(b);
  for (size_t k = 0; k < b; ++k) {
    const int h = std::clamp(h_[k], 1, H_);
    const float* row = in.chunks.row(static_cast<Eigen::Index>(k)).data();
    (*next)[k].assign(row, row + static_cast<size_t>(h) * A_);
    (*chosen_h)[k] = h;
  }
}

StrategyRollout::StrategyRollout(BatchedEnvs* envs, const diffusion::DiffusionPolicy* policy,
                                 ThreadPool* pool, uint64_t seed, HorizonStrategy* strategy)
    : envs_(envs), policy_(policy), sampler_(policy, pool), strategy_(strategy) {
  const int n = envs->size(), k = strategy->samples();
  rngs_.resize(n);
  for (int i = 0; i < n; ++i) {
    // Sample 0 draws from Rollout's stream for env i; the others from
    // streams of their own.
    rngs_[i].emplace_back(seed, 0x100000000ull + i);
    for (int s = 1; s < k; ++s) {
      rngs_[i].emplace_back(seed, 0x200000000ull + static_cast<uint64_t>(i) * 4096 + s);
    }
  }
  calls_.assign(n, 0);
}

void StrategyRollout::Reset() {
  envs_->ResetAll();
  std::fill(calls_.begin(), calls_.end(), 0);
}

void StrategyRollout::Step(std::vector<EpisodeSummary>* episodes) {
  const TaskSpec& spec = envs_->spec();
  const int od = spec.obs_dim, ad = spec.action_dim, H = spec.horizon;
  const int K = strategy_->samples();
  in_.envs.clear();
  for (int i = 0; i < envs_->size(); ++i) {
    if (!envs_->active(i)) continue;
    const int q = envs_->queued(i);
    if (q == 0 || strategy_->Replan(i, q, envs_->env(i).task_env().StagesDone())) {
      in_.envs.push_back(i);
    }
  }
  if (!in_.envs.empty()) {
    const auto b = static_cast<Eigen::Index>(in_.envs.size());
    in_.obs.resize(b, od);
    nn::MatrixF rows_obs(b * K, od);
    row_rngs_.clear();
    in_.t.clear();
    in_.queued.resize(b);
    in_.rngs.clear();
    in_.stages_done.clear();
    for (Eigen::Index k = 0; k < b; ++k) {
      const int i = in_.envs[k];
      in_.obs.row(k) = Eigen::Map<const Eigen::RowVectorXf>(envs_->obs(i), od);
      for (int s = 0; s < K; ++s) {
        rows_obs.row(k * K + s) = in_.obs.row(k);
        row_rngs_.push_back(rngs_[i][s]);
      }
      in_.t.push_back(envs_->t(i));
      envs_->CopyQueue(i, &in_.queued[k]);
      in_.rngs.push_back(envs_->rng(i));
      in_.stages_done.push_back(envs_->env(i).task_env().StagesDone());
    }
    sampler_.SampleDdim(rows_obs, absl::MakeSpan(row_rngs_), &in_.chunks);
    for (Eigen::Index k = 0; k < b; ++k) {
      for (int s = 0; s < K; ++s) rngs_[in_.envs[k]][s] = row_rngs_[k * K + s];
    }
    policy_->obs_normalizer().Normalize(in_.obs, &in_.obs_n);
    policy_->action_normalizer().NormalizeChunks(in_.chunks, &in_.chunks_n);
    strategy_->Decide(in_, &next_, &chosen_h_);
    for (Eigen::Index k = 0; k < b; ++k) {
      const int i = in_.envs[k];
      const std::vector<float>& q = next_[k];
      const int rows = static_cast<int>(q.size()) / ad;
      if (rows < 1 || rows > H || static_cast<int>(q.size()) != rows * ad) {
        std::fprintf(stderr, "strategy %s queued %zu values for env %d (1..%d actions of %d)\n",
                     strategy_->name().c_str(), q.size(), i, H, ad);
        std::abort();  // a programming error in the strategy
      }
      envs_->ClearQueue(i);
      envs_->Enqueue(i, q.data(), rows);
      calls_[i] += strategy_->calls_per_decision();
      ++decisions_total_;
      adopted_total_ += chosen_h_[k] > 0;
    }
  }
  t_before_.resize(envs_->size());
  for (int i = 0; i < envs_->size(); ++i) t_before_[i] = envs_->t(i);
  envs_->Step();
  for (int i = 0; i < envs_->size(); ++i) {
    if (!envs_->active(i)) continue;
    const StepResult& r = envs_->result(i);
    if (!r.done()) continue;
    EpisodeSummary e;
    e.env = i;
    e.episode = envs_->episodes_done(i) - 1;
    e.success = r.success;
    e.length = t_before_[i] + 1;
    e.stages_done = r.stages_done;
    e.decisions = calls_[i];
    e.warning = r.warning;
    calls_[i] = 0;
    episodes->push_back(e);
  }
}

}  // namespace dehp::actor

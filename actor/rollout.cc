#include "actor/rollout.h"

#include <cmath>

#include "common/dehp/categorical.h"

namespace dehp::actor {

void FixedHorizon::Choose(const nn::MatrixF& obs_n, const nn::MatrixF&, const std::vector<Rng*>&,
                          std::vector<int>* h, std::vector<double>* logp) {
  h->assign(obs_n.rows(), h_);
  logp->assign(obs_n.rows(), 0.0);
}

void HeadHorizon::Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n,
                         const std::vector<Rng*>& rngs, std::vector<int>* h,
                         std::vector<double>* logp) {
  head_->MakeInput(obs_n, chunk_n, &input_);
  head_->Forward(input_, &logits_, nullptr);
  LogSoftmax(logits_, &logp_all_);
  const auto n = obs_n.rows();
  h->resize(n);
  logp->resize(n);
  for (Eigen::Index b = 0; b < n; ++b) {
    const int k =
        greedy_ ? ModeCategorical(logp_all_, b) : SampleCategorical(logp_all_, b, rngs[b]);
    (*h)[b] = k + 1;
    (*logp)[b] = logp_all_(b, k);
  }
}

Rollout::Rollout(BatchedEnvs* envs, const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
                 uint64_t seed, double gamma)
    : envs_(envs), policy_(policy), sampler_(policy, pool), gamma_(gamma) {
  const int n = envs->size();
  for (int i = 0; i < n; ++i) policy_rngs_.emplace_back(seed, 0x100000000ull + i);
  open_.resize(n);
  steps_in_chunk_.assign(n, 0);
  chunk_counter_.assign(n, 0);
  decisions_.assign(n, 0);
}

void Rollout::Reset() {
  envs_->ResetAll();
  for (int i = 0; i < envs_->size(); ++i) {
    open_[i] = ChunkTransition();
    steps_in_chunk_[i] = 0;
    chunk_counter_[i] = 0;
    decisions_[i] = 0;
  }
}

void Rollout::Close(int i, const float* next_obs, std::vector<ChunkTransition>* out) {
  ChunkTransition& c = open_[i];
  c.executed = steps_in_chunk_[i];
  c.next_obs.assign(next_obs, next_obs + envs_->spec().obs_dim);
  out->push_back(std::move(c));
  open_[i] = ChunkTransition();
  steps_in_chunk_[i] = 0;
}

void Rollout::Step(HorizonPolicy* horizon, std::vector<ChunkTransition>* transitions,
                   std::vector<EpisodeSummary>* episodes) {
  const TaskSpec& spec = envs_->spec();
  const int od = spec.obs_dim, ad = spec.action_dim, H = spec.horizon;
  const std::vector<int> need = envs_->NeedsChunk();
  if (!need.empty()) {
    const auto b = static_cast<Eigen::Index>(need.size());
    obs_.resize(b, od);
    std::vector<Rng> rngs;
    rngs.reserve(b);
    for (Eigen::Index k = 0; k < b; ++k) {
      const int i = need[k];
      // A chunk that ran all its h actions closes at its next decision.
      if (in_chunk(i)) Close(i, envs_->obs(i), transitions);
      obs_.row(k) = Eigen::Map<const Eigen::RowVectorXf>(envs_->obs(i), od);
      rngs.push_back(policy_rngs_[i]);
    }
    sampler_.SampleDdim(obs_, absl::MakeSpan(rngs), &chunks_);
    for (Eigen::Index k = 0; k < b; ++k) policy_rngs_[need[k]] = rngs[k];
    policy_->obs_normalizer().Normalize(obs_, &obs_n_);
    policy_->action_normalizer().NormalizeChunks(chunks_, &chunks_n_);
    std::vector<Rng*> env_rngs;
    for (int i : need) env_rngs.push_back(envs_->rng(i));
    std::vector<int> h;
    std::vector<double> logp;
    horizon->Choose(obs_n_, chunks_n_, env_rngs, &h, &logp);
    for (Eigen::Index k = 0; k < b; ++k) {
      const int i = need[k];
      const int hk = std::clamp(h[k], 1, H);
      // The env executes normalised actions; the sampler returns them in
      // action units, which for our tasks are the same normalised units.
      envs_->Enqueue(i, chunks_.row(k).data(), hk);
      ChunkTransition& c = open_[i];
      c.env = i;
      c.episode = envs_->episodes_done(i);
      c.chunk_index = chunk_counter_[i]++;
      c.t_start = envs_->t(i);
      c.obs.assign(envs_->obs(i), envs_->obs(i) + od);
      c.chunk_n.assign(chunks_n_.row(k).data(), chunks_n_.row(k).data() + H * ad);
      c.h = hk;
      c.logp = logp[k];
      c.policy_version = horizon->version();
      c.reward = 0.0;
      ++decisions_[i];
    }
  }
  envs_->Step();
  for (int i = 0; i < envs_->size(); ++i) {
    if (!envs_->active(i) || !in_chunk(i)) continue;
    const StepResult& r = envs_->result(i);
    ChunkTransition& c = open_[i];
    c.reward += std::pow(gamma_, steps_in_chunk_[i]) * r.reward;
    ++steps_in_chunk_[i];
    c.stages_done = r.stages_done;
    if (r.done()) {
      c.terminated = r.terminated;
      c.truncated = r.truncated;
      EpisodeSummary e;
      e.env = i;
      e.episode = envs_->episodes_done(i) - 1;
      e.success = r.success;
      e.length = c.t_start + steps_in_chunk_[i];
      e.stages_done = r.stages_done;
      e.decisions = decisions_[i];
      e.warning = r.warning;
      Close(i, envs_->final_obs(i), transitions);
      chunk_counter_[i] = 0;
      decisions_[i] = 0;
      episodes->push_back(e);
    }
  }
}

}  // namespace dehp::actor

#include "actor/batched_envs.h"

#include <cstdio>
#include <cstdlib>

namespace dehp::actor {

BatchedEnvs::BatchedEnvs(const Task* task, int num_envs, uint64_t seed, double action_noise,
                         ThreadPool* pool)
    : task_(task), pool_(pool) {
  envs_.reserve(num_envs);
  rngs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    envs_.push_back(std::make_unique<Env>(task, action_noise));
    rngs_.emplace_back(seed, static_cast<uint64_t>(i));
  }
  queues_.resize(num_envs);
  const size_t n = static_cast<size_t>(num_envs) * task->spec().obs_dim;
  obs_.assign(n, 0.0f);
  final_obs_.assign(n, 0.0f);
  results_.resize(num_envs);
  episodes_done_.assign(num_envs, 0);
  active_.assign(num_envs, 1);
}

void BatchedEnvs::ResetAll() {
  pool_->ParallelFor(size(), [&](int i, int) {
    envs_[i]->Reset(&rngs_[i], &obs_[static_cast<size_t>(i) * spec().obs_dim]);
    queues_[i].clear();
    results_[i] = StepResult();
  });
}

std::vector<int> BatchedEnvs::NeedsChunk() const {
  std::vector<int> out;
  for (int i = 0; i < size(); ++i) {
    if (active_[i] && queues_[i].empty()) out.push_back(i);
  }
  return out;
}

void BatchedEnvs::Enqueue(int i, const float* actions, int count) {
  const int a = spec().action_dim;
  for (int k = 0; k < count; ++k) queues_[i].emplace_back(actions + k * a, actions + (k + 1) * a);
}

void BatchedEnvs::Step() {
  for (int i = 0; i < size(); ++i) {
    if (active_[i] && queues_[i].empty()) {
      std::fprintf(stderr, "BatchedEnvs::Step: env %d has no queued action\n", i);
      std::abort();
    }
  }
  const int od = spec().obs_dim;
  pool_->ParallelFor(size(), [&](int i, int) {
    if (!active_[i]) {
      results_[i] = StepResult();
      return;
    }
    float* o = &obs_[static_cast<size_t>(i) * od];
    const std::vector<float> action = std::move(queues_[i].front());
    queues_[i].pop_front();
    results_[i] = envs_[i]->Step(action.data(), &rngs_[i], o);
    if (results_[i].done()) {
      std::copy(o, o + od, &final_obs_[static_cast<size_t>(i) * od]);
      ++episodes_done_[i];
      queues_[i].clear();
      envs_[i]->Reset(&rngs_[i], o);
    }
  });
  total_steps_ += num_active();
}

void BatchedEnvs::SetObservationBounds(const std::vector<float>& lo, const std::vector<float>& hi) {
  for (auto& e : envs_) e->SetObservationBounds(lo, hi);
}

int BatchedEnvs::num_active() const {
  int n = 0;
  for (char a : active_) n += a;
  return n;
}

int64_t BatchedEnvs::warning_episodes() const {
  int64_t n = 0;
  for (const auto& e : envs_) n += e->warning_episodes();
  return n;
}

}  // namespace dehp::actor

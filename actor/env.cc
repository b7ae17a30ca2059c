#include "actor/env.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "actor/mujoco_util.h"

namespace dehp::actor {

Env::Env(const Task* task, double action_noise)
    : task_(task),
      env_(task->NewEnv()),
      action_noise_(action_noise),
      noisy_(task->spec().action_dim) {}

void Env::Reset(Rng* rng, float* obs) {
  env_->Reset(rng);
  t_ = 0;
  env_->Observe(obs);
  last_obs_.assign(obs, obs + task_->spec().obs_dim);
}

void Env::SetObservationBounds(std::vector<float> lo, std::vector<float> hi) {
  const size_t n = static_cast<size_t>(task_->spec().obs_dim);
  if (lo.size() != n || hi.size() != n) {
    std::fprintf(stderr, "Env::SetObservationBounds: %zu / %zu bounds for %zu obs dimensions\n",
                 lo.size(), hi.size(), n);
    std::abort();  // a programming error
  }
  obs_lo_ = std::move(lo);
  obs_hi_ = std::move(hi);
}

StepResult Env::Step(const float* action, Rng* rng, float* obs) {
  const TaskSpec& spec = task_->spec();
  for (int i = 0; i < spec.action_dim; ++i) {
    double a = action[i];
    if (action_noise_ > 0.0) a += action_noise_ * rng->Normal();
    noisy_[i] = static_cast<float>(std::clamp(a, -1.0, 1.0));
  }
  const int warnings_before = FatalWarningCount(env_->data());
  env_->Control(noisy_.data());
  ++t_;
  env_->Observe(obs);

  StepResult r;
  r.stages_done = env_->StagesDone();
  bool blown_up = false;
  for (size_t i = 0; i < obs_lo_.size(); ++i) {
    if (!(obs[i] >= obs_lo_[i] && obs[i] <= obs_hi_[i])) blown_up = true;
  }
  if (blown_up || FatalWarningCount(env_->data()) != warnings_before) {
    std::copy(last_obs_.begin(), last_obs_.end(), obs);  // see env.h
    r.truncated = true;
    r.warning = true;
    ++warning_episodes_;
    return r;
  }
  last_obs_.assign(obs, obs + spec.obs_dim);
  if (r.stages_done >= spec.num_stages) {
    r.reward = 1.0f;
    r.terminated = true;
    r.success = true;
  } else if (env_->Failed()) {
    r.terminated = true;
  } else if (t_ >= spec.max_steps) {
    r.truncated = true;
  }
  return r;
}

}  // namespace dehp::actor

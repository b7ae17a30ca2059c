#include "actor/stage_oracle.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace dehp::actor {

StageOracle::StageOracle(std::vector<int> h_by_stage, int horizon, int action_dim)
    : h_(std::move(h_by_stage)), A_(action_dim) {
  if (h_.empty()) {
    std::fprintf(stderr, "StageOracle: an empty list of horizons\n");
    std::abort();  // a programming error in the caller
  }
  for (int& h : h_) h = std::clamp(h, 1, horizon);
}

int StageOracle::HFor(int stages_done) const {
  return h_[std::clamp(stages_done, 0, static_cast<int>(h_.size()) - 1)];
}

bool StageOracle::Replan(int env, int /*queued*/, int stages_done) const {
  // -1: env has not decided yet
  return env < static_cast<int>(chunk_stage_.size()) && chunk_stage_[env] >= 0 &&
         chunk_stage_[env] != stages_done;
}

void StageOracle::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                         std::vector<int>* chosen_h) {
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->resize(b);
  for (size_t k = 0; k < b; ++k) {
    const int env = in.envs[k], stage = in.stages_done[k];
    if (env >= static_cast<int>(chunk_stage_.size())) chunk_stage_.resize(env + 1, -1);
    chunk_stage_[env] = stage;
    const int h = HFor(stage);
    const float* c = in.chunks.row(static_cast<Eigen::Index>(k)).data();
    (*next)[k].assign(c, c + static_cast<size_t>(h) * A_);
    (*chosen_h)[k] = h;
  }
}

}  // namespace dehp::actor

#include "common/dehp/episode_tally.h"

#include <algorithm>

namespace dehp {

void EpisodeTally::AddEpisode(bool success, int stages_done, int num_stages) {
  if (static_cast<int>(stage_episodes.size()) < num_stages) stage_episodes.resize(num_stages, 0);
  ++episodes;
  successes += success;
  stage_fraction_sum += static_cast<double>(std::min(stages_done, num_stages)) / num_stages;
  for (int k = 0; k < stages_done && k < num_stages; ++k) ++stage_episodes[k];
}

void EpisodeTally::Merge(const EpisodeTally& other) {
  episodes += other.episodes;
  successes += other.successes;
  stage_fraction_sum += other.stage_fraction_sum;
  env_steps += other.env_steps;
  if (stage_episodes.size() < other.stage_episodes.size()) {
    stage_episodes.resize(other.stage_episodes.size(), 0);
  }
  for (size_t k = 0; k < other.stage_episodes.size(); ++k)
    stage_episodes[k] += other.stage_episodes[k];
}

v1::IterationSummary EpisodeTally::ToProto() const {
  v1::IterationSummary s;
  s.set_episodes(episodes);
  s.set_successes(successes);
  s.set_stage_fraction_sum(stage_fraction_sum);
  s.set_env_steps(env_steps);
  for (int64_t n : stage_episodes) s.add_stage_episodes(n);
  return s;
}

EpisodeTally EpisodeTally::FromProto(const v1::IterationSummary& s) {
  EpisodeTally t;
  t.episodes = s.episodes();
  t.successes = s.successes();
  t.stage_fraction_sum = s.stage_fraction_sum();
  t.env_steps = s.env_steps();
  t.stage_episodes.assign(s.stage_episodes().begin(), s.stage_episodes().end());
  return t;
}

}  // namespace dehp

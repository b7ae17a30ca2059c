// Episode statistics of a batch of episodes: one tally for every place that
// counts them (the actor's sync and async loops, the single-process trainer,
// the learner's iteration buffer), with its wire form v1::IterationSummary.
#ifndef DEHP_COMMON_DEHP_EPISODE_TALLY_H_
#define DEHP_COMMON_DEHP_EPISODE_TALLY_H_

#include <cstdint>
#include <vector>

#include "dehp/v1/service.pb.h"

namespace dehp {

struct EpisodeTally {
  EpisodeTally() = default;
  explicit EpisodeTally(int num_stages) : stage_episodes(num_stages, 0) {}

  int64_t episodes = 0;
  int64_t successes = 0;
  double stage_fraction_sum = 0.0;      // sum over episodes of stages_done / num_stages
  std::vector<int64_t> stage_episodes;  // [k]: episodes that completed stage k+1
  int64_t env_steps = 0;

  // One ended episode; stages_done beyond num_stages counts as num_stages.
  void AddEpisode(bool success, int stages_done, int num_stages);
  // Adds other's counts (stage_episodes grows to the longer of the two).
  void Merge(const EpisodeTally& other);

  double success_rate() const {
    return episodes > 0 ? static_cast<double>(successes) / episodes : 0;
  }
  double stage_success() const { return episodes > 0 ? stage_fraction_sum / episodes : 0; }

  v1::IterationSummary ToProto() const;
  static EpisodeTally FromProto(const v1::IterationSummary& summary);
};

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_EPISODE_TALLY_H_

// One chunk-level transition of DEHP's SMDP, as produced by an actor's
// rollout and consumed by the learner (single-process or over the wire).
#ifndef DEHP_COMMON_DEHP_CHUNK_TRANSITION_H_
#define DEHP_COMMON_DEHP_CHUNK_TRANSITION_H_

#include <cstdint>
#include <vector>

namespace dehp {

struct ChunkTransition {
  int env = 0;
  int64_t episode = 0;         // the env's episode counter
  int chunk_index = 0;         // within the episode
  int t_start = 0;             // env step of the decision within the episode
  std::vector<float> obs;      // raw obs at the decision
  std::vector<float> chunk_n;  // normalised chunk, H*A
  int h = 0;                   // sampled horizon
  int executed = 0;            // steps actually run (< h if the episode ended)
  double logp = 0.0;           // behaviour log pi_len(h | s, a)
  double reward = 0.0;         // R_k = sum_j gamma^j r_{t_k + j}
  bool terminated = false;  // episode reached an absorbing end (our tasks: success); no bootstrap
  bool truncated = false;   // time limit / MuJoCo warning: bootstrap from next_obs
  int stages_done = 0;      // at the chunk's end
  std::vector<float> next_obs;  // raw obs after the chunk (bootstrap state)
  int64_t policy_version = 0;   // head version that chose h (the distributed service)
  bool episode_end() const { return terminated || truncated; }
};

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_CHUNK_TRANSITION_H_

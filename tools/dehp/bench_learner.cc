// `dehp bench learner`: the learner's PPO iteration (DehpLearner::Learn: GAE,
// critic and head epochs over minibatches) on a synthetic batch of chunk
// transitions of a task's shape, at 1 and at --threads learner threads in the
// same run, so the ratio is the data-parallel speed-up on this machine.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/normalizer.h"
#include "common/rng.h"
#include "learner/dehp_learner.h"
#include "tools/dehp/bench_record.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"

ABSL_FLAG(int, chunks, 4714,
          "bench learner: chunk transitions per iteration (default: a Table 1 iteration)");
ABSL_FLAG(std::string, shape, "44,7,16",
          "bench learner: OBS_DIM,ACTION_DIM,H of the transitions (default multi_insertion's)");

namespace dehp::cli {

absl::Status RunLearnerBench() {
  std::vector<int> shape;
  for (absl::string_view p : absl::StrSplit(absl::GetFlag(FLAGS_shape), ',')) {
    int v = 0;
    if (!absl::SimpleAtoi(p, &v) || v < 1) {
      return absl::InvalidArgumentError("--shape=OBS_DIM,ACTION_DIM,H: three positive integers");
    }
    shape.push_back(v);
  }
  if (shape.size() != 3) {
    return absl::InvalidArgumentError("--shape=OBS_DIM,ACTION_DIM,H: three positive integers");
  }
  const int obs_dim = shape[0], action_dim = shape[1], horizon = shape[2];
  const int n = absl::GetFlag(FLAGS_chunks);
  if (n < 1) return absl::InvalidArgumentError("--chunks must be >= 1");
  std::string config_path = absl::GetFlag(FLAGS_config);
  if (config_path.empty()) config_path = "configs/multi_insertion_train.textproto";
  absl::StatusOr<v1::TrainConfig> tc = LoadTrainConfig(config_path);
  if (!tc.ok()) return tc.status();
  tc->mutable_ppo()->set_critic_warmup_iterations(0);  // measure critic and head
  const int threads = std::max(1, absl::GetFlag(FLAGS_threads));
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 5.0;

  // 16 envs, one episode each, contiguous chunks: the shape of an actor's batch.
  Rng rng(11);
  std::vector<ChunkTransition> batch(n);
  const int envs = 16;
  for (int i = 0; i < n; ++i) {
    ChunkTransition& c = batch[i];
    c.env = i % envs;
    c.chunk_index = i / envs;
    c.t_start = c.chunk_index * 4;
    c.obs.resize(obs_dim);
    c.next_obs.resize(obs_dim);
    for (float& x : c.obs) x = static_cast<float>(rng.Uniform() * 2 - 1);
    for (float& x : c.next_obs) x = static_cast<float>(rng.Uniform() * 2 - 1);
    c.chunk_n.resize(static_cast<size_t>(horizon) * action_dim);
    for (float& x : c.chunk_n) x = static_cast<float>(rng.Uniform() * 2 - 1);
    c.h = 1 + rng.UniformInt(horizon);
    c.executed = c.h;
    c.logp = -std::log(static_cast<double>(horizon));
    c.reward = rng.Uniform() < 0.05 ? 1.0 : 0.0;
    c.stages_done = 0;
  }
  absl::StatusOr<diffusion::MinMaxNormalizer> norm = diffusion::MinMaxNormalizer::Create(
      std::vector<float>(obs_dim, -1.0f), std::vector<float>(obs_dim, 1.0f));
  if (!norm.ok()) return norm.status();

  std::printf(
      "learner PPO iteration: %d chunks (obs %d, action %d, H %d), %s: %d epochs, minibatch %d\n",
      n, obs_dim, action_dim, horizon, config_path.c_str(), tc->ppo().epochs(),
      tc->ppo().minibatch_size());
  std::printf("  %8s %14s %14s %8s\n", "threads", "iterations/s", "chunks/s", "speed-up");
  double base = 0.0;
  std::vector<int> counts = {1};
  if (threads > 1) counts.push_back(threads);
  for (int t : counts) {
    LearnerSpec spec = LearnerSpecFor(ChunkShape{obs_dim, action_dim, horizon}, *tc);
    spec.threads = t;
    absl::StatusOr<std::unique_ptr<DehpLearner>> learner = DehpLearner::Create(spec, *norm);
    if (!learner.ok()) return learner.status();
    (*learner)->Learn(batch);  // warm-up: allocations, caches
    int calls = 0;
    const absl::Time start = absl::Now();
    while (calls < 2 || absl::ToDoubleSeconds(absl::Now() - start) < seconds) {
      (*learner)->Learn(batch);
      ++calls;
    }
    const double per_s = calls / absl::ToDoubleSeconds(absl::Now() - start);
    if (t == 1) base = per_s;
    BenchRecord::Get().Add(absl::StrCat("learner/threads", t, "/chunks_per_s"), per_s * n,
                           "chunks/s");
    if (t > 1) {
      BenchRecord::Get().Add(absl::StrCat("learner/threads", t, "/speedup"), per_s / base, "x");
    }
    std::printf("  %8d %14.2f %14.0f %7.2fx\n", t, per_s, per_s * n, per_s / base);
    std::fflush(stdout);
  }
  return absl::OkStatus();
}

}  // namespace dehp::cli

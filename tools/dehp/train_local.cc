// dehp train-local: single-process DEHP training. Batched envs with the frozen
// base policy produce chunk transitions; the DEHP learner (critic + PPO on the
// horizon head) updates; metrics, evaluations and checkpoints go to --out.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "actor/client/iteration_collector.h"
#include "actor/rollout.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/checkpoint.h"
#include "common/crc32c.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/metrics_file.h"
#include "common/text_config.h"
#include "learner/dehp_learner.h"
#include "learner/metrics_row.h"
#include "learner/service/checkpoint_dir.h"
#include "tools/dehp/command.h"
#include "tools/dehp/evaluate.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/task_flags.h"

namespace dehp::cli {
namespace {

namespace fs = std::filesystem;

absl::Status Run(const std::vector<std::string>&) {
  const std::string out = absl::GetFlag(FLAGS_out);
  const std::string policy_path = absl::GetFlag(FLAGS_policy);
  if (out.empty() || policy_path.empty()) {
    return absl::InvalidArgumentError(
        "--policy=FILE and --out=DIR are required (see `dehp train-local --help`)");
  }
  absl::StatusOr<v1::TrainConfig> loaded_config = LoadTrainConfig(absl::GetFlag(FLAGS_config));
  if (!loaded_config.ok()) return loaded_config.status();
  v1::TrainConfig tc = *loaded_config;
  absl::StatusOr<int> steps = StepsFlag();
  if (!steps.ok()) return steps.status();
  if (*steps > 0) tc.set_iterations(*steps);
  if (absl::GetFlag(FLAGS_envs) > 0) tc.set_envs(absl::GetFlag(FLAGS_envs));

  absl::StatusOr<v1::TaskConfig> task_config = TaskConfigFromFlags();
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded = actor::LoadTaskAndPolicy(*task_config, policy_path);
  if (!loaded.ok()) return loaded.status();
  const actor::Task& task = *loaded->task;
  const diffusion::DiffusionPolicy& policy = *loaded->policy;
  const actor::TaskSpec& spec = task.spec();
  const uint32_t policy_crc = loaded->policy_crc32c;

  absl::StatusOr<std::unique_ptr<DehpLearner>> learner =
      DehpLearner::Create(LearnerSpecFor(spec, tc), policy.obs_normalizer());
  if (!learner.ok()) return learner.status();

  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat("cannot create '", out, "'"));
  const service::CheckpointDir checkpoints(out, tc.keep_checkpoints());
  const std::string csv_path = (fs::path(out) / "metrics.csv").string();
  const std::string jsonl_path = (fs::path(out) / "metrics.jsonl").string();
  const std::string eval_path = (fs::path(out) / "eval.jsonl").string();
  int64_t env_steps = 0, chunks_total = 0;
  if (absl::GetFlag(FLAGS_resume)) {
    std::string from;
    absl::StatusOr<v1::LearnerCheckpoint> c = checkpoints.Newest(&from);
    if (!c.ok()) return c.status();
    if (c->base_policy_crc32c() != policy_crc) {
      return absl::FailedPreconditionError(
          absl::StrCat(from, " was trained on a different base policy than '", policy_path, "'"));
    }
    absl::Status s = (*learner)->Restore(*c, from);
    if (!s.ok()) return s;
    env_steps = c->env_steps();
    chunks_total = c->chunks();
    for (const auto& [path, csv] :
         {std::pair{csv_path, true}, std::pair{jsonl_path, false}, std::pair{eval_path, false}}) {
      absl::Status t = TruncateMetricsFile(path, c->iteration() - 1, csv);
      if (!t.ok()) return t;
    }
    std::printf("train-local: resumed from %s at iteration %lld\n", from.c_str(),
                static_cast<long long>(c->iteration()));
  } else {
    if (fs::exists(csv_path) && !absl::GetFlag(FLAGS_force)) {
      return absl::AlreadyExistsError(absl::StrCat(
          "'", out, "' already holds a run; pass --resume to continue it or --force to restart"));
    }
    for (const auto& e : fs::directory_iterator(out, ec)) {
      if (e.path().extension() == ".ckpt") fs::remove(e.path(), ec);
    }
    std::string header =
        "iteration,env_steps,chunks,episodes,success,stage_success,mean_h,policy_loss,"
        "value_loss,entropy,approx_kl,clip_fraction,explained_variance,head_updated,seconds";
    for (int h = 1; h <= spec.horizon; ++h) absl::StrAppend(&header, ",h", h);
    absl::Status s = WriteFileAtomic(csv_path, header + "\n");
    if (!s.ok()) return s;
    s = WriteFileAtomic(jsonl_path, "");
    if (!s.ok()) return s;
    s = WriteFileAtomic(eval_path, "");
    if (!s.ok()) return s;
  }

  const int threads = std::max(1, absl::GetFlag(FLAGS_threads));
  ThreadPool pool(threads);
  const double gamma = (*learner)->ppo().gamma();
  const DecisionFeature feature = DistanceToHoleFeature(task);
  std::printf("train-local: %s, %d envs x %d steps/iteration, %d iterations, noise %g, gamma %g\n",
              spec.name.c_str(), tc.envs(), tc.steps_per_env(), tc.iterations(),
              task.config().action_noise(), gamma);
  std::printf("  %5s %9s %7s %8s %6s %8s %8s %7s %6s %7s\n", "iter", "env_steps", "chunks",
              "success", "mean_h", "pi_loss", "v_loss", "kl", "clip", "ev");
  const absl::Time start = absl::Now();

  auto evaluate = [&](int64_t iteration) {
    EvalOptions o;
    o.episodes = tc.eval_episodes();
    o.seeds = 1;
    o.seed = tc.seed();
    o.envs = tc.envs();
    o.threads = threads;
    const ExecutionHorizonHead<float>* head = &(*learner)->head();
    const EvalResult r = Evaluate(
        task, policy, [head] { return std::make_unique<actor::HeadHorizon>(head, false); }, o,
        feature);
    DistanceProfile prof;
    prof.Add(r.decisions);
    std::ofstream f(eval_path, std::ios::app);
    f << absl::StrFormat("{\"iteration\": %lld, \"result\": %s, \"h_vs_distance\": %s}\n",
                         static_cast<long long>(iteration), r.Json(), prof.Json());
    std::printf("  eval @%lld: success %.1f%%, mean executed h %.2f, calls/episode %.1f\n",
                static_cast<long long>(iteration), 100 * r.success_mean, r.executed_h_mean,
                r.calls_mean);
  };

  const int64_t first = (*learner)->iteration();
  const int stop_after = absl::GetFlag(FLAGS_stop_after);
  for (int64_t it = first; it < tc.iterations(); ++it) {
    const bool last_now = (stop_after > 0 && it + 1 - first >= stop_after);
    // Every iteration starts fresh episodes from streams of (seed, iteration),
    // so a resumed run sees exactly the episodes an uninterrupted one would.
    const uint64_t seed =
        DomainSeed(tc.seed() * 0x100000001b3ull + static_cast<uint64_t>(it), SeedDomain::kTrain);
    actor::HeadHorizon horizon(&(*learner)->head(), /*greedy=*/false);
    // The actors' collection protocol: each env runs steps_per_env steps,
    // then finishes its current episode.
    actor::CollectOptions co;
    co.envs = tc.envs();
    co.steps_per_env = tc.steps_per_env();
    co.seed = seed;
    co.gamma = gamma;
    actor::CollectedIteration collected =
        actor::CollectIteration(task, policy, &horizon, &pool, co);
    const std::vector<ChunkTransition>& transitions = collected.transitions;
    env_steps += collected.tally.env_steps;
    chunks_total += static_cast<int64_t>(transitions.size());
    const UpdateStats st = (*learner)->Learn(transitions);

    std::vector<int> hist(spec.horizon, 0);
    double sum_h = 0;
    for (const auto& c : transitions) {
      ++hist[c.h - 1];
      sum_h += c.h;
    }
    const size_t n_episodes = static_cast<size_t>(collected.tally.episodes);
    const double success = static_cast<double>(collected.tally.successes) /
                           static_cast<double>(std::max<size_t>(1, n_episodes));
    const double stages =
        collected.tally.stage_fraction_sum / static_cast<double>(std::max<size_t>(1, n_episodes));
    const double mean_h = sum_h / std::max<size_t>(1, transitions.size());
    const double secs = absl::ToDoubleSeconds(absl::Now() - start);
    {
      std::ofstream csv(csv_path, std::ios::app);
      csv << absl::StrFormat(
          "%lld,%lld,%zu,%zu,%.4f,%.4f,%.3f,%.6f,%.6f,%.4f,%.6f,%.4f,%.4f,%d,%.1f",
          static_cast<long long>(it), static_cast<long long>(env_steps), transitions.size(),
          n_episodes, success, stages, mean_h, st.policy_loss, st.value_loss, st.entropy,
          st.approx_kl, st.clip_fraction, st.explained_variance, st.head_updated ? 1 : 0, secs);
      for (int c : hist) csv << "," << c;
      csv << "\n";
      MetricsRow row;
      row.iteration = it;
      row.version = it + 1;
      row.env_steps = env_steps;
      row.chunks = static_cast<int64_t>(transitions.size());
      row.episodes = static_cast<int64_t>(n_episodes);
      row.success = success;
      row.stage_success = stages;
      row.mean_h = mean_h;
      row.horizon_hist.assign(hist.begin(), hist.end());
      row.stats = st;
      row.seconds = secs;
      row.time = absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch());
      std::ofstream jl(jsonl_path, std::ios::app);
      jl << MetricsJsonLine(row);
    }
    std::printf("  %5lld %9lld %7zu %7.1f%% %6.2f %8.4f %8.4f %7.4f %6.3f %7.3f\n",
                static_cast<long long>(it), static_cast<long long>(env_steps), transitions.size(),
                100 * success, mean_h, st.policy_loss, st.value_loss, st.approx_kl,
                st.clip_fraction, st.explained_variance);
    std::fflush(stdout);

    const int64_t done = it + 1;
    if (tc.eval_every() > 0 && (done % tc.eval_every() == 0 || done == tc.iterations())) {
      evaluate(it);
    }
    if (done % tc.checkpoint_every() == 0 || done == tc.iterations() || last_now) {
      v1::LearnerCheckpoint c;
      (*learner)->Save(&c);
      c.set_version(done);
      c.set_env_steps(env_steps);
      c.set_chunks(chunks_total);
      c.set_base_policy_crc32c(policy_crc);
      c.set_task(spec.name);
      absl::Status s = checkpoints.Write(c);
      if (!s.ok()) return s;
    }
    if (last_now && done < tc.iterations()) {
      std::printf("train-local: stopped after %d iterations; continue with --resume\n", stop_after);
      return absl::OkStatus();
    }
  }
  std::printf("train-local: done; head in %s/head.ckpt, metrics in %s\n", out.c_str(),
              csv_path.c_str());
  return absl::OkStatus();
}

}  // namespace

const Command kTrainLocalCommand = {
    "train-local",
    "single-process DEHP training of the horizon head (PPO) on batched envs",
    R"(dehp train-local: train the execution-horizon head and critic in one process.

usage: dehp train-local --task=point_insert --policy=policy.ckpt --out=run/
                        [--config=configs/point_insert_train.textproto] [--resume]

  --policy=FILE     frozen base policy (dehp pretrain)
  --task=NAME|FILE  task name or TaskConfig .textproto;  --noise=SIGMA overrides its noise
  --config=FILE     TrainConfig textproto: head, critic, PPO, envs, iterations, eval,
                    checkpoints (every field has a default)
  --out=DIR         run directory: metrics.csv, metrics.jsonl (per iteration), eval.jsonl
                    (periodic evaluation with the h-vs-distance profile), ckpt-NNNNNN.ckpt
                    (newest kept) and head.ckpt (latest head, for `dehp eval --head`)
  --resume          continue from the newest readable checkpoint in DIR (corrupt ones are
                    skipped with a warning); the run continues exactly as if uninterrupted
  --force           start over in a DIR that already holds a run
  --stop_after=N    run at most N iterations now, checkpoint and exit (continue with --resume)
  --steps=N         override iterations;  --envs=B  override envs;  --threads=T (default 2)
)",
    Run,
};

}  // namespace dehp::cli

// dehp train: two-process (or 1 + N process) DEHP training on this machine.
// Starts one dehp-learner and --actors dehp-actor processes on loopback,
// supervises them (a crashed actor or learner is restarted; the learner
// resumes from its newest checkpoint), shows progress from GetStatus, stops
// cleanly on Ctrl-C (the learner drains and checkpoints; rerunning the same
// command resumes), and ends with a table of the best fixed horizons against
// the trained head on held-out evaluation seeds.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "actor/client/learner_client.h"
#include "actor/run_setup.h"
#include "common/dehp/train_config.h"
#include "common/file_io.h"
#include "common/text_config.h"
#include "google/protobuf/text_format.h"
#include "learner/service/checkpoint_dir.h"
#include "tools/dehp/command.h"
#include "tools/dehp/evaluate.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/head_file.h"
#include "tools/dehp/live_eval.h"
#include "tools/dehp/progress.h"
#include "tools/dehp/restart_policy.h"
#include "tools/dehp/supervisor.h"
#include "tools/dehp/task_flags.h"
#include "tools/dehp/train_comparison.h"
#include "tools/dehp/train_processes.h"

ABSL_FLAG(int, actors, 1, "train: actor processes");
ABSL_FLAG(int, actor_threads, 1, "train: env and sampler threads per actor");
ABSL_FLAG(std::string, mode, "",
          "train: learner mode, sync or async (default: the config's mode, sync)");
ABSL_FLAG(int, max_policy_lag, -1,
          "train: async mode's oldest usable chunk, in versions (default: the config's, 2)");
ABSL_FLAG(std::string, compare_hs, "1,2,4,8",
          "train: fixed horizons the final table compares the head with ('' = no table)");
ABSL_FLAG(std::string, learner_bin, "",
          "train: dehp-learner executable (default: found next "
          "to dehp, in the build tree or on PATH)");
ABSL_FLAG(std::string, actor_bin, "", "train: dehp-actor executable (default: as --learner_bin)");
ABSL_FLAG(int, max_restarts, 5,
          "train: give up when one process crashed more than this many times within "
          "--restart_window_s (each restart waits 1 s, doubling per recent crash up to 30 s)");
ABSL_FLAG(double, restart_window_s, 600,
          "train: crashes older than this many seconds no longer count toward --max_restarts");
ABSL_FLAG(int, learner_threads, 1,
          "train: the learner's PPO threads (data-parallel minibatch shards; results depend on "
          "the count, not on timing)");
ABSL_FLAG(int, eval_threads, 1,
          "train: threads of the live evaluation (every eval_every iterations of the config)");
ABSL_FLAG(bool, fresh, false,
          "train: if every checkpoint in DIR/run/ is unreadable, move them aside and start a new "
          "run (dehp-learner --fresh) instead of refusing");

namespace dehp::cli {
namespace {

namespace fs = std::filesystem;

volatile sig_atomic_t g_interrupted = 0;
void OnInterrupt(int) { g_interrupted = 1; }

std::string Thousands(int64_t n) {
  if (n >= 10'000'000) return absl::StrFormat("%.1fM", n / 1e6);
  if (n >= 10'000) return absl::StrFormat("%.0fk", n / 1e3);
  return absl::StrCat(n);
}

// What the flags ask for, all checked before any process starts or any file
// is written.
struct TrainPlan {
  std::string out, policy_path;
  int actors = 1;
  std::vector<int> compare_hs;  // fixed h for the closing comparison
  int comparison_episodes = 100;
  v1::TaskConfig task_config;  // with --noise applied
  actor::TaskAndPolicy loaded;
  v1::TrainConfig train_config;  // with --mode, --max_policy_lag, --steps applied
  std::string learner_bin, actor_bin;
};

absl::StatusOr<TrainPlan> PlanFromFlags() {
  TrainPlan plan;
  plan.out = absl::GetFlag(FLAGS_out);
  plan.policy_path = absl::GetFlag(FLAGS_policy);
  if (plan.out.empty() || plan.policy_path.empty()) {
    return absl::InvalidArgumentError("--policy=FILE and --out=DIR are required");
  }
  plan.actors = absl::GetFlag(FLAGS_actors);
  if (plan.actors < 1 || plan.actors > 64) {
    return absl::InvalidArgumentError("--actors must be 1..64");
  }
  for (absl::string_view s :
       absl::StrSplit(absl::GetFlag(FLAGS_compare_hs), ',', absl::SkipWhitespace())) {
    int h = 0;
    if (!absl::SimpleAtoi(s, &h) || h < 1) {
      return absl::InvalidArgumentError(absl::StrCat("--compare_hs: '", s, "' is not an h >= 1"));
    }
    plan.compare_hs.push_back(h);
  }
  absl::StatusOr<v1::TaskConfig> task_config = TaskConfigFromFlags();
  if (!task_config.ok()) return task_config.status();
  plan.task_config = *std::move(task_config);
  absl::StatusOr<actor::TaskAndPolicy> loaded =
      actor::LoadTaskAndPolicy(plan.task_config, plan.policy_path);
  if (!loaded.ok()) return loaded.status();
  plan.loaded = *std::move(loaded);
  const int horizon = plan.loaded.task->spec().horizon;
  for (int h : plan.compare_hs) {
    if (h > horizon) {
      return absl::InvalidArgumentError(
          absl::StrCat("--compare_hs: h = ", h, " exceeds the policy's H = ", horizon));
    }
  }
  TrainConfigOverrides overrides;
  overrides.mode = absl::GetFlag(FLAGS_mode);
  overrides.max_policy_lag = absl::GetFlag(FLAGS_max_policy_lag);
  absl::StatusOr<v1::TrainConfig> train_config =
      LoadTrainConfig(absl::GetFlag(FLAGS_config), overrides);
  if (!train_config.ok()) return train_config.status();
  plan.train_config = *std::move(train_config);
  absl::StatusOr<int> steps = StepsFlag();
  if (!steps.ok()) return steps.status();
  if (*steps > 0) plan.train_config.set_iterations(*steps);
  const absl::StatusOr<int> episodes = EpisodesFlag(100);
  if (!episodes.ok()) return episodes.status();
  plan.comparison_episodes = *episodes;
  absl::StatusOr<std::string> learner_bin =
      FindBinary(absl::GetFlag(FLAGS_learner_bin), "dehp-learner", "learner");
  if (!learner_bin.ok()) return learner_bin.status();
  plan.learner_bin = *learner_bin;
  absl::StatusOr<std::string> actor_bin =
      FindBinary(absl::GetFlag(FLAGS_actor_bin), "dehp-actor", "actor");
  if (!actor_bin.ok()) return actor_bin.status();
  plan.actor_bin = *actor_bin;
  return plan;
}

// What --out already holds. A run directory with checkpoints is resumed; it
// is refused, before anything is written, if they belong to another base
// policy or task, or if none is readable (unless --fresh).
struct RunDirState {
  bool resumed = false;   // it holds a readable checkpoint
  bool finished = false;  // its newest checkpoint ends the run
};

absl::StatusOr<RunDirState> InspectRunDir(const TrainPlan& plan) {
  const service::CheckpointDir dir((fs::path(plan.out) / "run").string(), 1);
  std::string from;
  absl::StatusOr<v1::LearnerCheckpoint> c = dir.Newest(&from);
  if (c.ok() && (c->base_policy_crc32c() != plan.loaded.policy_crc32c ||
                 c->task() != plan.loaded.task->spec().name)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", plan.out, "' holds a run of another base policy or task (", from, "), not of '",
        plan.policy_path, "': pass another --out, or the policy that run was trained on"));
  }
  if (absl::IsDataLoss(c.status()) && !absl::GetFlag(FLAGS_fresh)) {
    return absl::DataLossError(
        absl::StrCat("every checkpoint in '", dir.dir(),
                     "' is unreadable; pass --fresh to move them aside and start over"));
  }
  RunDirState state;
  state.resumed = c.ok();
  state.finished = c.ok() && c->iteration() >= plan.train_config.iterations();
  if (state.finished) {
    std::printf("train: %s already holds a finished run (iteration %lld of %d)\n", plan.out.c_str(),
                static_cast<long long>(c->iteration()), plan.train_config.iterations());
  }
  return state;
}

// The run's task (with --noise applied) and config, as the processes read
// them; a rerun with the same flags writes the same files and resumes.
struct RunFiles {
  std::string task_file, config_file;
};

absl::StatusOr<RunFiles> WriteRunFiles(const TrainPlan& plan) {
  std::error_code ec;
  fs::create_directories(fs::path(plan.out) / "logs", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat("cannot create '", plan.out, "/logs'"));
  RunFiles files;
  std::string text;
  google::protobuf::TextFormat::PrintToString(plan.task_config, &text);
  files.task_file = (fs::path(plan.out) / "task.textproto").string();
  absl::Status s = WriteFileAtomic(files.task_file, text);
  if (!s.ok()) return s;
  google::protobuf::TextFormat::PrintToString(plan.train_config, &text);
  files.config_file = (fs::path(plan.out) / "train.textproto").string();
  s = WriteFileAtomic(files.config_file, text);
  if (!s.ok()) return s;
  return files;
}

// One progress line from the learner's GetStatus (and the live evaluation).
std::string ProgressLine(const v1::LearnerStatus& st, int actors, absl::Duration elapsed,
                         std::optional<absl::Duration> left, const LiveEvaluator* evaluator) {
  int alive = 0;
  for (const v1::ActorStatus& a : st.actors()) alive += a.alive();
  std::string line = absl::StrFormat(
      "train: iteration %lld/%d  env steps %s  success %.1f%%  stages %.2f  mean h %.2f  "
      "v_loss %.3f  actors %d/%d  %.0fs",
      static_cast<long long>(st.iteration()), st.target_iterations(), Thousands(st.env_steps()),
      100 * st.rolling_success(), st.rolling_stage_success(), st.mean_h(), st.value_loss(), alive,
      actors, absl::ToDoubleSeconds(elapsed));
  if (left.has_value()) absl::StrAppend(&line, "  eta ", ShortDuration(*left));
  if (evaluator != nullptr) {
    const std::string e = evaluator->Summary();
    if (!e.empty()) absl::StrAppend(&line, "  ", e);
  }
  return line;
}

// Trains to the end of the run: starts the processes, shows progress, restarts
// crashed processes, runs the live evaluation, and stops everything in order.
// OK also when interrupted (the run then resumes with the same command).
absl::Status SuperviseTraining(const TrainPlan& plan, const RunFiles& files, bool resumed) {
  const v1::TrainConfig& tc = plan.train_config;
  TrainProcessOptions po;
  po.learner_bin = plan.learner_bin;
  po.actor_bin = plan.actor_bin;
  po.policy_path = plan.policy_path;
  po.task_file = files.task_file;
  po.config_file = files.config_file;
  po.run_dir = (fs::path(plan.out) / "run").string();
  po.log_dir = (fs::path(plan.out) / "logs").string();
  po.actors = plan.actors;
  po.actor_threads = absl::GetFlag(FLAGS_actor_threads);
  po.learner_threads = absl::GetFlag(FLAGS_learner_threads);
  po.async = IsAsync(tc);
  po.fresh = absl::GetFlag(FLAGS_fresh);
  po.restarts = RestartPolicy(absl::GetFlag(FLAGS_max_restarts),
                              absl::Seconds(absl::GetFlag(FLAGS_restart_window_s)),
                              absl::Seconds(1), absl::Seconds(30));
  TrainingProcesses processes(po);

  struct sigaction sa = {};
  sa.sa_handler = OnInterrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::printf(
      "train: %s, noise %g, %s mode, 1 learner + %d actor(s) x %d thread(s), "
      "%d iterations of %d envs x %d steps\n  logs: %s/logs/, checkpoints: %s/run/\n",
      plan.loaded.task->spec().name.c_str(), plan.task_config.action_noise(), ModeName(tc.mode()),
      plan.actors, po.actor_threads, tc.iterations(), tc.envs(), tc.steps_per_env(),
      plan.out.c_str(), plan.out.c_str());
  std::fflush(stdout);
  absl::Status s = processes.Start(&g_interrupted);
  if (!s.ok()) return s;
  const std::string& address = processes.address();
  std::printf("train: learner at %s (`dehp status --learner=%s` from another terminal)\n",
              address.c_str(), address.c_str());
  std::fflush(stdout);
  std::unique_ptr<v1::Learner::Stub> stub =
      v1::Learner::NewStub(actor::MakeLearnerChannel(address, 64));
  // The live evaluation (eval_every, eval_episodes of the config) runs in
  // this process, beside the actors.
  std::unique_ptr<LiveEvaluator> evaluator;
  if (tc.eval_every() > 0) {
    LiveEvalOptions lo;
    lo.run_dir = po.run_dir;
    lo.eval_every = tc.eval_every();
    lo.episodes = tc.eval_episodes();
    lo.seed = tc.seed();
    lo.threads = std::max(1, absl::GetFlag(FLAGS_eval_threads));
    lo.head_config = tc.head();
    lo.base_policy_crc32c = plan.loaded.policy_crc32c;
    evaluator =
        std::make_unique<LiveEvaluator>(*plan.loaded.task, *plan.loaded.policy, stub.get(), lo);
    s = evaluator->Start(resumed);
    if (!s.ok()) {
      evaluator.reset();
      std::printf("train: warning: no live evaluation: %s\n", std::string(s.message()).c_str());
    }
  }
  const bool tty = isatty(fileno(stdout));
  auto notice = [tty](const std::string& line) {
    std::printf("%strain: %s\n", tty ? "\n" : "", line.c_str());
    std::fflush(stdout);
  };
  absl::Time last_print = absl::InfinitePast();
  const absl::Time start = absl::Now();
  RemainingTime remaining;  // from this run's iterations only, so a resume reads right
  absl::StatusOr<bool> done = false;
  while (!g_interrupted) {
    done = processes.Poll(&g_interrupted, notice);
    if (!done.ok() || *done) break;
    if (absl::Now() - last_print >= (tty ? absl::Seconds(1) : absl::Seconds(15))) {
      absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(2));
      if (st.ok()) {
        const absl::Time now = absl::Now();
        const std::string line = ProgressLine(
            *st, plan.actors, now - start,
            remaining.Sample(st->iteration(), st->target_iterations(), now), evaluator.get());
        if (tty) {
          std::printf("\r%-120s", line.c_str());
        } else {
          std::printf("%s\n", line.c_str());
        }
        std::fflush(stdout);
      }
      last_print = absl::Now();
    }
    absl::SleepFor(absl::Milliseconds(200));
  }
  if (tty) std::printf("\n");
  if (!done.ok() || !*done) {
    // Ctrl-C, SIGTERM or a failure: the learner drains (finishes the
    // iteration it is learning, checkpoints) before the actors go.
    std::printf("train: %s; stopping the learner (it checkpoints) and the actors\n",
                done.ok() ? "interrupted" : std::string(done.status().message()).c_str());
    std::fflush(stdout);
    if (evaluator != nullptr) evaluator->Stop();  // after an evaluation in progress
    processes.StopAll();
    if (!done.ok()) return done.status();
    std::printf("train: stopped; run the same command again to resume from %s/run/\n",
                plan.out.c_str());
    return absl::OkStatus();
  }
  processes.StopAfterTraining();
  if (evaluator != nullptr) {
    std::printf("train: evaluating the final head (%d episodes)\n", tc.eval_episodes());
    std::fflush(stdout);
    evaluator->Finish();
    std::printf(
        "train: %s; every evaluation in %s/run/eval.jsonl, the best head in "
        "%s/run/head_best.ckpt\n",
        evaluator->Summary().c_str(), plan.out.c_str(), plan.out.c_str());
  }
  std::printf("train: training done in %.0f s (learner restarts: %d, actor restarts: %d)\n",
              absl::ToDoubleSeconds(absl::Now() - start), processes.learner_restarts(),
              processes.actor_restarts());
  std::fflush(stdout);
  return absl::OkStatus();
}

absl::Status Run(const std::vector<std::string>&) {
  absl::StatusOr<TrainPlan> plan = PlanFromFlags();
  if (!plan.ok()) return plan.status();
  absl::StatusOr<RunDirState> state = InspectRunDir(*plan);
  if (!state.ok()) return state.status();
  if (state->finished) {
    // Done, unless the run only lacks its comparison.
    absl::StatusOr<std::string> table = ReadFile((fs::path(plan->out) / "comparison.txt").string());
    if (plan->compare_hs.empty() ||
        (table.ok() && fs::exists(fs::path(plan->out) / "comparison.json"))) {
      if (!plan->compare_hs.empty()) std::printf("\n%s\n", table->c_str());
      std::printf("train: done (pass a larger --steps to train on)\n");
      return absl::OkStatus();
    }
  }
  absl::StatusOr<RunFiles> files = WriteRunFiles(*plan);
  if (!files.ok()) return files.status();
  if (!state->finished) {
    absl::Status s = SuperviseTraining(*plan, *files, state->resumed);
    if (!s.ok()) return s;
    if (g_interrupted) {
      if (!plan->compare_hs.empty()) {
        std::printf("train: interrupted; the comparison did not run (rerun the command for it)\n");
      }
      return absl::OkStatus();
    }
  }
  if (plan->compare_hs.empty()) return absl::OkStatus();
  // The comparison, on evaluation seeds (disjoint from demo and training
  // seeds): each fixed h and the trained head, same episodes per seed.
  EvalOptions eo;
  eo.episodes = plan->comparison_episodes;
  eo.seeds = std::max(1, absl::GetFlag(FLAGS_seeds));
  eo.seed = absl::GetFlag(FLAGS_seed);
  eo.threads = std::max(1, absl::GetFlag(FLAGS_threads));
  return RunComparison(plan->loaded, plan->out, plan->compare_hs, eo);
}

}  // namespace

const Command kTrainCommand = {
    "train",
    "DEHP training with a dehp-learner and dehp-actor processes on this machine",
    R"(dehp train: two-process DEHP training on this machine (one learner, N actors, loopback).

usage: dehp train --task=NAME|FILE --policy=policy.ckpt --config=train.textproto --out=DIR
                  [--noise=S] [--actors=N] [--mode=sync|async] [--steps=ITERATIONS]

  --task, --noise   the task (name or TaskConfig .textproto) and action noise
  --policy=FILE     frozen base policy from `dehp pretrain`
  --config=FILE     TrainConfig textproto (head, critic, PPO, envs, iterations, ...)
  --steps=N         override the config's iterations
  --out=DIR         task.textproto, train.textproto, logs/, run/ (checkpoints, metrics.jsonl,
                    head.ckpt, eval.jsonl, head_best.ckpt), comparison.txt/json
  --eval_threads=T  threads of the live evaluation (default 1)
  --learner_threads=T  the learner's PPO threads (default 1; in sync mode the actors wait
                    while it learns, so T = cores is free time; a run's numbers depend on T)
  --actors=N        actor processes (default 1);  --actor_threads=T threads each (default 1)
  --fresh           if every checkpoint in DIR/run/ is unreadable, move them aside and start
                    over (without it the learner refuses, keeping head.ckpt and metrics)
  --mode=sync|async learner mode (async: --max_policy_lag=K, default 2)
  --compare_hs=LIST fixed horizons for the final table (default 1,2,4,8; '' = none)
  --episodes=N --seeds=S  evaluation size of each table row (default 100 x 3)
  --threads=T       evaluation threads (default 2)
  --learner_bin, --actor_bin  executables (default: found next to dehp or in the build tree)

The learner listens on 127.0.0.1 only. A crashed actor is restarted; a crashed learner is
restarted and resumes from its newest checkpoint (actors reconnect). Each restart waits 1 s,
doubling with every crash of that process in the last --restart_window_s (default 600) up to
30 s; more than --max_restarts (default 5) crashes of one process inside the window end the run. Progress comes from the
learner's GetStatus; `dehp status --learner=127.0.0.1:$(cat DIR/run/learner.port)` shows the
whole status from another terminal. Ctrl-C drains the learner (final checkpoint) and stops the
actors; the same command again resumes. When training ends, every fixed h of --compare_hs and
the trained head are evaluated on held-out seeds and printed as a table.

Live evaluation: every eval_every iterations of the config (default 10; < 0: never) this
process evaluates the newest head (sampled, eval_episodes episodes, default 100, on evaluation
seed `seed` of the config, disjoint from training seeds) beside the training, and at the end the
final head. Each result is a row of run/eval.jsonl, goes to the learner (`dehp status` shows the
newest and the best, metrics.jsonl rows carry them as "eval" and "best_eval"), and the best head
so far is kept as run/head_best.ckpt (`dehp eval --head=DIR/run/head_best.ckpt`). A resumed run
keeps its best so far.
)",
    Run,
};

}  // namespace dehp::cli

// dehp train: two-process (or 1 + N process) DEHP training on this machine.
// Starts one dehp-learner and --actors dehp-actor processes on loopback,
// supervises them (a crashed actor or learner is restarted; the learner
// resumes from its newest checkpoint), shows progress from GetStatus, stops
// cleanly on Ctrl-C (the learner drains and checkpoints; rerunning the same
// command resumes), and ends with a table of the best fixed horizons against
// the trained head on held-out evaluation seeds.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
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
#include "tools/dehp/restart_policy.h"
#include "tools/dehp/supervisor.h"
#include "tools/dehp/task_flags.h"
#include "tools/dehp/train_comparison.h"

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

RestartPolicy MakeRestartPolicy() {
  return RestartPolicy(absl::GetFlag(FLAGS_max_restarts),
                       absl::Seconds(absl::GetFlag(FLAGS_restart_window_s)), absl::Seconds(1),
                       absl::Seconds(30));
}

std::string Thousands(int64_t n) {
  if (n >= 10'000'000) return absl::StrFormat("%.1fM", n / 1e6);
  if (n >= 10'000) return absl::StrFormat("%.0fk", n / 1e3);
  return absl::StrCat(n);
}

absl::Status Run(const std::vector<std::string>&) {
  const std::string out = absl::GetFlag(FLAGS_out);
  const std::string policy_path = absl::GetFlag(FLAGS_policy);
  if (out.empty() || policy_path.empty()) {
    return absl::InvalidArgumentError("--policy=FILE and --out=DIR are required");
  }
  const int n_actors = absl::GetFlag(FLAGS_actors);
  if (n_actors < 1 || n_actors > 64) return absl::InvalidArgumentError("--actors must be 1..64");
  std::vector<int> compare_hs;
  for (absl::string_view s :
       absl::StrSplit(absl::GetFlag(FLAGS_compare_hs), ',', absl::SkipWhitespace())) {
    int h = 0;
    if (!absl::SimpleAtoi(s, &h) || h < 1) {
      return absl::InvalidArgumentError(absl::StrCat("--compare_hs: '", s, "' is not an h >= 1"));
    }
    compare_hs.push_back(h);
  }
  // Everything that can be checked here is checked before a process starts.
  absl::StatusOr<v1::TaskConfig> task_config = TaskConfigFromFlags();
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded = actor::LoadTaskAndPolicy(*task_config, policy_path);
  if (!loaded.ok()) return loaded.status();
  const actor::TaskSpec& spec = loaded->task->spec();
  for (int h : compare_hs) {
    if (h > spec.horizon) {
      return absl::InvalidArgumentError(
          absl::StrCat("--compare_hs: h = ", h, " exceeds the policy's H = ", spec.horizon));
    }
  }
  TrainConfigOverrides overrides;
  overrides.mode = absl::GetFlag(FLAGS_mode);
  overrides.max_policy_lag = absl::GetFlag(FLAGS_max_policy_lag);
  absl::StatusOr<v1::TrainConfig> loaded_config =
      LoadTrainConfig(absl::GetFlag(FLAGS_config), overrides);
  if (!loaded_config.ok()) return loaded_config.status();
  v1::TrainConfig tc = *loaded_config;
  const bool async = IsAsync(tc);
  absl::StatusOr<int> steps = StepsFlag();
  if (!steps.ok()) return steps.status();
  const absl::StatusOr<int> episodes = EpisodesFlag(100);  // for the comparison
  if (!episodes.ok()) return episodes.status();
  if (*steps > 0) tc.set_iterations(*steps);
  absl::StatusOr<std::string> learner_bin =
      FindBinary(absl::GetFlag(FLAGS_learner_bin), "dehp-learner", "learner");
  if (!learner_bin.ok()) return learner_bin.status();
  absl::StatusOr<std::string> actor_bin =
      FindBinary(absl::GetFlag(FLAGS_actor_bin), "dehp-actor", "actor");
  if (!actor_bin.ok()) return actor_bin.status();

  bool finished_before = false;  // the run directory's newest checkpoint ends the run
  bool resumed = false;          // the run directory holds a readable checkpoint
  // A run directory that holds checkpoints is resumed: refuse here, before
  // anything is written, if they belong to another base policy or task, or
  // if none is readable (unless --fresh).
  {
    const service::CheckpointDir dir((fs::path(out) / "run").string(), 1);
    std::string from;
    absl::StatusOr<v1::LearnerCheckpoint> c = dir.Newest(&from);
    if (c.ok() && (c->base_policy_crc32c() != loaded->policy_crc32c || c->task() != spec.name)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "'", out, "' holds a run of another base policy or task (", from, "), not of '",
          policy_path, "': pass another --out, or the policy that run was trained on"));
    }
    if (absl::IsDataLoss(c.status()) && !absl::GetFlag(FLAGS_fresh)) {
      return absl::DataLossError(
          absl::StrCat("every checkpoint in '", dir.dir(),
                       "' is unreadable; pass --fresh to move them aside and start over"));
    }
    resumed = c.ok();
    finished_before = c.ok() && c->iteration() >= tc.iterations();
    if (finished_before) {
      std::printf("train: %s already holds a finished run (iteration %lld of %d)\n", out.c_str(),
                  static_cast<long long>(c->iteration()), tc.iterations());
      absl::StatusOr<std::string> table = ReadFile((fs::path(out) / "comparison.txt").string());
      if (compare_hs.empty() || (table.ok() && fs::exists(fs::path(out) / "comparison.json"))) {
        if (!compare_hs.empty()) std::printf("\n%s\n", table->c_str());
        std::printf("train: done (pass a larger --steps to train on)\n");
        return absl::OkStatus();
      }
    }
  }
  std::error_code ec;
  fs::create_directories(fs::path(out) / "logs", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat("cannot create '", out, "/logs'"));
  // The run's task (with --noise applied) and config, as the processes read
  // them; a rerun with the same flags writes the same files and resumes.
  std::string text;
  google::protobuf::TextFormat::PrintToString(*task_config, &text);
  const std::string task_file = (fs::path(out) / "task.textproto").string();
  absl::Status s = WriteFileAtomic(task_file, text);
  if (!s.ok()) return s;
  google::protobuf::TextFormat::PrintToString(tc, &text);
  const std::string config_file = (fs::path(out) / "train.textproto").string();
  s = WriteFileAtomic(config_file, text);
  if (!s.ok()) return s;
  const fs::path port_file = fs::path(out) / "run" / "learner.port";

  // Training, unless a finished run only lacks its comparison.
  if (!finished_before) {
    Child learner;
    learner.name = "dehp-learner";
    learner.log = (fs::path(out) / "logs" / "learner.log").string();
    learner.argv = {*learner_bin, "--host=127.0.0.1", "--port=0",
                    absl::StrCat("--policy=", policy_path), absl::StrCat("--task=", task_file),
                    absl::StrCat("--config=", config_file),
                    absl::StrCat("--out=", (fs::path(out) / "run").string()),
                    // The mode and lag travel in the config file.
                    absl::StrCat("--actors=", async ? 0 : n_actors),
                    absl::StrCat("--learner_threads=", absl::GetFlag(FLAGS_learner_threads))};
    if (absl::GetFlag(FLAGS_fresh)) learner.argv.push_back("--fresh");
    learner.crashes = MakeRestartPolicy();
    std::vector<Child> actors(n_actors);
    for (Child& a : actors) a.crashes = MakeRestartPolicy();

    struct sigaction sa = {};
    sa.sa_handler = OnInterrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);

    std::printf(
        "train: %s, noise %g, %s mode, 1 learner + %d actor(s) x %d thread(s), "
        "%d iterations of %d envs x %d steps\n  logs: %s/logs/, checkpoints: %s/run/\n",
        spec.name.c_str(), task_config->action_noise(), ModeName(tc.mode()), n_actors,
        absl::GetFlag(FLAGS_actor_threads), tc.iterations(), tc.envs(), tc.steps_per_env(),
        out.c_str(), out.c_str());
    std::fflush(stdout);

    std::string address;
    auto start_learner = [&]() -> absl::Status {
      fs::remove(port_file, ec);
      absl::Status st = Spawn(&learner);
      if (!st.ok()) return st;
      const absl::Time end = absl::Now() + absl::Seconds(120);
      int status = 0;
      while (absl::Now() < end && !g_interrupted) {
        absl::StatusOr<std::string> port = ReadFile(port_file.string());
        if (port.ok() && !absl::StripAsciiWhitespace(*port).empty()) {
          const std::string p(absl::StripAsciiWhitespace(*port));
          address = absl::StrCat("127.0.0.1:", p);
          // A restarted learner takes the same port, so the actors just
          // reconnect.
          learner.argv[2] = absl::StrCat("--port=", p);
          return absl::OkStatus();
        }
        if (Exited(&learner, &status)) {
          return absl::FailedPreconditionError(absl::StrCat(
              "dehp-learner stopped at start-up (", Describe(status), "); see ", learner.log));
        }
        absl::SleepFor(absl::Milliseconds(100));
      }
      return absl::DeadlineExceededError(
          absl::StrCat("dehp-learner did not start listening; see ", learner.log));
    };
    s = start_learner();
    if (!s.ok()) {
      Stop(&learner, SIGTERM, absl::Seconds(10));
      return s;
    }
    for (int i = 0; i < n_actors; ++i) {
      Child& a = actors[i];
      a.name = absl::StrCat("actor-", i);
      a.log = (fs::path(out) / "logs" / absl::StrCat(a.name, ".log")).string();
      a.argv = {*actor_bin,
                absl::StrCat("--learner=", address),
                absl::StrCat("--policy=", policy_path),
                absl::StrCat("--task=", task_file),
                absl::StrCat("--actor_id=", a.name),
                absl::StrCat("--threads=", std::max(1, absl::GetFlag(FLAGS_actor_threads))),
                "--give_up_seconds=120"};
      s = Spawn(&a);
      if (!s.ok()) return s;
    }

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
      lo.run_dir = (fs::path(out) / "run").string();
      lo.eval_every = tc.eval_every();
      lo.episodes = tc.eval_episodes();
      lo.seed = tc.seed();
      lo.threads = std::max(1, absl::GetFlag(FLAGS_eval_threads));
      lo.head_config = tc.head();
      lo.base_policy_crc32c = loaded->policy_crc32c;
      evaluator = std::make_unique<LiveEvaluator>(*loaded->task, *loaded->policy, stub.get(), lo);
      s = evaluator->Start(resumed);
      if (!s.ok()) {
        evaluator.reset();
        std::printf("train: warning: no live evaluation: %s\n", std::string(s.message()).c_str());
      }
    }
    const bool tty = isatty(fileno(stdout));
    absl::Time last_print = absl::InfinitePast();
    const absl::Time start = absl::Now();
    std::string failure;
    bool done = false;
    while (!g_interrupted) {
      int status = 0;
      if (Exited(&learner, &status)) {
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
          done = true;
          break;
        }
        const RestartPolicy::Decision d = learner.crashes.OnCrash(absl::Now());
        if (d.give_up) {
          failure = absl::StrCat("dehp-learner crashed ", d.recent, " times within ",
                                 absl::GetFlag(FLAGS_restart_window_s),
                                 " s (last: ", Describe(status), "); see ", learner.log);
          break;
        }
        ++learner.restarts;
        std::printf("%strain: dehp-learner stopped (%s); restarting it from its checkpoint in %s\n",
                    tty ? "\n" : "", Describe(status).c_str(),
                    absl::FormatDuration(d.delay).c_str());
        std::fflush(stdout);
        absl::SleepFor(d.delay);  // the actors wait for it anyway
        s = start_learner();
        if (!s.ok()) {
          failure = std::string(s.message());
          break;
        }
      }
      for (Child& a : actors) {
        if (a.pid <= 0 && absl::Now() >= a.restart_at) {  // a backed-off restart is due
          a.restart_at = absl::InfiniteFuture();
          ++a.restarts;
          s = Spawn(&a);
          if (!s.ok()) return s;
          continue;
        }
        if (!Exited(&a, &status)) continue;
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) continue;  // training done
        const RestartPolicy::Decision d = a.crashes.OnCrash(absl::Now());
        if (d.give_up) {
          failure = absl::StrCat(a.name, " crashed ", d.recent, " times within ",
                                 absl::GetFlag(FLAGS_restart_window_s),
                                 " s (last: ", Describe(status), "); see ", a.log);
          break;
        }
        std::printf("%strain: %s stopped (%s); restarting it in %s\n", tty ? "\n" : "",
                    a.name.c_str(), Describe(status).c_str(),
                    absl::FormatDuration(d.delay).c_str());
        std::fflush(stdout);
        a.restart_at = absl::Now() + d.delay;
      }
      if (!failure.empty()) break;
      if (absl::Now() - last_print >= (tty ? absl::Seconds(1) : absl::Seconds(15))) {
        absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(2));
        if (st.ok()) {
          int alive = 0;
          for (const v1::ActorStatus& a : st->actors()) alive += a.alive();
          const double secs = absl::ToDoubleSeconds(absl::Now() - start);
          std::string line = absl::StrFormat(
              "train: iteration %lld/%d  env steps %s  success %.1f%%  stages %.2f  mean h %.2f  "
              "v_loss %.3f  actors %d/%d  %.0fs",
              static_cast<long long>(st->iteration()), st->target_iterations(),
              Thousands(st->env_steps()), 100 * st->rolling_success(), st->rolling_stage_success(),
              st->mean_h(), st->value_loss(), alive, n_actors, secs);
          if (evaluator != nullptr) {
            const std::string e = evaluator->Summary();
            if (!e.empty()) absl::StrAppend(&line, "  ", e);
          }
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
    if (!done) {
      // Ctrl-C, SIGTERM or a failure: the learner drains (finishes the
      // iteration it is learning, checkpoints) before the actors go.
      std::printf("train: %s; stopping the learner (it checkpoints) and the actors\n",
                  failure.empty() ? "interrupted" : failure.c_str());
      std::fflush(stdout);
      if (evaluator != nullptr) evaluator->Stop();  // after an evaluation in progress
      Stop(&learner, SIGTERM, absl::Seconds(60));
      for (Child& a : actors) Stop(&a, SIGTERM, absl::Seconds(5));
      if (!failure.empty()) return absl::InternalError(failure);
      std::printf("train: stopped; run the same command again to resume from %s/run/\n",
                  out.c_str());
      return absl::OkStatus();
    }
    for (Child& a : actors) Stop(&a, 0, absl::Seconds(30));  // they exit on "training done"
    for (Child& a : actors) Stop(&a, SIGTERM, absl::Seconds(5));
    if (evaluator != nullptr) {
      std::printf("train: evaluating the final head (%d episodes)\n", tc.eval_episodes());
      std::fflush(stdout);
      evaluator->Finish();
      std::printf(
          "train: %s; every evaluation in %s/run/eval.jsonl, the best head in "
          "%s/run/head_best.ckpt\n",
          evaluator->Summary().c_str(), out.c_str(), out.c_str());
    }
    std::printf("train: training done in %.0f s (learner restarts: %d, actor restarts: %d)\n",
                absl::ToDoubleSeconds(absl::Now() - start), learner.restarts, [&] {
                  int n = 0;
                  for (const Child& a : actors) n += a.restarts;
                  return n;
                }());
    std::fflush(stdout);
  }
  if (compare_hs.empty()) return absl::OkStatus();

  // The comparison, on evaluation seeds (disjoint from demo and training
  // seeds): each fixed h and the trained head, same episodes per seed.
  EvalOptions eo;
  eo.episodes = *episodes;
  eo.seeds = std::max(1, absl::GetFlag(FLAGS_seeds));
  eo.seed = absl::GetFlag(FLAGS_seed);
  eo.threads = std::max(1, absl::GetFlag(FLAGS_threads));
  return RunComparison(*loaded, out, compare_hs, eo);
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

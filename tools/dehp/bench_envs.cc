// dehp bench envs: env steps/s of each task through the batched runner
// against a raw mj_step loop on the same model in the same run, and the
// runner's 1 -> 2 thread scaling.
#include <cstdio>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "actor/batched_envs.h"
#include "actor/mujoco_util.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/thread_pool.h"
#include "tools/dehp/bench_record.h"
#include "tools/dehp/flags.h"

ABSL_FLAG(std::string, tasks, "point_insert,multi_insertion,bimanual_insertion",
          "bench envs: tasks to measure (names or TaskConfig .textproto files)");

namespace dehp::cli {
namespace {

// Raw physics: one mjData, the task's first episode state, substeps mj_step
// calls per control step with the servo targets held. Returns control steps/s.
double RawControlStepsPerSecond(const actor::Task& task, double seconds) {
  auto env = task.NewEnv();
  Rng rng(7, 0);
  env->Reset(&rng);
  const mjModel* m = task.model();
  actor::MjDataPtr d(mj_makeData(m));
  mj_copyData(d.get(), m, env->data());
  const int sub = task.spec().substeps;
  int64_t steps = 0;
  const absl::Time start = absl::Now();
  absl::Duration elapsed;
  do {
    for (int k = 0; k < 50; ++k) {
      for (int s = 0; s < sub; ++s) mj_step(m, d.get());
    }
    steps += 50;
    elapsed = absl::Now() - start;
  } while (elapsed < absl::Seconds(seconds));
  return steps / absl::ToDoubleSeconds(elapsed);
}

// The task's own control step (controller + physics) on one TaskEnv with
// zero actions, without the runner: isolates the runner's overhead.
double DirectControlStepsPerSecond(const actor::Task& task, double seconds) {
  auto env = task.NewEnv();
  Rng rng(7, 0);
  env->Reset(&rng);
  std::vector<float> zeros(task.spec().action_dim, 0.0f);
  int64_t steps = 0;
  const absl::Time start = absl::Now();
  absl::Duration elapsed;
  do {
    for (int k = 0; k < 50; ++k) env->Control(zeros.data());
    steps += 50;
    elapsed = absl::Now() - start;
  } while (elapsed < absl::Seconds(seconds));
  return steps / absl::ToDoubleSeconds(elapsed);
}

// The batched runner with B envs per thread holding still (zero actions:
// the same physics as the raw loop) or driven by the expert. Returns env
// control steps/s over all envs.
double RunnerStepsPerSecond(const actor::Task& task, int threads, int envs_per_thread, bool expert,
                            double seconds) {
  ThreadPool pool(threads);
  actor::BatchedEnvs envs(&task, threads * envs_per_thread, 3, 0.0, &pool);
  envs.ResetAll();
  std::vector<std::unique_ptr<actor::Expert>> experts;
  for (int i = 0; i < envs.size(); ++i) {
    experts.push_back(task.NewExpert());
    experts.back()->Reset(envs.env(i).task_env(), envs.rng(i));
  }
  const int ad = task.spec().action_dim;
  std::vector<float> zeros(static_cast<size_t>(ad) * 64, 0.0f), act(ad);
  const int64_t before = envs.total_steps();
  const absl::Time start = absl::Now();
  absl::Duration elapsed;
  do {
    for (int k = 0; k < 20; ++k) {
      for (int i : envs.NeedsChunk()) {
        if (expert) {
          experts[i]->Act(envs.env(i).task_env(), act.data());
          envs.Enqueue(i, act.data(), 1);
        } else {
          envs.Enqueue(i, zeros.data(), 64);
        }
      }
      envs.Step();
      for (int i = 0; i < envs.size(); ++i) {
        if (envs.result(i).done()) experts[i]->Reset(envs.env(i).task_env(), envs.rng(i));
      }
    }
    elapsed = absl::Now() - start;
  } while (elapsed < absl::Seconds(seconds));
  return (envs.total_steps() - before) / absl::ToDoubleSeconds(elapsed);
}

}  // namespace

absl::Status RunEnvBench() {
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 2.0;
  const int per_thread = absl::GetFlag(FLAGS_envs) > 0 ? absl::GetFlag(FLAGS_envs) : 8;
  std::printf("bench envs: %d envs per thread, %.1f s per measurement\n\n", per_thread, seconds);
  std::printf("%-18s %11s %11s %11s %8s %8s %11s %8s %11s %8s\n", "task", "raw ctl/s", "direct",
              "runner 1T", "of raw", "of dir", "runner 2T", "scaling", "expert 1T", "us/ctl");
  for (absl::string_view name :
       absl::StrSplit(absl::GetFlag(FLAGS_tasks), ',', absl::SkipEmpty())) {
    absl::StatusOr<v1::TaskConfig> config = actor::ParseTaskArgument(std::string(name));
    if (!config.ok()) return config.status();
    absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(*config);
    if (!task.ok()) {
      std::printf("%-18s skipped: %s\n", std::string(name).c_str(),
                  std::string(task.status().message()).c_str());
      continue;
    }
    const double raw = RawControlStepsPerSecond(**task, seconds);
    const double direct = DirectControlStepsPerSecond(**task, seconds);
    const double one = RunnerStepsPerSecond(**task, 1, per_thread, false, seconds);
    const double two = RunnerStepsPerSecond(**task, 2, per_thread, false, seconds);
    const double exp1 = RunnerStepsPerSecond(**task, 1, per_thread, true, seconds);
    const std::string key = absl::StrCat("envs/", name);
    BenchRecord::Get().Add(key + "/raw_ctl_per_s", raw, "control steps/s");
    BenchRecord::Get().Add(key + "/direct_ctl_per_s", direct, "control steps/s");
    BenchRecord::Get().Add(key + "/runner_1t_ctl_per_s", one, "control steps/s");
    BenchRecord::Get().Add(key + "/runner_2t_ctl_per_s", two, "control steps/s");
    BenchRecord::Get().Add(key + "/expert_1t_ctl_per_s", exp1, "control steps/s");
    std::printf("%-18s %11.0f %11.0f %11.0f %7.1f%% %7.1f%% %11.0f %7.2fx %11.0f %8.1f\n",
                std::string(name).c_str(), raw, direct, one, 100.0 * one / raw,
                100.0 * one / direct, two, two / one, exp1, 1e6 / exp1);
    std::fflush(stdout);
  }
  std::printf(
      "\nraw: mj_step x substeps per control step on one mjData, servo targets held (for\n"
      "multi_insertion this omits the operational-space controller it runs every substep);\n"
      "direct: the task's Control() on one env, zero actions (controller + physics, no runner);\n"
      "runner: BatchedEnvs (queues, noise, obs, time limit), zero actions, per-thread envs;\n"
      "expert 1T: the runner driven by the scripted expert (contacts, insertion), 1 thread;\n"
      "us/ctl: its cost per control step.\n");
  return absl::OkStatus();
}

}  // namespace dehp::cli

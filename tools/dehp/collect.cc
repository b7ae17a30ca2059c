// dehp collect: run a task's scripted expert in parallel and write the
// episodes as an HDF5 dataset in robomimic's layout.
#include <atomic>
#include <cstdio>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/env.h"
#include "actor/task.h"
#include "common/dataset/demo_file.h"
#include "common/thread_pool.h"
#include "google/protobuf/text_format.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/progress.h"
#include "tools/dehp/task_flags.h"

namespace dehp::cli {
namespace {

// Runs episode `index` to its end. The recorded action is the expert's
// intended (noise-free) one; execution adds the task's action noise, so noisy
// collection shows the expert recovering from perturbations (DART-style).
Demo RunEpisode(const actor::Task& task, uint64_t base_seed, int64_t index) {
  actor::Env env(&task, task.config().action_noise());
  auto expert = task.NewExpert();
  const actor::TaskSpec& spec = task.spec();
  Rng rng(base_seed, static_cast<uint64_t>(index));
  Demo demo;
  demo.seed = static_cast<uint64_t>(index);
  std::vector<float> obs(spec.obs_dim), act(spec.action_dim);
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  for (;;) {
    expert->Act(env.task_env(), act.data());
    demo.obs.insert(demo.obs.end(), obs.begin(), obs.end());
    demo.actions.insert(demo.actions.end(), act.begin(), act.end());
    const actor::StepResult r = env.Step(act.data(), &rng, obs.data());
    demo.rewards.push_back(r.reward);
    demo.dones.push_back(r.done() ? 1 : 0);
    ++demo.length;
    if (r.done()) {
      demo.success = r.success;
      return demo;
    }
  }
}

absl::Status Run(const std::vector<std::string>&) {
  absl::StatusOr<v1::TaskConfig> config = TaskConfigFromFlags();
  if (!config.ok()) return config.status();
  absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(*config);
  if (!task.ok()) return task.status();
  const actor::TaskSpec& spec = (*task)->spec();
  absl::StatusOr<int> episodes_flag = EpisodesFlag(100);
  if (!episodes_flag.ok()) return episodes_flag.status();
  const int episodes = *episodes_flag;
  const std::string out = absl::GetFlag(FLAGS_out).empty() ? "demos.h5" : absl::GetFlag(FLAGS_out);
  const uint64_t seed = absl::GetFlag(FLAGS_seed);
  const int threads = std::max(1, absl::GetFlag(FLAGS_threads));
  const bool keep_failed = absl::GetFlag(FLAGS_keep_failed);

  std::string config_text;
  google::protobuf::TextFormat::PrintToString(*config, &config_text);
  std::map<std::string, std::string> attrs = {
      {"task", spec.name},
      {"env_args", config_text},
      {"seed", absl::StrCat(seed)},
      {"action_noise", absl::StrCat(config->action_noise())},
      {"controller", absl::StrFormat("%d substeps per control step, control dt %g s", spec.substeps,
                                     spec.control_dt)},
      {"horizon", absl::StrCat(spec.horizon)},
      {"actions", "normalised to [-1, 1]; expert's noise-free action"},
      {"kept", keep_failed ? "all episodes" : "successful episodes only"},
  };
  auto writer =
      DemoWriter::Create(out, spec.obs_dim, spec.action_dim, attrs, absl::GetFlag(FLAGS_force));
  if (!writer.ok()) return writer.status();

  const uint64_t base = DomainSeed(seed, SeedDomain::kDemo);
  ThreadPool pool(threads);
  Progress progress(absl::StrCat("collect ", spec.name), episodes);
  // Blocks of episodes run in parallel and are written in index order, so the
  // file does not depend on the thread count.
  const int block = 8 * threads;
  int64_t succeeded = 0, steps = 0;
  std::vector<Demo> demos;
  for (int start = 0; start < episodes; start += block) {
    const int n = std::min(block, episodes - start);
    demos.assign(n, Demo());
    pool.ParallelFor(n, [&](int i, int) { demos[i] = RunEpisode(**task, base, start + i); });
    for (const Demo& d : demos) {
      succeeded += d.success;
      steps += d.length;
      if (d.success || keep_failed) {
        absl::Status s = (*writer)->Append(d);
        if (!s.ok()) return s;
      }
    }
    progress.Update(start + n, absl::StrFormat("success %.1f%%", 100.0 * succeeded / (start + n)));
  }
  absl::Status s = (*writer)->Finish();
  if (!s.ok()) return s;
  progress.Finish(
      absl::StrFormat("%lld/%d successful", static_cast<long long>(succeeded), episodes));
  std::printf("wrote %s: %d demos, %lld steps; %lld unsuccessful episodes %s; action noise %g\n",
              out.c_str(), (*writer)->num_demos(), static_cast<long long>(steps),
              static_cast<long long>(episodes - succeeded), keep_failed ? "kept" : "discarded",
              config->action_noise());
  return absl::OkStatus();
}

}  // namespace

const Command kCollectCommand = {
    "collect",
    "run a task's scripted expert and write demonstrations (HDF5)",
    R"(dehp collect: run the scripted expert of a task in parallel and write the episodes
to an HDF5 file in robomimic's layout (data/demo_<i>/{obs,actions,rewards,dones}).

usage: dehp collect --task=point_insert --episodes=1000 --out=demos.h5 [flags]

  --task=NAME|FILE   task name (point_insert, multi_insertion, ...) or TaskConfig .textproto
  --episodes=N       episodes to run (default 100)
  --noise=SIGMA      action noise std added at execution (default: the task config's, 0)
  --out=FILE         output file (default demos.h5); never overwritten without --force
  --force            overwrite an existing output file
  --keep_failed      also write episodes in which the expert failed (default: discard)
  --seed=S           seed (default 1); demo episodes draw from a domain disjoint from
                     training and evaluation seeds
  --threads=T        worker threads (default 2)

The file appears only when the run completes (it is written as FILE.partial-<pid> and
renamed); recorded actions are the expert's noise-free ones.
)",
    Run,
};

}  // namespace dehp::cli

// dehp collect: run a task's scripted expert in parallel and write the
// episodes as an HDF5 dataset in robomimic's layout.
#include <atomic>
#include <cstdio>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/env.h"
#include "actor/mujoco_util.h"
#include "actor/task.h"
#include "common/dataset/demo_file.h"
#include "common/metrics_file.h"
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
  const mjModel* m = task.model();
  std::vector<double> state(actor::SimStateSize(m));
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  for (;;) {
    expert->Act(env.task_env(), act.data());
    demo.obs.insert(demo.obs.end(), obs.begin(), obs.end());
    actor::GetSimState(m, env.task_env().data(), state.data());
    demo.states.insert(demo.states.end(), state.begin(), state.end());
    demo.actions.insert(demo.actions.end(), act.begin(), act.end());
    const actor::StepResult r = env.Step(act.data(), &rng, obs.data());
    demo.rewards.push_back(r.reward);
    demo.dones.push_back(r.done() ? 1 : 0);
    ++demo.length;
    if (r.done()) {
      demo.final_obs = obs;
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

  DemoLayout layout;
  layout.obs_dim = spec.obs_dim;
  layout.action_dim = spec.action_dim;
  for (const auto& [name, size] : spec.obs_keys) layout.obs_keys.push_back({name, size});
  layout.state_dim = actor::SimStateSize((*task)->model());
  std::string config_text;
  google::protobuf::TextFormat::PrintToString(*config, &config_text);
  std::string keys_json;
  for (const auto& [name, size] : spec.obs_keys) {
    absl::StrAppend(&keys_json, keys_json.empty() ? "" : ", ", JsonString(name));
  }
  // robomimic's env metadata; "type" names this project's MuJoCo tasks,
  // which robomimic cannot build itself (dehp replay can).
  const std::string env_args = absl::StrCat(
      "{\"env_name\": ", JsonString(spec.name), ", \"type\": \"dehp\", \"env_kwargs\": {",
      "\"task_config\": ", JsonString(config_text),
      ", \"action_noise\": ", JsonNumber(config->action_noise(), 6),
      ", \"control_dt\": ", JsonNumber(spec.control_dt, 6), ", \"substeps\": ", spec.substeps,
      ", \"horizon\": ", spec.horizon, ", \"obs_keys\": [", keys_json, "]}}");
  layout.attrs = {
      {"task", spec.name},
      {"env_args", env_args},
      {"task_config", config_text},
      {"state_layout", "time, qpos, qvel, act, mocap_pos, mocap_quat (float64)"},
      {"actions", "normalised to [-1, 1]; expert's noise-free action"},
      {"kept", keep_failed ? "all episodes" : "successful episodes only"},
  };
  layout.int_attrs = {
      {"seed", static_cast<int64_t>(seed)}, {"horizon", spec.horizon}, {"substeps", spec.substeps}};
  layout.float_attrs = {{"action_noise", config->action_noise()}, {"control_dt", spec.control_dt}};
  auto writer = DemoWriter::Create(out, layout, absl::GetFlag(FLAGS_force));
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
to an HDF5 file in robomimic's layout: data/demo_<i>/obs/<key> and next_obs/<key>
(named observation keys), actions, rewards, dones and states (the MuJoCo state, which
`dehp replay` renders); data's env_args as JSON; mask/train and mask/valid (every 10th
demo is a validation demo).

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

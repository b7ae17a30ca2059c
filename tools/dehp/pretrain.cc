// dehp pretrain: behaviour-cloning pretraining of the diffusion base policy on
// a demonstration dataset (HDF5, robomimic layout).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/dataset/demo_file.h"
#include "common/diffusion/diffusion_trainer.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/nn/gemm.h"
#include "common/text_config.h"
#include "google/protobuf/text_format.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/progress.h"
#include "tools/dehp/task_flags.h"

namespace dehp::cli {
namespace {

using nn::MatrixF;

// Training pairs: the observation at step t and the H actions from t on. A
// chunk never crosses into another demo; near a demo's end it is completed by
// repeating the demo's last action (the episode has ended by then, so those
// actions are never executed) so that the final approach is trained too.
struct Chunks {
  MatrixF obs;     // (N, obs_dim)
  MatrixF chunks;  // (N, H * action_dim)
};

Chunks MakeChunks(const DemoSet& set, int horizon) {
  const int od = set.obs_dim, ad = set.action_dim;
  Chunks c;
  const auto n = static_cast<Eigen::Index>(set.total_samples());
  c.obs.resize(n, od);
  c.chunks.resize(n, horizon * ad);
  Eigen::Index row = 0;
  for (const Demo& d : set.demos) {
    for (int t = 0; t < d.length; ++t, ++row) {
      for (int i = 0; i < od; ++i) c.obs(row, i) = d.obs[static_cast<size_t>(t) * od + i];
      for (int j = 0; j < horizon; ++j) {
        const int s = std::min(t + j, d.length - 1);
        for (int i = 0; i < ad; ++i) {
          c.chunks(row, j * ad + i) = d.actions[static_cast<size_t>(s) * ad + i];
        }
      }
    }
  }
  return c;
}

absl::Status Run(const std::vector<std::string>&) {
  const std::string demos_path = absl::GetFlag(FLAGS_demos);
  const std::string config_path = absl::GetFlag(FLAGS_config);
  const std::string out = absl::GetFlag(FLAGS_out);
  if (demos_path.empty() || config_path.empty() || out.empty()) {
    return absl::InvalidArgumentError(
        "--demos, --config and --out are required (see `dehp pretrain --help`)");
  }
  v1::PolicySpec spec;
  absl::Status s = LoadTextConfig(config_path, &spec);
  if (!s.ok()) return s;
  absl::StatusOr<v1::TaskConfig> task_config = TaskConfigFromFlags();
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(*task_config);
  if (!task.ok()) return task.status();
  const actor::TaskSpec& ts = (*task)->spec();
  // A config written before ChunkShape is read, and the policy written, with
  // its shape in `shape`.
  ResolveChunkShape(spec.mutable_model());
  // A config may leave its chunk shape, or any field of it, to the task: one
  // config then serves a task's variants (point_insert at H = 8 and H = 16).
  // The policy file records the shape in full; a field given must agree.
  v1::ChunkShape* shape = spec.mutable_model()->mutable_shape();
  if (shape->obs_dim() == 0) shape->set_obs_dim(ts.obs_dim);
  if (shape->action_dim() == 0) shape->set_action_dim(ts.action_dim);
  if (shape->horizon() == 0) shape->set_horizon(ts.horizon);
  s = CheckSameChunkShape(ChunkShapeOf(spec.model()), absl::StrCat(config_path, ": the model"), ts,
                          absl::StrCat("task ", ts.name));
  if (!s.ok()) return s;
  absl::StatusOr<int> steps = StepsFlag();
  if (!steps.ok()) return steps.status();
  if (*steps > 0) spec.mutable_pretrain()->set_total_steps(*steps);
  if (absl::GetFlag(FLAGS_batch) > 0)
    spec.mutable_pretrain()->set_batch_size(absl::GetFlag(FLAGS_batch));

  // The whole dataset is validated before any training.
  absl::StatusOr<DemoSet> set = ReadDemos(demos_path);
  if (!set.ok()) return set.status();
  if (set->obs_dim != ts.obs_dim || set->action_dim != ts.action_dim) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "dataset '%s' has obs/action widths %d/%d but task %s needs %d/%d", demos_path,
        set->obs_dim, set->action_dim, ts.name, ts.obs_dim, ts.action_dim));
  }
  if (!set->obs_keys.empty()) {
    // Named keys must be the task's, in its order (a file from elsewhere may
    // hold them in another order, which would scramble the observation).
    std::vector<std::pair<std::string, int>> keys;
    for (const ObsKey& k : set->obs_keys) keys.emplace_back(k.name, k.size);
    if (keys != ts.obs_keys) {
      auto list = [](const std::vector<std::pair<std::string, int>>& v) {
        std::string s;
        for (const auto& [n, w] : v) absl::StrAppend(&s, s.empty() ? "" : ", ", n, "(", w, ")");
        return s;
      };
      return absl::InvalidArgumentError(
          absl::StrCat("dataset '", demos_path, "' has observation keys ", list(keys), "; task ",
                       ts.name, " needs ", list(ts.obs_keys)));
    }
  }
  if (auto it = set->attrs.find("task"); it != set->attrs.end() && it->second != ts.name) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "dataset '%s' was collected on task %s, not %s", demos_path, it->second, ts.name));
  }
  // The task config the demos were collected on: dehp collect records it as
  // task_config; files of the older layout had it as env_args (today
  // env_args is robomimic's JSON).
  auto it = set->attrs.find("task_config");
  const char* attr = "task_config";
  if (it == set->attrs.end()) {
    it = set->attrs.find("env_args");
    attr = "env_args";
    if (it != set->attrs.end() && absl::StartsWith(it->second, "{")) it = set->attrs.end();
  }
  if (it != set->attrs.end()) {
    v1::TaskConfig collected;
    if (!google::protobuf::TextFormat::ParseFromString(it->second, &collected)) {
      return absl::InvalidArgumentError(
          absl::StrCat("dataset '", demos_path, "': its ", attr, " attribute is not a TaskConfig"));
    }
    absl::Status same =
        actor::CheckSameTask(collected, *task_config, absl::StrCat("dataset '", demos_path, "'"));
    if (!same.ok()) return same;
  }
  const Chunks data = MakeChunks(*set, ts.horizon);

  const uint64_t seed = absl::GetFlag(FLAGS_seed);
  const int threads = std::max(1, absl::GetFlag(FLAGS_threads));
  nn::SetBlasThreads(threads);

  std::unique_ptr<diffusion::DiffusionPolicy> policy;
  v1::PolicyCheckpoint resumed;
  const bool resume = absl::GetFlag(FLAGS_resume) && std::filesystem::exists(out);
  if (resume) {
    absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> loaded =
        diffusion::LoadPolicy(out, &resumed);
    if (!loaded.ok()) return loaded.status();
    if (!resumed.has_training()) {
      return absl::FailedPreconditionError(
          absl::StrCat("'", out, "' holds no training state to resume from"));
    }
    if (resumed.has_task_config()) {
      absl::Status same =
          actor::CheckSameTask(resumed.task_config(), *task_config, absl::StrCat("'", out, "'"));
      if (!same.ok()) return same;
    }
    policy = std::move(*loaded);
  } else {
    if (std::filesystem::exists(out) && !absl::GetFlag(FLAGS_force)) {
      return absl::AlreadyExistsError(absl::StrCat(
          "'", out, "' exists; pass --resume to continue it or --force to start over"));
    }
    absl::StatusOr<v1::NormStats> stats =
        diffusion::NormStatsFromData(data.obs, data.chunks, ts.action_dim);
    if (!stats.ok()) return stats.status();
    absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> made =
        diffusion::DiffusionPolicy::Create(spec.model(), spec.sampler(), *stats);
    if (!made.ok()) return made.status();
    policy = std::move(*made);
    Rng init_rng(seed, 2);
    policy->model().InitializeDefault(&init_rng);
  }
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionTrainer>> trainer =
      diffusion::DiffusionTrainer::Create(policy.get(), spec.pretrain());
  if (!trainer.ok()) return trainer.status();
  Rng batch_rng(seed, 3);
  if (resume) {
    s = (*trainer)->RestoreState(resumed.training(), out);
    if (!s.ok()) return s;
    const auto& rs = resumed.training().rng_state();
    if (rs.size() != 6) return absl::DataLossError(absl::StrCat("'", out, "': bad RNG state"));
    batch_rng.SetState({rs[0], rs[1], rs[2], rs[3], rs[4], rs[5]});
  }
  const v1::PretrainConfig& pc = (*trainer)->config();
  const int64_t every = std::max<int64_t>(1, pc.total_steps() / 10);
  std::printf(
      "pretrain: %s, %zu demos -> %lld chunks (H=%d), %lld-parameter DiffusionMLP, batch %d, "
      "%lld steps%s, %d BLAS threads\n",
      demos_path.c_str(), set->demos.size(), static_cast<long long>(data.obs.rows()), ts.horizon,
      static_cast<long long>(policy->model().num_parameters()), pc.batch_size(),
      static_cast<long long>(pc.total_steps()),
      resume ? absl::StrCat(" (resuming at ", (*trainer)->step(), ")").c_str() : "", threads);
  std::fflush(stdout);

  const std::string csv_path = out + ".loss.csv";
  if (resume) {
    // Rows written after the checkpoint we resume from would repeat: drop them.
    std::ifstream in(csv_path);
    std::string line, kept;
    while (std::getline(in, line)) {
      if (kept.empty() || std::atoll(line.c_str()) <= (*trainer)->step()) kept += line + "\n";
    }
    in.close();
    s = WriteFileAtomic(csv_path, kept);
    if (!s.ok()) return s;
  }
  std::ofstream csv(csv_path, resume ? std::ios::app : std::ios::trunc);
  if (!csv) return absl::PermissionDeniedError(absl::StrCat("cannot write '", csv_path, "'"));
  if (!resume) csv << "step,loss,lr,seconds\n";

  auto save = [&]() -> absl::Status {
    // The checkpoint's sampling weights are the EMA; the raw weights, Adam
    // moments and the batch RNG go into the training state for --resume.
    (*trainer)->PublishEma();
    v1::PolicyCheckpoint ckpt =
        diffusion::MakePolicyCheckpoint(*policy, (*trainer)->step(), ts.name);
    *ckpt.mutable_task_config() = actor::TaskIdentity(*task_config);
    (*trainer)->SaveState(ckpt.mutable_training());
    for (uint64_t w : batch_rng.State()) ckpt.mutable_training()->add_rng_state(w);
    return diffusion::SavePolicy(out, ckpt);
  };

  MatrixF obs_n, chunks_n;
  policy->obs_normalizer().Normalize(data.obs, &obs_n);
  policy->action_normalizer().NormalizeChunks(data.chunks, &chunks_n);
  MatrixF bo(pc.batch_size(), obs_n.cols()), bx(pc.batch_size(), chunks_n.cols());
  Progress progress("pretrain", pc.total_steps());
  double recent = 0.0, window = 0.0;
  int window_n = 0;
  const absl::Time start = absl::Now();
  const int64_t first = (*trainer)->step();
  progress.ResumeAt(first);
  const int stop_after = absl::GetFlag(FLAGS_stop_after);
  for (int64_t step = first; step < pc.total_steps(); ++step) {
    if (stop_after > 0 && step - first >= stop_after) {
      s = save();
      if (!s.ok()) return s;
      std::printf("pretrain: stopped after %d steps at step %lld; continue with --resume\n",
                  stop_after, static_cast<long long>(step));
      return absl::OkStatus();
    }
    for (int b = 0; b < pc.batch_size(); ++b) {
      const auto i = static_cast<Eigen::Index>(batch_rng.UniformInt(obs_n.rows()));
      bo.row(b) = obs_n.row(i);
      bx.row(b) = chunks_n.row(i);
    }
    const double loss = (*trainer)->Step(bo, bx, &batch_rng);
    if (!std::isfinite(loss)) {
      return absl::InternalError(
          absl::StrCat("loss became non-finite at step ", step, "; lower the learning rate"));
    }
    // The shown loss is a running mean; it starts at this run's first step, so a
    // resumed run does not show a mean pulled toward 0 for its first few hundred steps.
    recent = step == first ? loss : 0.98 * recent + 0.02 * loss;
    window += loss;
    ++window_n;
    if ((step + 1) % 100 == 0 || step + 1 == pc.total_steps()) {
      csv << absl::StrFormat("%lld,%.6f,%.3e,%.1f\n", static_cast<long long>(step + 1),
                             window / window_n, (*trainer)->learning_rate(),
                             absl::ToDoubleSeconds(absl::Now() - start));
      csv.flush();
      window = 0.0;
      window_n = 0;
    }
    progress.Update(step + 1,
                    absl::StrFormat("loss %.4f lr %.1e", recent, (*trainer)->learning_rate()));
    if ((step + 1) % every == 0 && step + 1 < pc.total_steps()) {
      s = save();
      if (!s.ok()) return s;
    }
  }
  s = save();
  if (!s.ok()) return s;
  progress.Finish(absl::StrFormat("loss %.4f", recent));
  std::printf("pretrain: wrote %s (loss curve %s)\n", out.c_str(), csv_path.c_str());
  return absl::OkStatus();
}

}  // namespace

const Command kPretrainCommand = {
    "pretrain",
    "behaviour-cloning pretraining of the diffusion base policy on demos",
    R"(dehp pretrain: train the DiffusionMLP base policy on demonstrations.

usage: dehp pretrain --task=point_insert --demos=demos.h5
                     --config=configs/point_insert_policy.textproto --out=policy.ckpt

  --task=NAME|FILE  task the demos come from (checks obs/action widths and H)
  --demos=FILE      HDF5 dataset from `dehp collect` (robomimic layout)
  --config=FILE     PolicySpec textproto: model, sampler and pretrain settings; a
                    model.shape left out, whole or in part, is taken from --task
  --out=FILE        checkpoint, written atomically every 10% of training and at the end;
                    the loss curve goes to FILE.loss.csv
  --resume          continue the run stored in --out (same config and dataset)
  --force           start over even if --out exists
  --steps=N         override pretrain.total_steps;  --batch=N  override batch_size
  --stop_after=N    run at most N steps now, checkpoint and exit (continue with --resume)
  --threads=T       BLAS threads for the training products (default 2)
  --seed=S          initialisation and batch-sampling seed (default 1)

Training pairs are (obs_t, a_t..a_t+H-1) inside one demo (the last action repeats past
its end); epsilon-MSE, AdamW with warmup + cosine schedule, EMA weights for sampling.
The dataset is validated completely (keys, shapes, NaNs, task) before training starts.
)",
    Run,
};

}  // namespace dehp::cli

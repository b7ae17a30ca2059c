// dehp inspect / import-weights / export-weights.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/checkpoint.h"
#include "common/dehp/distributional_critic.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/nn/tensor_codec.h"
#include "common/text_config.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/weights_dir.h"

ABSL_FLAG(bool, half, false,
          "inspect --out: store the frozen policy's weights at half precision (IEEE binary16, "
          "rounded to nearest even): half the size, for policies whose float32 weights are "
          "over a commit limit; evaluate and train on the half-precision file itself");

namespace dehp::cli {
namespace {

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

int64_t TensorValues(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors, bool* finite) {
  int64_t n = 0;
  for (const v1::Tensor& t : tensors) {
    n += t.data_size();
    for (float x : t.data()) *finite = *finite && std::isfinite(x);
  }
  return n;
}

// A learner checkpoint: a rotation file (ckpt-NNNNNN.ckpt) or head.ckpt.
absl::Status InspectLearner(const std::string& path) {
  v1::LearnerCheckpoint c;
  absl::Status s = ReadCheckpoint(path, &c);
  if (!s.ok()) return s;
  const ChunkShape shape = ChunkShapeOf(c);
  s = ValidateChunkShape(shape, absl::StrCat("'", path, "'"));
  if (!s.ok()) return s;
  // Rebuild head and critic from the recorded configs: every tensor's shape
  // is checked on import.
  absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> head =
      ExecutionHorizonHead<float>::Create(shape, c.head_config());
  if (!head.ok()) return head.status();
  s = diffusion::ImportTensors(c.head(), (*head)->parameters(), absl::StrCat("'", path, "' head"));
  if (!s.ok()) return s;
  // head_best.ckpt (the live evaluation's best head) holds the head only.
  const bool head_only = c.critic_size() == 0 && c.head_adam_m_size() == 0;
  if (!head_only) {
    absl::StatusOr<std::unique_ptr<DistributionalCritic<float>>> critic =
        DistributionalCritic<float>::Create(shape.obs_dim, c.critic_config());
    if (!critic.ok()) return critic.status();
    s = diffusion::ImportTensors(c.critic(), (*critic)->parameters(),
                                 absl::StrCat("'", path, "' critic"));
    if (!s.ok()) return s;
  }
  bool finite = true;
  const int64_t head_n = TensorValues(c.head(), &finite);
  const int64_t critic_n = TensorValues(c.critic(), &finite);
  std::printf("checkpoint %s: valid (checksum ok): a DEHP learner checkpoint%s\n", path.c_str(),
              head_only ? " (the head only)" : "");
  std::printf(
      "task: %s\nbase policy CRC32C: %08x\nobs/action/H: %d/%d/%d\niteration: %lld\n"
      "version: %lld\nenv_steps: %lld\nchunks: %lld\nhead parameters: %lld\n"
      "critic parameters: %lld\nall weights finite: %s\nresume state (Adam moments): %s\n",
      c.task().empty() ? "(none)" : c.task().c_str(), c.base_policy_crc32c(), shape.obs_dim,
      shape.action_dim, shape.horizon, static_cast<long long>(c.iteration()),
      static_cast<long long>(c.version()), static_cast<long long>(c.env_steps()),
      static_cast<long long>(c.chunks()), static_cast<long long>(head_n),
      static_cast<long long>(critic_n), finite ? "yes" : "NO",
      c.head_adam_m_size() > 0 ? "yes" : "no");
  std::printf("head:\n%scritic:\n%sppo:\n%s", ToTextConfig(c.head_config()).c_str(),
              ToTextConfig(c.critic_config()).c_str(), ToTextConfig(c.ppo()).c_str());
  if (!absl::GetFlag(FLAGS_out).empty()) {
    return absl::InvalidArgumentError("--out (the frozen copy) applies to policy checkpoints only");
  }
  return absl::OkStatus();
}

absl::Status RunInspect(const std::vector<std::string>& args) {
  std::string path = absl::GetFlag(FLAGS_policy);
  if (path.empty() && args.size() > 1) path = args[1];
  if (path.empty()) return absl::InvalidArgumentError("give a checkpoint: --policy=FILE");
  const std::string out = absl::GetFlag(FLAGS_out);
  const bool half = absl::GetFlag(FLAGS_half);
  if (half && out.empty()) {
    return absl::InvalidArgumentError("--half applies to the frozen copy: give --out=FROZEN.ckpt");
  }
  v1::PolicyCheckpoint raw;
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
      diffusion::LoadPolicy(path, &raw);
  if (!policy.ok() &&
      absl::StrContains(policy.status().message(), "holds a dehp.v1.LearnerCheckpoint")) {
    return InspectLearner(path);  // a head or learner checkpoint
  }
  if (!policy.ok()) return policy.status();
  std::printf("checkpoint %s: valid (checksum ok)\n", path.c_str());
  const bool half_weights = raw.weights_size() > 0 && !raw.weights(0).data_f16().empty();
  std::printf("task: %s\ntrain_step: %lld\nparameters: %lld\nweights: %s\nresume state: %s\n",
              raw.task().empty() ? "(none)" : raw.task().c_str(),
              static_cast<long long>(raw.train_step()),
              static_cast<long long>((*policy)->model().num_parameters()),
              half_weights ? "half precision" : "float32", raw.has_training() ? "yes" : "no");
  v1::PolicySpec spec;
  *spec.mutable_model() = raw.model();
  ResolveChunkShape(spec.mutable_model());  // printed and written as today's format
  *spec.mutable_sampler() = raw.sampler();
  std::printf("%s", ToTextConfig(spec).c_str());
  if (raw.has_task_config()) {
    std::printf("task config (demos):\n%s", ToTextConfig(raw.task_config()).c_str());
  }
  if (!out.empty()) {
    // The frozen policy: everything evaluation needs, without the optimiser
    // state (a quarter of the size), e.g. to commit next to a result.
    if (Exists(out) && !absl::GetFlag(FLAGS_force)) {
      return absl::AlreadyExistsError(
          absl::StrCat("'", out, "' exists; pass --force to replace it"));
    }
    raw.clear_training();
    if (half) {
      absl::Status h = nn::ConvertTensorsToHalf(raw.mutable_weights());
      if (!h.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", h.message()));
    }
    absl::Status s = diffusion::SavePolicy(out, raw);
    if (!s.ok()) return s;
    std::printf("wrote %s without the resume state%s\n", out.c_str(),
                half || half_weights ? ", weights at half precision" : "");
  }
  return absl::OkStatus();
}

absl::Status RunImport(const std::vector<std::string>&) {
  const std::string dir = absl::GetFlag(FLAGS_dir);
  const std::string out = absl::GetFlag(FLAGS_out);
  if (dir.empty() || out.empty()) {
    return absl::InvalidArgumentError("need --dir=WEIGHTS_DIR and --out=FILE.ckpt");
  }
  if (Exists(out) && !absl::GetFlag(FLAGS_force)) {
    return absl::AlreadyExistsError(absl::StrCat("'", out, "' exists; pass --force to replace it"));
  }
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy = ReadWeightsDir(dir);
  if (!policy.ok()) return policy.status();
  absl::Status s =
      diffusion::SavePolicy(out, diffusion::MakePolicyCheckpoint(**policy, 0, "imported"));
  if (!s.ok()) return s;
  std::printf("imported %lld parameters from %s into %s\n",
              static_cast<long long>((*policy)->model().num_parameters()), dir.c_str(),
              out.c_str());
  return absl::OkStatus();
}

absl::Status RunExport(const std::vector<std::string>&) {
  const std::string path = absl::GetFlag(FLAGS_policy);
  const std::string out = absl::GetFlag(FLAGS_out);
  if (path.empty() || out.empty()) {
    return absl::InvalidArgumentError("need --policy=FILE.ckpt and --out=WEIGHTS_DIR");
  }
  if (Exists(out + "/policy.textproto") && !absl::GetFlag(FLAGS_force)) {
    return absl::AlreadyExistsError(
        absl::StrCat("'", out, "' already holds weights; pass --force to replace them"));
  }
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy = diffusion::LoadPolicy(path);
  if (!policy.ok()) return policy.status();
  absl::Status s = WriteWeightsDir(out, **policy, 0);
  if (!s.ok()) return s;
  std::printf(
      "exported %s to %s (DPPO key names; tools/reference/dppo_weights.py export makes "
      "a .pt)\n",
      path.c_str(), out.c_str());
  return absl::OkStatus();
}

}  // namespace

const Command kInspectCommand = {
    "inspect", "validate a checkpoint (policy, head or learner) and print what it holds",
    "dehp inspect --policy=FILE.ckpt [--out=FROZEN.ckpt [--half] [--force]]   (or: dehp "
    "inspect FILE.ckpt)\n\n"
    "Checks magic, format version and checksum, rebuilds the model and checks every\n"
    "tensor's shape. A policy checkpoint (dehp pretrain): prints task, training step,\n"
    "parameter count, config and the task config the policy was trained for; --out writes\n"
    "a copy without the resume state (raw weights, Adam moments): the frozen policy, about\n"
    "a quarter of the size; with --half its weights are stored at half precision (IEEE\n"
    "binary16, rounded to nearest even), half that again. A half-precision policy runs on\n"
    "the rounded weights: evaluate and train on that file, not on the float32 one.\n"
    "A head or learner checkpoint (head.ckpt, ckpt-NNNNNN.ckpt of\n"
    "dehp train / train-local): prints task, base-policy CRC, shapes, iteration, env steps,\n"
    "parameter counts, whether every weight is finite, and the head/critic/PPO configs.\n",
    &RunInspect};

const Command kImportWeightsCommand = {
    "import-weights", "build a policy checkpoint from a weights directory (e.g. from DPPO)",
    "dehp import-weights --dir=WEIGHTS_DIR --out=FILE.ckpt [--force]\n\n"
    "WEIGHTS_DIR holds policy.textproto, weights/<dppo key>.npy and norm/*.npy, as\n"
    "written by `tools/reference/dppo_weights.py import --pt model.pt ...` from a\n"
    "DPPO-trained DiffusionMLP, or by `dehp export-weights`.\n",
    &RunImport};

const Command kExportWeightsCommand = {
    "export-weights", "write a policy's weights as .npy files under DPPO key names",
    "dehp export-weights --policy=FILE.ckpt --out=WEIGHTS_DIR [--force]\n\n"
    "Writes policy.textproto, config.json, weights/<dppo key>.npy and norm/*.npy;\n"
    "`tools/reference/dppo_weights.py export --dir WEIGHTS_DIR --out model.pt` turns\n"
    "them into a PyTorch state dict.\n",
    &RunExport};

}  // namespace dehp::cli

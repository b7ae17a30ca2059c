// dehp demo: pretrain the base policy on the built-in synthetic reach data,
// checkpoint it, reload it from disk and sample chunks with DDIM and DDPM.
#include <cmath>
#include <cstdio>
#include <numeric>

#include "absl/flags/flag.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/diffusion_trainer.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/diffusion/synthetic_reach.h"
#include "common/text_config.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/progress.h"

namespace dehp::cli {
namespace {

using nn::MatrixF;

// Root-mean-square difference of two (N, D) matrices.
double Rmse(const MatrixF& a, const MatrixF& b) {
  return std::sqrt((a - b).cast<double>().squaredNorm() / static_cast<double>(a.size()));
}

double SampleRmse(const diffusion::DiffusionPolicy& policy, const MatrixF& obs,
                  const MatrixF& expert, bool ddpm, uint64_t seed) {
  diffusion::ChunkSampler sampler(&policy);
  std::vector<Rng> rngs;
  for (Eigen::Index b = 0; b < obs.rows(); ++b) rngs.emplace_back(seed, b);
  MatrixF chunks;
  if (ddpm)
    sampler.SampleDdpm(obs, diffusion::RowStreamNoise(absl::MakeSpan(rngs)), &chunks);
  else
    sampler.SampleDdim(obs, absl::MakeSpan(rngs), &chunks);
  return Rmse(chunks, expert);
}

absl::Status Run(const std::vector<std::string>&) {
  const std::string config_path = absl::GetFlag(FLAGS_config).empty()
                                      ? "configs/demo_reach.textproto"
                                      : absl::GetFlag(FLAGS_config);
  v1::PolicySpec spec;
  absl::Status s = LoadTextConfig(config_path, &spec);
  if (!s.ok()) return s;
  const ChunkShape shape = ChunkShapeOf(spec.model());
  if (shape.obs_dim != diffusion::kReachObsDim || shape.action_dim != diffusion::kReachActionDim) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: the synthetic reach data needs obs_dim %d and action_dim %d",
                        config_path, diffusion::kReachObsDim, diffusion::kReachActionDim));
  }
  absl::StatusOr<int> steps = StepsFlag();
  if (!steps.ok()) return steps.status();
  if (*steps > 0) spec.mutable_pretrain()->set_total_steps(*steps);
  if (absl::GetFlag(FLAGS_batch) > 0)
    spec.mutable_pretrain()->set_batch_size(absl::GetFlag(FLAGS_batch));
  const std::string out =
      absl::GetFlag(FLAGS_out).empty() ? "demo_policy.ckpt" : absl::GetFlag(FLAGS_out);
  const uint64_t seed = absl::GetFlag(FLAGS_seed);
  const int h = shape.horizon;

  // data: 20k training samples, 1k held out (different stream)
  Rng data_rng(seed, 0);
  const diffusion::ChunkDataset train = diffusion::MakeSyntheticReach(20000, h, &data_rng);
  Rng test_rng(seed, 1);
  const diffusion::ChunkDataset test = diffusion::MakeSyntheticReach(1000, h, &test_rng);

  absl::StatusOr<v1::NormStats> stats =
      diffusion::NormStatsFromData(train.obs, train.chunks, diffusion::kReachActionDim);
  if (!stats.ok()) return stats.status();
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> made =
      diffusion::DiffusionPolicy::Create(spec.model(), spec.sampler(), *stats);
  if (!made.ok()) return made.status();
  diffusion::DiffusionPolicy& policy = **made;
  Rng init_rng(seed, 2);
  policy.model().InitializeDefault(&init_rng);
  const double untrained = SampleRmse(policy, test.obs, test.chunks, false, seed + 7);

  absl::StatusOr<std::unique_ptr<diffusion::DiffusionTrainer>> trainer =
      diffusion::DiffusionTrainer::Create(&policy, spec.pretrain());
  if (!trainer.ok()) return trainer.status();
  const v1::PretrainConfig& pc = (*trainer)->config();
  std::printf(
      "demo: pretraining a %lld-parameter DiffusionMLP on %lld synthetic reach chunks "
      "(H=%d, batch %d, %lld steps)\n",
      static_cast<long long>(policy.model().num_parameters()),
      static_cast<long long>(train.obs.rows()), h, pc.batch_size(),
      static_cast<long long>(pc.total_steps()));
  std::fflush(stdout);

  MatrixF obs_n, chunks_n;
  policy.obs_normalizer().Normalize(train.obs, &obs_n);
  policy.action_normalizer().NormalizeChunks(train.chunks, &chunks_n);
  Rng batch_rng(seed, 3);
  MatrixF bo(pc.batch_size(), obs_n.cols()), bx(pc.batch_size(), chunks_n.cols());
  Progress progress("pretrain", pc.total_steps());
  double recent = 0.0;
  const absl::Time start = absl::Now();
  for (int64_t step = 0; step < pc.total_steps(); ++step) {
    for (int b = 0; b < pc.batch_size(); ++b) {
      const auto i = static_cast<Eigen::Index>(batch_rng.UniformInt(obs_n.rows()));
      bo.row(b) = obs_n.row(i);
      bx.row(b) = chunks_n.row(i);
    }
    const double loss = (*trainer)->Step(bo, bx, &batch_rng);
    recent = step == 0 ? loss : 0.98 * recent + 0.02 * loss;
    progress.Update(step + 1,
                    absl::StrFormat("loss %.4f lr %.1e", recent, (*trainer)->learning_rate()));
  }
  const double train_secs = absl::ToDoubleSeconds(absl::Now() - start);
  progress.Finish(absl::StrFormat("loss %.4f (%.0f samples/s)", recent,
                                  pc.total_steps() * pc.batch_size() / train_secs));
  (*trainer)->PublishEma();

  v1::PolicyCheckpoint ckpt =
      diffusion::MakePolicyCheckpoint(policy, (*trainer)->step(), "synthetic_reach");
  (*trainer)->SaveState(ckpt.mutable_training());
  s = diffusion::SavePolicy(out, ckpt);
  if (!s.ok()) return s;
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> loaded = diffusion::LoadPolicy(out);
  if (!loaded.ok()) return loaded.status();
  std::printf("demo: checkpoint written to %s and reloaded\n", out.c_str());

  // Baseline: the dataset's mean chunk for every observation.
  const MatrixF mean_chunk = train.chunks.colwise().mean();
  const MatrixF mean_pred = mean_chunk.replicate(test.obs.rows(), 1);
  const double baseline = Rmse(mean_pred, test.chunks);
  const double ddim = SampleRmse(**loaded, test.obs, test.chunks, false, seed + 7);
  const double ddpm =
      SampleRmse(**loaded, test.obs.topRows(200), test.chunks.topRows(200), true, seed + 8);
  std::printf("\nheld-out chunk error (RMSE vs the expert's chunk, action units; 1000 obs)\n");
  std::printf("  %-34s %10s\n", "predictor", "RMSE");
  std::printf("  %-34s %10.5f\n", "dataset mean chunk", baseline);
  std::printf("  %-34s %10.5f\n", "untrained policy, DDIM-5", untrained);
  std::printf("  %-34s %10.5f\n", "pretrained policy, DDIM-5", ddim);
  std::printf("  %-34s %10.5f\n", "pretrained policy, DDPM-100 (200)", ddpm);
  if (!(ddim < 0.5 * baseline)) {
    return absl::InternalError(absl::StrFormat(
        "the pretrained policy (RMSE %.5f) did not beat half the mean-chunk baseline (%.5f)", ddim,
        baseline));
  }
  return absl::OkStatus();
}

}  // namespace

const Command kDemoCommand = {
    "demo", "pretrain + sample the base policy on built-in synthetic data (quick start)",
    "dehp demo [--config=configs/demo_reach.textproto] [--steps=N] [--batch=N]\n"
    "          [--out=demo_policy.ckpt] [--seed=1]\n\n"
    "Generates 20,000 synthetic reach chunks (obs [p, g], a_j = clip(0.25 (g - p_j),\n"
    "+-0.08)), pretrains the DiffusionMLP with epsilon-MSE, AdamW, warmup + cosine\n"
    "schedule and EMA, writes the checkpoint to --out, reloads it, and prints the\n"
    "held-out RMSE of DDIM-5 and DDPM samples against the expert's chunks and a\n"
    "mean-chunk baseline. Exits 1 if the trained policy does not clearly beat it.\n",
    &Run};

}  // namespace dehp::cli

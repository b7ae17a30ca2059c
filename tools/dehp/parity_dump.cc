// dehp parity-dump: random weights, inputs and fixed noise plus our outputs,
// for tools/reference/parity.py to recompute in PyTorch and compare.
#include <cmath>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/diffusion_trainer.h"
#include "common/npy.h"
#include "common/rng.h"
#include "common/text_config.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/weights_dir.h"

namespace dehp::cli {
namespace {

using nn::MatrixF;

MatrixF Gaussian(Eigen::Index rows, Eigen::Index cols, double scale, Rng* rng) {
  MatrixF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(scale * rng->Normal());
  return m;
}

MatrixF UniformMatrix(Eigen::Index rows, Eigen::Index cols, double lo, double hi, Rng* rng) {
  MatrixF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    m.data()[i] = static_cast<float>(lo + (hi - lo) * rng->Uniform());
  }
  return m;
}

// Stats with column 0 constant (exercises the degenerate-range rule).
void RandomStats(int dim, Rng* rng, google::protobuf::RepeatedField<float>* mn,
                 google::protobuf::RepeatedField<float>* mx) {
  for (int i = 0; i < dim; ++i) {
    const float lo = static_cast<float>(-2.0 + 1.5 * rng->Uniform());
    const float hi = i == 0 ? lo : static_cast<float>(lo + 0.5 + 3.0 * rng->Uniform());
    mn->Add(lo);
    mx->Add(hi);
  }
}

absl::Status Run(const std::vector<std::string>&) {
  const std::string out = absl::GetFlag(FLAGS_out);
  if (out.empty()) return absl::InvalidArgumentError("--out=DIR is required");
  const int batch = absl::GetFlag(FLAGS_batch) > 0 ? absl::GetFlag(FLAGS_batch) : 8;
  v1::PolicySpec spec;
  absl::Status s =
      LoadTextConfig(absl::GetFlag(FLAGS_config).empty() ? "configs/policy_1024x3.textproto"
                                                         : absl::GetFlag(FLAGS_config),
                     &spec);
  if (!s.ok()) return s;
  // The policy's configured eta is the second DDIM run's (config.json says so).
  const double eta = absl::GetFlag(FLAGS_eta) >= 0.0 ? absl::GetFlag(FLAGS_eta) : 0.5;
  spec.mutable_sampler()->set_eta(eta);
  Rng rng(absl::GetFlag(FLAGS_seed));

  v1::NormStats norm;
  const ChunkShape shape = ChunkShapeOf(spec.model());
  RandomStats(shape.obs_dim, &rng, norm.mutable_obs_min(), norm.mutable_obs_max());
  RandomStats(shape.action_dim, &rng, norm.mutable_action_min(), norm.mutable_action_max());
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> made =
      diffusion::DiffusionPolicy::Create(spec.model(), spec.sampler(), norm);
  if (!made.ok()) return made.status();
  diffusion::DiffusionPolicy& policy = **made;
  diffusion::DiffusionMlp<float>& model = policy.model();
  model.InitializeDefault(&rng);
  // Perturb LayerNorm gains/shifts so that mixing them up would show.
  for (nn::Parameter<float>* p : model.parameters()) {
    if (p->shape.size() == 1 && p->name.find("norm") != std::string::npos) {
      p->value += Gaussian(1, p->value.cols(), 0.1, &rng);
    }
  }
  s = WriteWeightsDir(out, policy, batch);
  if (!s.ok()) return s;
  for (const char* sub : {"/inputs", "/cpp/layers", "/cpp/grad"}) {
    s = MakeDirs(out + sub);
    if (!s.ok()) return s;
  }

  const int obs_dim = policy.obs_dim();
  const int h = policy.horizon();
  const int a = policy.action_dim();
  const int chunk = h * a;
  const int num_t = policy.schedule().num_steps;
  const int k = policy.sampler_config().ddim_steps();
  // Raw observations slightly beyond the stats' range on both sides.
  MatrixF obs(batch, obs_dim);
  for (int j = 0; j < obs_dim; ++j) {
    const double lo = norm.obs_min(j), hi = norm.obs_max(j);
    const double span = std::max(hi - lo, 1.0);
    for (int b = 0; b < batch; ++b)
      obs(b, j) = static_cast<float>(lo - 0.05 * span + 1.1 * span * rng.Uniform());
  }
  const MatrixF fx = Gaussian(batch, chunk, 1.0, &rng);
  std::vector<int64_t> ft(batch), tt(batch);
  for (int b = 0; b < batch; ++b) {
    ft[b] = b == 0 ? 0 : (b == 1 ? num_t - 1 : static_cast<int64_t>(rng.UniformInt(num_t)));
    tt[b] = static_cast<int64_t>(rng.UniformInt(num_t));
  }
  // Noise scaled by 1.3 so that some draws exceed the +-3 clip.
  std::vector<MatrixF> ddim_noise, ddpm_noise;
  for (int i = 0; i <= k; ++i) ddim_noise.push_back(Gaussian(batch, chunk, 1.3, &rng));
  for (int i = 0; i <= num_t; ++i) ddpm_noise.push_back(Gaussian(batch, chunk, 1.3, &rng));
  const MatrixF x0 = UniformMatrix(batch, chunk, -1.0, 1.0, &rng);
  const MatrixF eps = Gaussian(batch, chunk, 1.0, &rng);

  auto stack = [&](const std::vector<MatrixF>& v) {
    MatrixF m(static_cast<Eigen::Index>(v.size()) * batch, chunk);
    for (size_t i = 0; i < v.size(); ++i) m.middleRows(i * batch, batch) = v[i];
    return m;
  };
  const std::vector<int64_t> bha = {batch, h, a};
  const std::string in = out + "/inputs/";
  for (const auto& [name, m, shape] :
       {std::tuple<std::string, MatrixF, std::vector<int64_t>>{"obs_raw", obs, {batch, obs_dim}},
        {"forward_x", fx, bha},
        {"ddim_noise", stack(ddim_noise), {k + 1, batch, h, a}},
        {"ddpm_noise", stack(ddpm_noise), {num_t + 1, batch, h, a}},
        {"train_x0", x0, bha},
        {"train_eps", eps, bha}}) {
    s = WriteMatrixNpy(in + name + ".npy", m, shape);
    if (!s.ok()) return s;
  }
  s = WriteNpy(in + "forward_t.npy", {batch}, ft.data());
  if (s.ok()) s = WriteNpy(in + "train_t.npy", {batch}, tt.data());
  if (!s.ok()) return s;

  // Per-layer outputs of one forward pass.
  const std::string cpp = out + "/cpp/";
  MatrixF obs_n;
  policy.obs_normalizer().Normalize(obs, &obs_n);
  diffusion::DiffusionMlp<float>::Cache cache;
  cache.mlp.record_outputs = true;
  MatrixF pred;
  model.Forward(fx, std::vector<double>(ft.begin(), ft.end()), obs_n, &pred, &cache);
  std::vector<std::pair<std::string, std::pair<const MatrixF*, std::vector<int64_t>>>> layers = {
      {"obs_normalized", {&obs_n, {batch, obs_dim}}},
      {"time_sinusoid", {&cache.time.sinusoid, {batch, cache.time.sinusoid.cols()}}},
      {"time_embedding", {&cache.time_embedding, {batch, cache.time_embedding.cols()}}},
      {"mlp_input", {&cache.input, {batch, cache.input.cols()}}},
      {"eps", {&pred, bha}}};
  if (spec.model().cond_mlp_dims_size() > 0) {
    layers.push_back(
        {"cond_encoding", {&cache.cond_encoding, {batch, cache.cond_encoding.cols()}}});
  }
  for (size_t i = 0; i < cache.mlp.block_outputs.size(); ++i) {
    const MatrixF& m = cache.mlp.block_outputs[i];
    layers.push_back({absl::StrCat("mlp_mean.layers.", i), {&m, {batch, m.cols()}}});
  }
  for (const auto& [name, ms] : layers) {
    s = WriteMatrixNpy(cpp + "layers/" + name + ".npy", *ms.first, ms.second);
    if (!s.ok()) return s;
  }

  // Samplers with the fixed noise.
  auto fixed = [](const std::vector<MatrixF>& v) {
    return [&v](int step, MatrixF* noise) { *noise = v[step]; };
  };
  diffusion::ChunkSampler sampler(&policy);
  MatrixF chunks;
  sampler.SampleDdim(obs, fixed(ddim_noise), &chunks, 0.0);
  s = WriteMatrixNpy(cpp + "ddim_chunk_eta0.npy", chunks, bha);
  if (!s.ok()) return s;
  sampler.SampleDdim(obs, fixed(ddim_noise), &chunks);
  s = WriteMatrixNpy(cpp + "ddim_chunk_eta.npy", chunks, bha);
  if (!s.ok()) return s;
  sampler.SampleDdpm(obs, fixed(ddpm_noise), &chunks);
  s = WriteMatrixNpy(cpp + "ddpm_chunk.npy", chunks, bha);
  if (!s.ok()) return s;

  // Loss and gradients.
  nn::ZeroGrads(model.parameters());
  diffusion::DiffusionMlp<float>::Cache train_cache;
  const float loss = static_cast<float>(
      diffusion::EpsilonMseLossAndGrad(&model, policy.schedule(), obs_n, x0,
                                       std::vector<int>(tt.begin(), tt.end()), eps, &train_cache));
  s = WriteNpy(cpp + "loss.npy", {}, &loss);
  if (!s.ok()) return s;
  for (const nn::Parameter<float>* p : model.parameters()) {
    s = WriteNpy(cpp + "grad/" + p->name + ".npy", p->shape, p->grad.data());
    if (!s.ok()) return s;
  }
  std::printf("parity dump written to %s (B=%d, %lld parameters)\n", out.c_str(), batch,
              static_cast<long long>(model.num_parameters()));
  return absl::OkStatus();
}

}  // namespace

const Command kParityDumpCommand = {
    "parity-dump", "write random weights, inputs, noise and our outputs for the PyTorch check",
    "dehp parity-dump --out=DIR [--config=configs/policy_1024x3.textproto]\n"
    "                 [--batch=8] [--seed=1] [--eta=0.5]\n\n"
    "Writes DIR in the layout tools/reference/parity.py reads: weights (DPPO keys),\n"
    "normaliser stats, inputs, fixed DDIM/DDPM noise, and under DIR/cpp our per-layer\n"
    "outputs, DDIM chunks (eta 0 and --eta), DDPM chunks, epsilon-MSE loss and\n"
    "its gradients. Then run:\n"
    "  /usr/bin/python3 tools/reference/parity.py --dir DIR\n",
    &Run};

}  // namespace dehp::cli

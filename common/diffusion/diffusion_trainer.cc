#include "common/diffusion/diffusion_trainer.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/diffusion/policy_checkpoint.h"

namespace dehp::diffusion {

absl::StatusOr<v1::PretrainConfig> ResolvePretrainConfig(const v1::PretrainConfig& in) {
  v1::PretrainConfig c = in;
  if (c.batch_size() == 0) c.set_batch_size(256);
  if (c.learning_rate() == 0.0) c.set_learning_rate(1e-4);
  if (!c.has_weight_decay()) c.set_weight_decay(1e-6);
  if (c.ema_decay() == 0.0) c.set_ema_decay(0.995);
  if (c.total_steps() == 0) c.set_total_steps(10000);
  auto bad = [](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("pretrain config: ", why));
  };
  if (c.batch_size() < 1 || c.batch_size() > 1 << 20) {
    return bad(absl::StrCat("batch_size must be in [1, 2^20], got ", c.batch_size()));
  }
  if (!(c.learning_rate() > 0.0 && c.learning_rate() < 1.0)) {
    return bad(absl::StrCat("learning_rate must be in (0, 1), got ", c.learning_rate()));
  }
  if (!(c.min_learning_rate() >= 0.0 && c.min_learning_rate() <= c.learning_rate())) {
    return bad("min_learning_rate must be in [0, learning_rate]");
  }
  if (!(c.weight_decay() >= 0.0 && c.weight_decay() < 1.0)) {
    return bad("weight_decay must be in [0, 1)");
  }
  if (!(c.ema_decay() > 0.0 && c.ema_decay() < 1.0)) return bad("ema_decay must be in (0, 1)");
  if (c.warmup_steps() < 0 || c.total_steps() < 1) {
    return bad("warmup_steps must be >= 0 and total_steps >= 1");
  }
  return c;
}

double EpsilonMseLossAndGrad(DiffusionMlp<float>* model, const NoiseSchedule& schedule,
                             const nn::MatrixF& obs, const nn::MatrixF& x0,
                             const std::vector<int>& t, const nn::MatrixF& eps,
                             typename DiffusionMlp<float>::Cache* cache) {
  const Eigen::Index batch = x0.rows();
  nn::MatrixF xt(batch, x0.cols());
  std::vector<double> tt(batch);
  for (Eigen::Index b = 0; b < batch; ++b) {
    const double ab = schedule.alphas_cumprod[t[b]];
    xt.row(b) = static_cast<float>(std::sqrt(ab)) * x0.row(b) +
                static_cast<float>(std::sqrt(1.0 - ab)) * eps.row(b);
    tt[b] = t[b];
  }
  nn::MatrixF pred;
  model->Forward(xt, tt, obs, &pred, cache);
  const nn::MatrixF diff = pred - eps;
  const double n = static_cast<double>(diff.size());
  const double loss = diff.cast<double>().squaredNorm() / n;
  const nn::MatrixF dpred = diff * static_cast<float>(2.0 / n);
  model->Backward(*cache, dpred);
  return loss;
}

absl::StatusOr<std::unique_ptr<DiffusionTrainer>> DiffusionTrainer::Create(
    DiffusionPolicy* policy, const v1::PretrainConfig& config) {
  absl::StatusOr<v1::PretrainConfig> resolved = ResolvePretrainConfig(config);
  if (!resolved.ok()) return resolved.status();
  absl::StatusOr<std::unique_ptr<DiffusionMlp<float>>> model =
      DiffusionMlp<float>::Create(policy->model().config());
  if (!model.ok()) return model.status();
  // Start from the policy's current weights.
  const nn::ParameterList<float>& src = policy->model().parameters();
  const nn::ParameterList<float>& dst = (*model)->parameters();
  for (size_t i = 0; i < src.size(); ++i) dst[i]->value = src[i]->value;
  return std::unique_ptr<DiffusionTrainer>(
      new DiffusionTrainer(policy, std::move(*model), *resolved));
}

DiffusionTrainer::DiffusionTrainer(DiffusionPolicy* policy,
                                   std::unique_ptr<DiffusionMlp<float>> model,
                                   const v1::PretrainConfig& config)
    : policy_(policy), model_(std::move(model)), config_(config) {
  schedule_.max_lr = config_.learning_rate();
  schedule_.min_lr = config_.min_learning_rate();
  schedule_.warmup_steps = config_.warmup_steps();
  schedule_.total_steps = config_.total_steps();
  nn::AdamWOptions opts;
  opts.weight_decay = config_.weight_decay();
  optimizer_ = std::make_unique<nn::AdamW<float>>(model_->parameters(), opts);
  ema_ = std::make_unique<nn::Ema<float>>(model_->parameters(), config_.ema_decay());
}

double DiffusionTrainer::Step(const nn::MatrixF& obs, const nn::MatrixF& x0, Rng* rng) {
  const Eigen::Index batch = x0.rows();
  const int num_steps = policy_->schedule().num_steps;
  t_.resize(batch);
  eps_.resize(batch, x0.cols());
  for (Eigen::Index b = 0; b < batch; ++b) {
    t_[b] = static_cast<int>(rng->UniformInt(static_cast<uint64_t>(num_steps)));
    for (Eigen::Index j = 0; j < x0.cols(); ++j) eps_(b, j) = static_cast<float>(rng->Normal());
  }
  nn::ZeroGrads(model_->parameters());
  const double loss =
      EpsilonMseLossAndGrad(model_.get(), policy_->schedule(), obs, x0, t_, eps_, &cache_);
  optimizer_->Step(schedule_.At(optimizer_->step_count()));
  ema_->Update(model_->parameters());
  return loss;
}

void DiffusionTrainer::PublishEma() { ema_->CopyTo(policy_->model().parameters()); }

void DiffusionTrainer::SaveState(v1::TrainingState* state) const {
  state->Clear();
  ExportTensors(model_->parameters(), state->mutable_params());
  ExportMatrices(model_->parameters(), optimizer_->first_moments(), state->mutable_adam_m());
  ExportMatrices(model_->parameters(), optimizer_->second_moments(), state->mutable_adam_v());
  state->set_adam_step(optimizer_->step_count());
}

absl::Status DiffusionTrainer::RestoreState(const v1::TrainingState& state,
                                            const std::string& what) {
  // Import into scratch models first so a bad state changes nothing.
  absl::StatusOr<std::unique_ptr<DiffusionMlp<float>>> params =
      DiffusionMlp<float>::Create(model_->config());
  absl::StatusOr<std::unique_ptr<DiffusionMlp<float>>> m =
      DiffusionMlp<float>::Create(model_->config());
  absl::StatusOr<std::unique_ptr<DiffusionMlp<float>>> v =
      DiffusionMlp<float>::Create(model_->config());
  if (!params.ok() || !m.ok() || !v.ok()) return absl::InternalError("cannot build model");
  absl::Status s = ImportTensors(state.params(), (*params)->parameters(), what + " params");
  if (s.ok()) s = ImportTensors(state.adam_m(), (*m)->parameters(), what + " adam_m");
  if (s.ok()) s = ImportTensors(state.adam_v(), (*v)->parameters(), what + " adam_v");
  if (!s.ok()) return s;
  if (state.adam_step() < 0) return absl::InvalidArgumentError(what + ": negative adam_step");
  const nn::ParameterList<float>& dst = model_->parameters();
  for (size_t i = 0; i < dst.size(); ++i) {
    dst[i]->value = (*params)->parameters()[i]->value;
    optimizer_->first_moments()[i] = (*m)->parameters()[i]->value;
    optimizer_->second_moments()[i] = (*v)->parameters()[i]->value;
  }
  optimizer_->set_step_count(state.adam_step());
  // The EMA shadow restarts from the policy's (EMA) weights.
  ema_ = std::make_unique<nn::Ema<float>>(policy_->model().parameters(), config_.ema_decay());
  return absl::OkStatus();
}

}  // namespace dehp::diffusion

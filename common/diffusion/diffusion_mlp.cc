#include "common/diffusion/diffusion_mlp.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace dehp::diffusion {

absl::StatusOr<v1::DiffusionMlpConfig> ResolveModelConfig(const v1::DiffusionMlpConfig& in) {
  v1::DiffusionMlpConfig c = in;
  ResolveChunkShape(&c);
  if (c.denoising_steps() == 0) c.set_denoising_steps(100);
  auto bad = [](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("model config: ", why));
  };
  absl::Status shape = ValidateChunkShape(ChunkShapeOf(c), "model config: shape");
  if (!shape.ok()) return shape;
  if (c.time_dim() < 4 || c.time_dim() % 2 != 0) {
    return bad(absl::StrCat("time_dim must be even and >= 4, got ", c.time_dim()));
  }
  if (c.mlp_dims_size() == 0 || c.mlp_dims_size() % 2 == 0) {
    return bad(
        absl::StrCat("mlp_dims must hold an odd number of widths ([w]*3 = one residual "
                     "block), got ",
                     c.mlp_dims_size()));
  }
  for (int w : c.mlp_dims()) {
    if (w != c.mlp_dims(0) || w <= 0) {
      return bad("mlp_dims must all be the same positive width (residual blocks)");
    }
  }
  for (int w : c.cond_mlp_dims()) {
    if (w <= 0) return bad("cond_mlp_dims must be positive");
  }
  if (c.denoising_steps() < 1 || c.denoising_steps() > 10000) {
    return bad(absl::StrCat("denoising_steps must be in [1, 10000], got ", c.denoising_steps()));
  }
  return c;
}

template <typename T>
absl::StatusOr<std::unique_ptr<DiffusionMlp<T>>> DiffusionMlp<T>::Create(
    const v1::DiffusionMlpConfig& config) {
  absl::StatusOr<v1::DiffusionMlpConfig> resolved = ResolveModelConfig(config);
  if (!resolved.ok()) return resolved.status();
  return std::unique_ptr<DiffusionMlp<T>>(new DiffusionMlp<T>(*resolved));
}

template <typename T>
DiffusionMlp<T>::DiffusionMlp(const v1::DiffusionMlpConfig& config)
    : config_(config),
      shape_(ChunkShapeOf(config)),
      time_(config.time_dim(), "network.time_embedding.") {
  if (config_.cond_mlp_dims_size() > 0) {
    std::vector<int> dims = {shape_.obs_dim};
    dims.insert(dims.end(), config_.cond_mlp_dims().begin(), config_.cond_mlp_dims().end());
    cond_ = std::make_unique<nn::Mlp<T>>(
        dims, [](int i) { return absl::StrCat("network.cond_mlp.moduleList.", i, ".linear_1."); });
  }
  const std::vector<int> hidden(config_.mlp_dims().begin(), config_.mlp_dims().end());
  mlp_ = std::make_unique<nn::ResidualMlp<T>>(input_dim(), hidden, chunk_dim(),
                                              config_.use_layernorm(), "network.mlp_mean.");
  // DPPO registers time_embedding, then cond_mlp, then mlp_mean.
  time_.AppendParameters(&params_);
  if (cond_) cond_->AppendParameters(&params_);
  mlp_->AppendParameters(&params_);
}

template <typename T>
void DiffusionMlp<T>::EncodeCond(const nn::Matrix<T>& obs, nn::Matrix<T>* cond) const {
  if (cond_)
    cond_->Forward(obs, cond, nullptr);
  else
    *cond = obs;
}

template <typename T>
void DiffusionMlp<T>::Forward(const nn::Matrix<T>& x, const std::vector<double>& t,
                              const nn::Matrix<T>& obs, nn::Matrix<T>* eps, Cache* c) const {
  const Eigen::Index batch = x.rows();
  time_.Forward(t, &c->time_embedding, &c->time);
  if (cond_)
    cond_->Forward(obs, &c->cond_encoding, &c->cond);
  else
    c->cond_encoding = obs;
  // input = [x | time embedding | cond]
  c->input.resize(batch, input_dim());
  c->input.leftCols(chunk_dim()) = x;
  c->input.middleCols(chunk_dim(), config_.time_dim()) = c->time_embedding;
  c->input.rightCols(cond_dim()) = c->cond_encoding;
  mlp_->Forward(c->input, eps, &c->mlp);
}

template <typename T>
void DiffusionMlp<T>::Backward(const Cache& c, const nn::Matrix<T>& deps) {
  nn::Matrix<T> dinput;
  mlp_->Backward(c.mlp, deps, &dinput);
  const nn::Matrix<T> dtime = dinput.middleCols(chunk_dim(), config_.time_dim());
  time_.Backward(c.time, dtime);
  if (cond_) {
    const nn::Matrix<T> dcond = dinput.rightCols(cond_dim());
    cond_->Backward(c.cond, dcond, nullptr);
  }
}

template <typename T>
nn::Parameter<T>* DiffusionMlp<T>::FindParameter(const std::string& name) const {
  for (nn::Parameter<T>* p : params_) {
    if (p->name == name) return p;
  }
  return nullptr;
}

template <typename T>
std::vector<const nn::Linear<T>*> DiffusionMlp<T>::cond_layers() const {
  std::vector<const nn::Linear<T>*> out;
  if (cond_) {
    for (int i = 0; i < cond_->num_layers(); ++i) out.push_back(&cond_->layer(i));
  }
  return out;
}

template <typename T>
int64_t DiffusionMlp<T>::num_parameters() const {
  int64_t n = 0;
  for (const nn::Parameter<T>* p : params_) n += p->size();
  return n;
}

template <typename T>
void DiffusionMlp<T>::InitializeDefault(Rng* rng) {
  // Parameters come in (weight, bias) pairs; LayerNorm pairs are recognised
  // by their 1-D weight.
  for (size_t i = 0; i + 1 < params_.size(); i += 2) {
    nn::Parameter<T>* w = params_[i];
    nn::Parameter<T>* b = params_[i + 1];
    if (w->shape.size() == 1) {
      w->value.setOnes();
      b->value.setZero();
      continue;
    }
    const double bound = 1.0 / std::sqrt(static_cast<double>(w->value.cols()));
    for (Eigen::Index k = 0; k < w->value.size(); ++k) {
      w->value.data()[k] = static_cast<T>((2.0 * rng->Uniform() - 1.0) * bound);
    }
    for (Eigen::Index k = 0; k < b->value.size(); ++k) {
      b->value.data()[k] = static_cast<T>((2.0 * rng->Uniform() - 1.0) * bound);
    }
  }
}

template class DiffusionMlp<float>;
template class DiffusionMlp<double>;

}  // namespace dehp::diffusion

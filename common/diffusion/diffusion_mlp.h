// The epsilon-prediction network of the base policy, DPPO's DiffusionMLP:
//   eps = ResidualMLP(concat(x_t (B, H*A), TimeEmbedding(t) (B, d), cond (B, c)))
// with cond = CondEncoder(obs) (Linear -> Mish -> Linear, [512, 64]) or the
// normalised observation itself. Parameter names are DPPO's state-dict keys
// ("network.time_embedding.1.weight", "network.mlp_mean.layers.0.weight", ...).
#ifndef DEHP_COMMON_DIFFUSION_DIFFUSION_MLP_H_
#define DEHP_COMMON_DIFFUSION_DIFFUSION_MLP_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/chunk_shape.h"
#include "common/nn/mlp.h"
#include "common/nn/residual_mlp.h"
#include "common/nn/tensor.h"
#include "common/nn/time_embedding.h"
#include "common/rng.h"
#include "dehp/v1/policy.pb.h"

namespace dehp::diffusion {

// Fills defaults (T = 100) and checks every field; the error names the field.
absl::StatusOr<v1::DiffusionMlpConfig> ResolveModelConfig(const v1::DiffusionMlpConfig& config);

template <typename T>
class DiffusionMlp {
 public:
  struct Cache {
    typename nn::TimeEmbedding<T>::Cache time;
    nn::Matrix<T> time_embedding;  // (B, d)
    typename nn::Mlp<T>::Cache cond;
    nn::Matrix<T> cond_encoding;  // (B, c)
    nn::Matrix<T> input;          // (B, H*A + d + c)
    typename nn::ResidualMlp<T>::Cache mlp;
  };

  static absl::StatusOr<std::unique_ptr<DiffusionMlp>> Create(const v1::DiffusionMlpConfig& config);

  // The resolved config: its shape is set, the legacy shape fields are not.
  const v1::DiffusionMlpConfig& config() const { return config_; }
  const ChunkShape& shape() const { return shape_; }
  int chunk_dim() const { return shape_.chunk_size(); }
  int cond_dim() const { return cond_ ? cond_->out() : shape_.obs_dim; }
  int input_dim() const { return chunk_dim() + config_.time_dim() + cond_dim(); }

  // x is (B, H*A) noisy normalised chunks, t holds B diffusion steps, obs is
  // (B, obs_dim) normalised; eps is (B, H*A). cache must be non-null.
  void Forward(const nn::Matrix<T>& x, const std::vector<double>& t, const nn::Matrix<T>& obs,
               nn::Matrix<T>* eps, Cache* cache) const;
  // deps is (B, H*A); accumulates gradients of every parameter.
  void Backward(const Cache& cache, const nn::Matrix<T>& deps);

  // cond (B, c) = CondEncoder(obs) or obs itself.
  void EncodeCond(const nn::Matrix<T>& obs, nn::Matrix<T>* cond) const;

  // All parameters in DPPO's registration order.
  const nn::ParameterList<T>& parameters() const { return params_; }
  nn::Parameter<T>* FindParameter(const std::string& name) const;
  int64_t num_parameters() const;

  // PyTorch's default init: every Linear weight and bias ~ U(-1/sqrt(in),
  // 1/sqrt(in)); LayerNorm gain 1, shift 0.
  void InitializeDefault(Rng* rng);

  const nn::TimeEmbedding<T>& time_embedding() const { return time_; }
  // The cond encoder's layers in order; empty without an encoder.
  std::vector<const nn::Linear<T>*> cond_layers() const;
  const nn::ResidualMlp<T>& mlp() const { return *mlp_; }

 private:
  explicit DiffusionMlp(const v1::DiffusionMlpConfig& config);

  v1::DiffusionMlpConfig config_;
  ChunkShape shape_;
  nn::TimeEmbedding<T> time_;
  std::unique_ptr<nn::Mlp<T>> cond_;
  std::unique_ptr<nn::ResidualMlp<T>> mlp_;
  nn::ParameterList<T> params_;
};

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_DIFFUSION_MLP_H_

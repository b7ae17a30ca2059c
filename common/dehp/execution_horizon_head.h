// The execution-horizon head pi_len(h | s, a_1:H): an MLP over
// concat(normalised obs, flattened normalised chunk) giving H logits, one
// per h in 1..H. The last layer starts at zero, so the initial distribution
// is exactly uniform (paper: uniform prior, no warm start from a fixed h).
// Two ablations (issue 14, item 3) are HeadConfig settings: inputs OBS_ONLY
// (the MLP sees the observation only) and warm_start_h (the output bias
// starts pi_len at warm_start_prob on that h).
#ifndef DEHP_COMMON_DEHP_EXECUTION_HORIZON_HEAD_H_
#define DEHP_COMMON_DEHP_EXECUTION_HORIZON_HEAD_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/chunk_shape.h"
#include "common/nn/mlp.h"
#include "common/rng.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp {

template <typename T>
class ExecutionHorizonHead {
 public:
  // obs_dim and chunk_dim (= H * A) give the input width; horizon H the
  // number of logits.
  static absl::StatusOr<std::unique_ptr<ExecutionHorizonHead>> Create(int obs_dim, int chunk_dim,
                                                                      int horizon,
                                                                      const v1::HeadConfig& config);
  // The head of a run: input widths obs_dim and H * A, H logits.
  static absl::StatusOr<std::unique_ptr<ExecutionHorizonHead>> Create(
      const ChunkShape& shape, const v1::HeadConfig& config) {
    return Create(shape.obs_dim, shape.chunk_size(), shape.horizon, config);
  }

  int horizon() const { return horizon_; }
  int input_dim() const { return mlp_.in(); }
  bool sees_chunk() const { return sees_chunk_; }

  // input (B, obs_dim + chunk_dim) = [obs | chunk], or obs alone when the
  // head is OBS_ONLY.
  void MakeInput(const nn::Matrix<T>& obs, const nn::Matrix<T>& chunk, nn::Matrix<T>* input) const;

  // logits (B, H); cache may be null for inference.
  void Forward(const nn::Matrix<T>& input, nn::Matrix<T>* logits,
               typename nn::Mlp<T>::Cache* cache) const;
  void Backward(const typename nn::Mlp<T>::Cache& cache, const nn::Matrix<T>& dlogits);

  // PyTorch default init for hidden layers, zeros for the output layer's
  // weights; its bias zero (uniform prior) or the warm start's.
  void Initialize(Rng* rng);

  const nn::ParameterList<T>& parameters() const { return params_; }

  // A copy of the same shape and weights, with its own gradients (a
  // data-parallel replica of the learner).
  std::unique_ptr<ExecutionHorizonHead> Clone() const;

 private:
  ExecutionHorizonHead(const std::vector<int>& dims, int horizon, bool sees_chunk, int warm_h,
                       double warm_prob);

  int horizon_;
  bool sees_chunk_;
  int warm_h_;  // 0: uniform
  double warm_prob_;
  nn::Mlp<T> mlp_;
  nn::ParameterList<T> params_;
};

// Torch-style U(-1/sqrt(in), 1/sqrt(in)) for every (weight, bias) pair.
template <typename T>
void InitializeLinearDefault(const nn::ParameterList<T>& params, Rng* rng);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_EXECUTION_HORIZON_HEAD_H_

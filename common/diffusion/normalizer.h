// Min-max normalisation of observations and actions to [-1, 1], with the
// statistics kept alongside the model. A column whose range is below 1e-6
// uses [min - 1, max + 1], so constant columns map near 0 instead of
// dividing by zero.
#ifndef DEHP_COMMON_DIFFUSION_NORMALIZER_H_
#define DEHP_COMMON_DIFFUSION_NORMALIZER_H_

#include <vector>

#include "absl/status/statusor.h"
#include "common/nn/tensor.h"
#include "dehp/v1/policy.pb.h"

namespace dehp::diffusion {

class MinMaxNormalizer {
 public:
  // min and max have one entry per column; errors on size mismatch,
  // non-finite values or min > max.
  static absl::StatusOr<MinMaxNormalizer> Create(const std::vector<float>& min,
                                                 const std::vector<float>& max);
  // Column statistics of data (N, D); N > 0.
  static absl::StatusOr<MinMaxNormalizer> FromData(const nn::MatrixF& data);

  int dim() const { return static_cast<int>(min_.size()); }
  const std::vector<float>& min() const { return min_; }
  const std::vector<float>& max() const { return max_; }

  // x and y are (B, D). Normalize may be applied in place.
  void Normalize(const nn::MatrixF& x, nn::MatrixF* y) const;
  void Unnormalize(const nn::MatrixF& y, nn::MatrixF* x) const;
  // Chunks (B, H * D), row-major over (H, D): every group of D columns is
  // one action. Out may alias in.
  void NormalizeChunks(const nn::MatrixF& x, nn::MatrixF* y) const;
  void UnnormalizeChunks(const nn::MatrixF& y, nn::MatrixF* x) const;

 private:
  std::vector<float> min_, max_;
  Eigen::RowVectorXf lo_, scale_;  // y = (x - lo) * scale - 1
};

// Stats of a chunk dataset: obs (N, obs_dim) and chunks (N, H * action_dim),
// action columns pooled over the H positions of every chunk.
absl::StatusOr<v1::NormStats> NormStatsFromData(const nn::MatrixF& obs, const nn::MatrixF& chunks,
                                                int action_dim);

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_NORMALIZER_H_

#include "common/diffusion/normalizer.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace dehp::diffusion {

absl::StatusOr<MinMaxNormalizer> MinMaxNormalizer::Create(const std::vector<float>& min,
                                                          const std::vector<float>& max) {
  if (min.size() != max.size() || min.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("normaliser stats: min has ", min.size(), " columns, max has ", max.size()));
  }
  MinMaxNormalizer n;
  n.min_ = min;
  n.max_ = max;
  n.lo_.resize(min.size());
  n.scale_.resize(min.size());
  for (size_t i = 0; i < min.size(); ++i) {
    if (!std::isfinite(min[i]) || !std::isfinite(max[i]) || min[i] > max[i]) {
      return absl::InvalidArgumentError(
          absl::StrCat("normaliser stats: column ", i, " has min ", min[i], " and max ", max[i]));
    }
    double lo = min[i];
    double hi = max[i];
    if (hi - lo < 1e-6) {
      lo -= 1.0;
      hi += 1.0;
    }
    n.lo_[i] = static_cast<float>(lo);
    n.scale_[i] = static_cast<float>(2.0 / (hi - lo));
  }
  return n;
}

absl::StatusOr<MinMaxNormalizer> MinMaxNormalizer::FromData(const nn::MatrixF& data) {
  if (data.rows() == 0 || data.cols() == 0) {
    return absl::InvalidArgumentError("normaliser stats: no data");
  }
  if (!data.allFinite()) return absl::InvalidArgumentError("normaliser stats: data has NaN/Inf");
  std::vector<float> mn(data.cols()), mx(data.cols());
  for (Eigen::Index c = 0; c < data.cols(); ++c) {
    mn[c] = data.col(c).minCoeff();
    mx[c] = data.col(c).maxCoeff();
  }
  return Create(mn, mx);
}

void MinMaxNormalizer::Normalize(const nn::MatrixF& x, nn::MatrixF* y) const {
  y->resize(x.rows(), x.cols());
  y->array() = (x.array().rowwise() - lo_.array()).rowwise() * scale_.array() - 1.0f;
}

void MinMaxNormalizer::Unnormalize(const nn::MatrixF& y, nn::MatrixF* x) const {
  x->resize(y.rows(), y.cols());
  x->array() = ((y.array() + 1.0f).rowwise() / scale_.array()).rowwise() + lo_.array();
}

void MinMaxNormalizer::NormalizeChunks(const nn::MatrixF& x, nn::MatrixF* y) const {
  y->resize(x.rows(), x.cols());
  const Eigen::Index d = dim();
  for (Eigen::Index c0 = 0; c0 < x.cols(); c0 += d) {
    y->middleCols(c0, d).array() =
        (x.middleCols(c0, d).array().rowwise() - lo_.array()).rowwise() * scale_.array() - 1.0f;
  }
}

void MinMaxNormalizer::UnnormalizeChunks(const nn::MatrixF& y, nn::MatrixF* x) const {
  x->resize(y.rows(), y.cols());
  const Eigen::Index d = dim();
  for (Eigen::Index c0 = 0; c0 < y.cols(); c0 += d) {
    x->middleCols(c0, d).array() =
        ((y.middleCols(c0, d).array() + 1.0f).rowwise() / scale_.array()).rowwise() + lo_.array();
  }
}

absl::StatusOr<v1::NormStats> NormStatsFromData(const nn::MatrixF& obs, const nn::MatrixF& chunks,
                                                int action_dim) {
  absl::StatusOr<MinMaxNormalizer> obs_norm = MinMaxNormalizer::FromData(obs);
  if (!obs_norm.ok()) return obs_norm.status();
  const Eigen::Map<const nn::MatrixF> flat(chunks.data(), chunks.size() / action_dim, action_dim);
  absl::StatusOr<MinMaxNormalizer> act_norm = MinMaxNormalizer::FromData(nn::MatrixF(flat));
  if (!act_norm.ok()) return act_norm.status();
  v1::NormStats stats;
  stats.mutable_obs_min()->Add(obs_norm->min().begin(), obs_norm->min().end());
  stats.mutable_obs_max()->Add(obs_norm->max().begin(), obs_norm->max().end());
  stats.mutable_action_min()->Add(act_norm->min().begin(), act_norm->min().end());
  stats.mutable_action_max()->Add(act_norm->max().begin(), act_norm->max().end());
  return stats;
}

}  // namespace dehp::diffusion

// Row-wise categorical distributions over logits (B, n): log-softmax,
// sampling, entropy. Index i in a row is the category i (the horizon head
// maps it to h = i + 1).
#ifndef DEHP_COMMON_DEHP_CATEGORICAL_H_
#define DEHP_COMMON_DEHP_CATEGORICAL_H_

#include "common/nn/tensor.h"
#include "common/rng.h"

namespace dehp {

// logp (B, n) = logits - logsumexp(logits) per row (max-shifted).
template <typename T>
void LogSoftmax(const nn::Matrix<T>& logits, nn::Matrix<T>* logp);

// Draws one index per row from exp(logp); inverse-CDF with one Uniform().
template <typename T>
int SampleCategorical(const nn::Matrix<T>& logp, Eigen::Index row, Rng* rng);

// Index of the largest probability (ties: the smallest index).
template <typename T>
int ModeCategorical(const nn::Matrix<T>& logp, Eigen::Index row);

// -sum_i p_i log p_i of one row.
template <typename T>
double EntropyCategorical(const nn::Matrix<T>& logp, Eigen::Index row);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_CATEGORICAL_H_

#include "common/nn/residual_mlp.h"

#include <utility>

#include "common/nn/mish.h"

namespace dehp::nn {

template <typename T>
ResidualBlock<T>::ResidualBlock(int width, bool use_layernorm, const std::string& prefix)
    : l1_(width, width, prefix + "l1."), l2_(width, width, prefix + "l2.") {
  if (use_layernorm) {
    norm1_ = std::make_unique<LayerNorm<T>>(width, prefix + "norm1.");
    norm2_ = std::make_unique<LayerNorm<T>>(width, prefix + "norm2.");
  }
}

template <typename T>
void ResidualBlock<T>::Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const {
  Cache local;
  Cache& c = cache != nullptr ? *cache : local;
  if (cache != nullptr) c.x = x;
  // pre-activation: (LN) -> Mish -> L1 -> (LN) -> Mish -> L2, plus the skip.
  const Matrix<T>* a1 = &x;
  if (norm1_) {
    norm1_->Forward(x, &c.a1);
    a1 = &c.a1;
  }
  MishForward(*a1, &c.m1);
  l1_.Forward(c.m1, &c.h1);
  const Matrix<T>* a2 = &c.h1;
  if (norm2_) {
    norm2_->Forward(c.h1, &c.a2);
    a2 = &c.a2;
  }
  MishForward(*a2, &c.m2);
  l2_.Forward(c.m2, y);  // y must not alias x
  *y += x;
}

template <typename T>
void ResidualBlock<T>::Backward(const Cache& c, const Matrix<T>& dy, Matrix<T>* dx) {
  Matrix<T> g;
  l2_.Backward(c.m2, dy, &g);  // g = d m2
  MishBackward(norm2_ ? c.a2 : c.h1, g, &g);
  if (norm2_) {
    Matrix<T> gh;
    norm2_->Backward(c.h1, g, &gh);
    g = std::move(gh);
  }
  Matrix<T> gm;
  l1_.Backward(c.m1, g, &gm);  // gm = d m1
  MishBackward(norm1_ ? c.a1 : c.x, gm, &gm);
  if (norm1_) {
    Matrix<T> gx;
    norm1_->Backward(c.x, gm, &gx);
    gm = std::move(gx);
  }
  *dx = dy + gm;
}

template <typename T>
void ResidualBlock<T>::AppendParameters(ParameterList<T>* out) {
  // DPPO's registration order: l1, l2, norm1, norm2.
  l1_.AppendParameters(out);
  l2_.AppendParameters(out);
  if (norm1_) norm1_->AppendParameters(out);
  if (norm2_) norm2_->AppendParameters(out);
}

template <typename T>
ResidualMlp<T>::ResidualMlp(int in, const std::vector<int>& hidden_dims, int out,
                            bool use_layernorm, const std::string& prefix)
    : first_(in, hidden_dims.front(), prefix + "layers.0."),
      last_(hidden_dims.front(), out,
            prefix + "layers." + std::to_string((hidden_dims.size() - 1) / 2 + 1) + ".") {
  const int width = hidden_dims.front();
  const int num_blocks = static_cast<int>(hidden_dims.size() - 1) / 2;
  for (int i = 1; i <= num_blocks; ++i) {
    blocks_.push_back(std::make_unique<ResidualBlock<T>>(
        width, use_layernorm, prefix + "layers." + std::to_string(i) + "."));
  }
}

template <typename T>
void ResidualMlp<T>::Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const {
  if (cache != nullptr) cache->input = x;
  Matrix<T> h0;
  first_.Forward(x, &h0);
  ForwardFromHidden(h0, y, cache);
}

template <typename T>
void ResidualMlp<T>::ForwardFromHidden(const Matrix<T>& h0, Matrix<T>* y, Cache* cache) const {
  if (cache != nullptr) {
    cache->blocks.resize(blocks_.size());
    cache->block_outputs.clear();
    if (cache->record_outputs) cache->block_outputs.push_back(h0);
  }
  Matrix<T> cur = h0;
  Matrix<T> next;
  for (size_t i = 0; i < blocks_.size(); ++i) {
    blocks_[i]->Forward(cur, &next, cache != nullptr ? &cache->blocks[i] : nullptr);
    std::swap(cur, next);
    if (cache != nullptr && cache->record_outputs) cache->block_outputs.push_back(cur);
  }
  last_.Forward(cur, y);
  if (cache != nullptr) cache->last_hidden = std::move(cur);
}

template <typename T>
void ResidualMlp<T>::Backward(const Cache& cache, const Matrix<T>& dy, Matrix<T>* dx) {
  Matrix<T> g;
  last_.Backward(cache.last_hidden, dy, &g);
  Matrix<T> below;
  for (int i = num_blocks() - 1; i >= 0; --i) {
    blocks_[i]->Backward(cache.blocks[i], g, &below);
    std::swap(g, below);
  }
  first_.Backward(cache.input, g, dx);
}

template <typename T>
void ResidualMlp<T>::AppendParameters(ParameterList<T>* out) {
  first_.AppendParameters(out);
  for (auto& b : blocks_) b->AppendParameters(out);
  last_.AppendParameters(out);
}

FrozenResidualMlp::FrozenResidualMlp(const ResidualMlp<float>& mlp)
    : last_(View(mlp.last().weight().value)), last_bias_(mlp.last().bias().value.row(0)) {
  for (int i = 0; i < mlp.num_blocks(); ++i) {
    const ResidualBlock<float>& b = mlp.block(i);
    blocks_.push_back({PackedMatrix(View(b.l1().weight().value)),
                       PackedMatrix(View(b.l2().weight().value)), b.l1().bias().value.row(0),
                       b.l2().bias().value.row(0), b.norm1(), b.norm2()});
  }
}

void FrozenResidualMlp::Affine(const PackedMatrix& w, const Eigen::RowVectorXf& b, const MatrixF& x,
                               MatrixF* y) {
  y->resize(x.rows(), w.rows());
  y->rowwise() = b;
  w.MultiplyTransposed(View(x), true, y);
}

void FrozenResidualMlp::ForwardFromHidden(const MatrixF& h0, MatrixF* y) {
  cur_ = h0;
  for (const Block& b : blocks_) {
    // same block as ResidualBlock::Forward: x + L2(Mish(LN2(L1(Mish(LN1(x))))))
    const MatrixF* a1 = &cur_;
    if (b.norm1 != nullptr) {
      b.norm1->Forward(cur_, &a_);
      a1 = &a_;
    }
    MishForward(*a1, &m_);
    Affine(b.l1, b.b1, m_, &h_);
    const MatrixF* a2 = &h_;
    if (b.norm2 != nullptr) {
      b.norm2->Forward(h_, &a_);
      a2 = &a_;
    }
    MishForward(*a2, &m_);
    Affine(b.l2, b.b2, m_, &next_);
    next_ += cur_;
    std::swap(cur_, next_);
  }
  Affine(last_, last_bias_, cur_, y);
}

template class ResidualBlock<float>;
template class ResidualBlock<double>;
template class ResidualMlp<float>;
template class ResidualMlp<double>;

}  // namespace dehp::nn

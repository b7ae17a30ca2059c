#include "actor/strategies.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace dehp::actor {
namespace {

// sum_j rho^j |x_j - y_j| over `steps` steps of action_dim values each.
double Distance(const float* x, const float* y, int steps, int action_dim, double rho) {
  double d = 0, w = 1;
  for (int j = 0; j < steps; ++j) {
    double s = 0;
    for (int a = 0; a < action_dim; ++a) {
      const double e = x[j * action_dim + a] - y[j * action_dim + a];
      s += e * e;
    }
    d += w * std::sqrt(s);
    w *= rho;
  }
  return d;
}

}  // namespace

// --- temporal ensembling ----------------------------------------------------

TemporalEnsemble::TemporalEnsemble(int num_envs, int horizon, int action_dim, double m)
    : H_(horizon), A_(action_dim), m_(m), past_(num_envs) {}

std::vector<double> TemporalEnsemble::Weights(int n, double m) {
  std::vector<double> w(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += w[i] = std::exp(-m * i);
  for (double& x : w) x /= sum;
  return w;
}

void TemporalEnsemble::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                              std::vector<int>* chosen_h) {
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->assign(b, 1);
  for (size_t k = 0; k < b; ++k) {
    std::deque<Past>& past = past_[in.envs[k]];
    const int t = in.t[k];
    if (t == 0) past.clear();  // a new episode
    const float* row = in.chunks.row(static_cast<Eigen::Index>(k)).data();
    past.push_back({t, std::vector<float>(row, row + static_cast<size_t>(H_) * A_)});
    while (past.front().t_start + H_ <= t) past.pop_front();
    const std::vector<double> w = Weights(static_cast<int>(past.size()), m_);
    std::vector<float>& action = (*next)[k];
    action.assign(A_, 0.0f);
    for (size_t j = 0; j < past.size(); ++j) {
      const float* a = &past[j].chunk[static_cast<size_t>(t - past[j].t_start) * A_];
      for (int d = 0; d < A_; ++d) action[d] += static_cast<float>(w[j] * a[d]);
    }
  }
}

// --- similarity-triggered replanning ----------------------------------------

double SimilaritySwitch::Cosine(const float* a, const float* b, int n) {
  double ab = 0, aa = 0, bb = 0;
  for (int i = 0; i < n; ++i) {
    ab += static_cast<double>(a[i]) * b[i];
    aa += static_cast<double>(a[i]) * a[i];
    bb += static_cast<double>(b[i]) * b[i];
  }
  if (aa == 0 && bb == 0) return 1.0;
  if (aa == 0 || bb == 0) return 0.0;
  return ab / std::sqrt(aa * bb);
}

void SimilaritySwitch::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                              std::vector<int>* chosen_h) {
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->resize(b);
  for (size_t k = 0; k < b; ++k) {
    const auto row = static_cast<Eigen::Index>(k);
    const std::vector<float>& queued = in.queued[k];
    const int q = static_cast<int>(queued.size()) / A_;
    bool adopt = q == 0;
    if (!adopt) {
      q_ = Eigen::Map<const nn::MatrixF>(queued.data(), q, A_);
      norm_->Normalize(q_, &q_n_);
      adopt = Cosine(q_n_.data(), in.chunks_n.row(row).data(), q * A_) < tau_;
    }
    if (adopt) {
      const float* c = in.chunks.row(row).data();
      (*next)[k].assign(c, c + static_cast<size_t>(H_) * A_);
      (*chosen_h)[k] = H_;
    } else {
      (*next)[k] = queued;
      (*chosen_h)[k] = 0;  // kept the current chunk
    }
  }
}

// --- entropy-adaptive chunking ----------------------------------------------

int EntropyCut::Cut(const nn::MatrixF& chunks_n, int first, int n, int horizon, int action_dim,
                    double tau, int* chosen) {
  int h = horizon;
  std::vector<double> mean(static_cast<size_t>(horizon) * action_dim, 0.0);
  for (int j = 0; j < horizon; ++j) {
    double spread = 0;
    for (int a = 0; a < action_dim; ++a) {
      const int c = j * action_dim + a;
      double m = 0, v = 0;
      for (int s = 0; s < n; ++s) m += chunks_n(first + s, c);
      m /= n;
      for (int s = 0; s < n; ++s) {
        const double e = chunks_n(first + s, c) - m;
        v += e * e;
      }
      mean[c] = m;
      spread += std::sqrt(v / n);
    }
    spread /= action_dim;
    if (j > 0 && spread > tau && h == horizon) h = j;
  }
  double best = std::numeric_limits<double>::infinity();
  *chosen = 0;
  for (int s = 0; s < n; ++s) {
    double d = 0;
    for (int c = 0; c < h * action_dim; ++c) {
      const double e = chunks_n(first + s, c) - mean[c];
      d += e * e;
    }
    if (d < best) {
      best = d;
      *chosen = s;
    }
  }
  return h;
}

void EntropyCut::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                        std::vector<int>* chosen_h) {
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->resize(b);
  for (size_t k = 0; k < b; ++k) {
    int chosen = 0;
    const int first = static_cast<int>(k) * N_;
    const int h = Cut(in.chunks_n, first, N_, H_, A_, tau_, &chosen);
    const float* c = in.chunks.row(first + chosen).data();
    (*next)[k].assign(c, c + static_cast<size_t>(h) * A_);
    (*chosen_h)[k] = h;
  }
}

// --- queue threshold ----------------------------------------------------------

QueueThreshold::QueueThreshold(int horizon, int action_dim, double fraction)
    : H_(horizon),
      A_(action_dim),
      threshold_(std::clamp(static_cast<int>(std::lround(fraction * horizon)), 0, horizon - 1)) {}

void QueueThreshold::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                            std::vector<int>* chosen_h) {
  constexpr float kOld = 0.3f, kNew = 0.7f;
  const size_t b = in.envs.size();
  next->resize(b);
  chosen_h->assign(b, H_);
  for (size_t k = 0; k < b; ++k) {
    const float* c = in.chunks.row(static_cast<Eigen::Index>(k)).data();
    std::vector<float>& q = (*next)[k];
    q.assign(c, c + static_cast<size_t>(H_) * A_);
    const std::vector<float>& old = in.queued[k];
    for (size_t i = 0; i < old.size() && i < q.size(); ++i) q[i] = kOld * old[i] + kNew * q[i];
  }
}

// --- seam blending under a chosen horizon -----------------------------------

SeamBlend::SeamBlend(std::unique_ptr<HorizonPolicy> inner, int num_envs, int horizon,
                     int action_dim, double old_weight)
    : inner_("seam_blend", std::move(inner), horizon, action_dim),
      H_(horizon),
      A_(action_dim),
      old_(static_cast<float>(old_weight)),
      new_(static_cast<float>(1.0 - old_weight)),
      h_(num_envs, horizon) {}

void SeamBlend::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                       std::vector<int>* chosen_h) {
  inner_.Decide(in, &inner_next_, chosen_h);
  const size_t b = in.envs.size();
  next->resize(b);
  for (size_t k = 0; k < b; ++k) {
    h_[in.envs[k]] = (*chosen_h)[k];  // 1..H (PolicyStrategy clamps)
    const float* c = in.chunks.row(static_cast<Eigen::Index>(k)).data();
    std::vector<float>& q = (*next)[k];
    q.assign(c, c + static_cast<size_t>(H_) * A_);
    const std::vector<float>& old = in.queued[k];  // empty at an episode's start
    for (size_t i = 0; i < old.size() && i < q.size(); ++i) q[i] = old_ * old[i] + new_ * q[i];
  }
}

// --- bidirectional decoding ---------------------------------------------------

Bid::Bid(const diffusion::DiffusionPolicy* weak, ThreadPool* pool, uint64_t seed, int num_envs,
         int samples, int h, int horizon, int action_dim)
    : weak_(weak),
      weak_sampler_(weak, pool),
      N_(samples),
      h_(h),
      H_(horizon),
      A_(action_dim),
      rngs_(num_envs),
      prev_n_(num_envs) {
  for (int i = 0; i < num_envs; ++i) {
    for (int s = 0; s < samples; ++s) {
      rngs_[i].emplace_back(seed, 0x300000000ull + static_cast<uint64_t>(i) * 4096 + s);
    }
  }
}

int Bid::Select(const nn::MatrixF& strong, int first, const nn::MatrixF& weak, int weak_first,
                int n, const float* prev, int h, int horizon, int action_dim, double rho) {
  int best = 0;
  double best_score = std::numeric_limits<double>::infinity();
  for (int s = 0; s < n; ++s) {
    const float* a = strong.row(first + s).data();
    double score = 0;
    if (prev != nullptr && h < horizon) {
      score +=
          Distance(a, prev + static_cast<size_t>(h) * action_dim, horizon - h, action_dim, rho);
    }
    if (n > 1) {
      double pos = 0, neg = 0;
      for (int o = 0; o < n; ++o) {
        if (o != s) pos += Distance(a, strong.row(first + o).data(), horizon, action_dim, rho);
        neg += Distance(a, weak.row(weak_first + o).data(), horizon, action_dim, rho);
      }
      score += pos / (n - 1) - neg / n;
    }
    if (score < best_score) {
      best_score = score;
      best = s;
    }
  }
  return best;
}

void Bid::Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                 std::vector<int>* chosen_h) {
  const auto b = static_cast<Eigen::Index>(in.envs.size());
  weak_obs_.resize(b * N_, in.obs.cols());
  row_rngs_.clear();
  for (Eigen::Index k = 0; k < b; ++k) {
    for (int s = 0; s < N_; ++s) {
      weak_obs_.row(k * N_ + s) = in.obs.row(k);
      row_rngs_.push_back(rngs_[in.envs[k]][s]);
    }
  }
  weak_sampler_.SampleDdim(weak_obs_, absl::MakeSpan(row_rngs_), &weak_chunks_);
  for (Eigen::Index k = 0; k < b; ++k) {
    for (int s = 0; s < N_; ++s) rngs_[in.envs[k]][s] = row_rngs_[k * N_ + s];
  }
  weak_->action_normalizer().NormalizeChunks(weak_chunks_, &weak_chunks_n_);
  next->resize(b);
  chosen_h->assign(b, h_);
  for (Eigen::Index k = 0; k < b; ++k) {
    std::vector<float>& prev = prev_n_[in.envs[k]];
    if (in.t[k] == 0) prev.clear();  // a new episode
    const int first = static_cast<int>(k) * N_;
    const int s = Select(in.chunks_n, first, weak_chunks_n_, first, N_,
                         prev.empty() ? nullptr : prev.data(), h_, H_, A_, 0.9);
    const float* c = in.chunks.row(first + s).data();
    (*next)[k].assign(c, c + static_cast<size_t>(h_) * A_);
    const float* cn = in.chunks_n.row(first + s).data();
    prev.assign(cn, cn + static_cast<size_t>(H_) * A_);
  }
}

}  // namespace dehp::actor

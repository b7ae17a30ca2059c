#include "tools/dehp/horizon_trace.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/dehp/categorical.h"

namespace dehp::cli {
namespace {

// multi_insertion's observation layout (actor/tasks/multi_insertion.h).
constexpr int kMiFingers = 15, kMiPeg0 = 22, kMiPegStride = 7, kMiHole0 = 43;
constexpr double kMiFixtureTop = 0.025, kMiPegHalfHeight = 0.035, kMiInsertDepth = 0.015;
// point_insert's (actor/tasks/point_insert.h): peg bottom at 0, hole xy at 9.
constexpr int kPiHole0 = 9;

constexpr double kNear = 0.02;     // m, peg to hole xy: the precision zone
constexpr double kAtPeg = 0.03;    // m, grasp site to peg centre
constexpr double kClosed = 0.035;  // m, finger opening below which the hand holds something

const char* const kMiPhases[] = {"approach", "grasp", "transport", "align", "insert"};
const char* const kPiPhases[] = {"approach", "align", "insert"};

}  // namespace

DecisionContext ClassifyDecision(const std::string& task, const std::vector<float>& obs) {
  DecisionContext d;
  if (task == "multi_insertion" && obs.size() >= 49) {
    int k = 0;
    double bottom[3] = {0, 0, 0}, xy = 0;
    for (; k < 3; ++k) {
      const float* p = &obs[kMiPeg0 + kMiPegStride * k];
      const float* hole = &obs[kMiHole0 + 2 * k];
      // Bottom centre along the peg's axis (third column of its rotation).
      const double w = p[3], x = p[4], y = p[5], z = p[6];
      const double ax = 2 * (x * z + w * y), ay = 2 * (y * z - w * x), az = 1 - 2 * (x * x + y * y);
      bottom[0] = p[0] - kMiPegHalfHeight * ax;
      bottom[1] = p[1] - kMiPegHalfHeight * ay;
      bottom[2] = p[2] - kMiPegHalfHeight * az;
      xy = std::hypot(bottom[0] - hole[0], bottom[1] - hole[1]);
      const bool inserted = xy < 0.005 && bottom[2] < kMiFixtureTop - kMiInsertDepth + 1e-3;
      if (!inserted) break;
    }
    if (k == 3) {
      d.phase = "done";
      d.done = true;
      return d;
    }
    const float* p = &obs[kMiPeg0 + kMiPegStride * k];
    const double to_hand = std::hypot(std::hypot(p[0] - obs[0], p[1] - obs[1]), p[2] - obs[2]);
    const bool held = to_hand < kAtPeg && obs[kMiFingers] < kClosed && bottom[2] > 0.005;
    d.target_distance = xy;
    if (!held) {
      d.phase = to_hand > kAtPeg ? "approach" : "grasp";
    } else if (xy > kNear) {
      d.phase = "transport";
    } else {
      // In the hole's mouth or below it; a peg resting on the fixture beside
      // the hole is still aligning.
      d.phase = bottom[2] > kMiFixtureTop - 0.002 ? "align" : "insert";
    }
    return d;
  }
  if (task == "point_insert" && obs.size() >= 11) {
    const double xy = std::hypot(obs[0] - obs[kPiHole0], obs[1] - obs[kPiHole0 + 1]);
    d.target_distance = xy;
    d.phase = xy > kNear ? "approach" : obs[2] > -0.002 ? "align" : "insert";
    return d;
  }
  d.phase = "all";
  return d;
}

void OracleHorizon::Choose(const nn::MatrixF& obs_n, const nn::MatrixF&, const std::vector<Rng*>&,
                           std::vector<int>* h, std::vector<double>* logp) {
  policy_->obs_normalizer().Unnormalize(obs_n, &raw_);
  const auto n = raw_.rows();
  h->resize(n);
  logp->assign(n, 0.0);
  std::vector<float> obs(raw_.cols());
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index j = 0; j < raw_.cols(); ++j) obs[j] = raw_(b, j);
    const DecisionContext d = ClassifyDecision(task_, obs);
    (*h)[b] = !d.done && d.target_distance < radius_ ? h_near_ : h_far_;
  }
}

HorizonTrace::HorizonTrace(const actor::TaskSpec& spec, const ExecutionHorizonHead<float>* head,
                           const diffusion::DiffusionPolicy* policy)
    : spec_(spec), head_(head), policy_(policy) {
  if (spec.name == "multi_insertion") {
    phase_names_.assign(std::begin(kMiPhases), std::end(kMiPhases));
  } else if (spec.name == "point_insert") {
    phase_names_.assign(std::begin(kPiPhases), std::end(kPiPhases));
  } else {
    by_stage_ = true;
    for (int k = 1; k <= spec.num_stages; ++k) phase_names_.push_back(absl::StrCat("stage", k));
  }
  phase_sum_.assign(phase_names_.size(), 0.0);
  phase_count_.assign(phase_names_.size(), 0.0);
  bin_sum_.assign(bin_edges_mm_.size() - 1, 0.0);
  bin_count_.assign(bin_edges_mm_.size() - 1, 0.0);
}

void HorizonTrace::Observe(int seed_index, const ChunkTransition& c) {
  DecisionContext d = ClassifyDecision(spec_.name, c.obs);
  if (by_stage_) {
    auto [it, fresh] = last_stages_.try_emplace({seed_index, c.env}, c.episode, 0);
    const int done = !fresh && it->second.first == c.episode ? it->second.second : 0;
    it->second = {c.episode, c.stages_done};
    d.phase = absl::StrCat("stage", std::min(done, spec_.num_stages - 1) + 1);
  }
  if (!d.done) {
    for (size_t i = 0; i < phase_names_.size(); ++i) {
      if (phase_names_[i] == d.phase) phase_sum_[i] += c.h, phase_count_[i] += 1;
    }
    const double mm = 1e3 * d.target_distance;
    for (size_t b = 0; !by_stage_ && b + 1 < bin_edges_mm_.size(); ++b) {
      if (mm >= bin_edges_mm_[b] && mm < bin_edges_mm_[b + 1])
        bin_sum_[b] += c.h, bin_count_[b] += 1;
    }
  }
  if (seed_index != 0 || c.env != 0) return;
  if (trace_episode_ < 0) trace_episode_ = c.episode;
  if (c.episode != trace_episode_) return;
  // pi_len(.|s, a) for this decision, recomputed from its inputs.
  nn::MatrixF obs(1, spec_.obs_dim), obs_n, chunk(1, static_cast<Eigen::Index>(c.chunk_n.size())),
      input, logits, logp;
  for (int j = 0; j < spec_.obs_dim; ++j) obs(0, j) = c.obs[j];
  policy_->obs_normalizer().Normalize(obs, &obs_n);
  for (size_t j = 0; j < c.chunk_n.size(); ++j) chunk(0, j) = c.chunk_n[j];
  head_->MakeInput(obs_n, chunk, &input);
  head_->Forward(input, &logits, nullptr);
  LogSoftmax(logits, &logp);
  Decision dec{c.t_start, c.executed, c.h, c.stages_done, {}};
  for (Eigen::Index k = 0; k < logp.cols(); ++k) dec.probs.push_back(std::exp(logp(0, k)));
  trace_.push_back(std::move(dec));
}

std::string HorizonTrace::TraceJson() const {
  std::vector<std::string> ds;
  for (const Decision& d : trace_) {
    std::vector<std::string> p;
    for (float x : d.probs) p.push_back(absl::StrFormat("%.5f", x));
    ds.push_back(absl::StrFormat(
        "{\"t\": %d, \"executed\": %d, \"h\": %d, \"stages_done\": %d, \"probs\": [%s]}", d.t,
        d.executed, d.h, d.stages_done, absl::StrJoin(p, ", ")));
  }
  return absl::StrFormat(
      "{\"task\": \"%s\", \"horizon\": %d, \"num_stages\": %d, \"decisions\": [%s]}", spec_.name,
      spec_.horizon, spec_.num_stages, absl::StrJoin(ds, ", "));
}

std::string HorizonTrace::AggregateJson() const {
  std::vector<std::string> phases, bins;
  for (size_t i = 0; i < phase_names_.size(); ++i) {
    phases.push_back(absl::StrFormat(
        "{\"phase\": \"%s\", \"decisions\": %.0f, \"mean_h\": %s}", phase_names_[i],
        phase_count_[i],
        phase_count_[i] > 0 ? absl::StrFormat("%.3f", phase_sum_[i] / phase_count_[i]) : "null"));
  }
  for (size_t b = 0; !by_stage_ && b + 1 < bin_edges_mm_.size(); ++b) {
    const bool last = b + 2 == bin_edges_mm_.size();
    bins.push_back(absl::StrFormat(
        "{\"from_mm\": %g, \"to_mm\": %s, \"decisions\": %.0f, \"mean_h\": %s}", bin_edges_mm_[b],
        last ? "null" : absl::StrCat(bin_edges_mm_[b + 1]), bin_count_[b],
        bin_count_[b] > 0 ? absl::StrFormat("%.3f", bin_sum_[b] / bin_count_[b]) : "null"));
  }
  return absl::StrFormat("{\"h_by_phase\": [%s], \"h_vs_target_distance\": [%s]}",
                         absl::StrJoin(phases, ", "), absl::StrJoin(bins, ", "));
}

std::string HorizonTrace::Table() const {
  std::string t = by_stage_ ? "  mean chosen h by the stage the episode works on:\n"
                            : "  mean chosen h by task phase:\n";
  for (size_t i = 0; i < phase_names_.size(); ++i) {
    if (phase_count_[i] == 0) continue;
    absl::StrAppendFormat(&t, "    %-10s %6.2f  (%.0f decisions)\n", phase_names_[i],
                          phase_sum_[i] / phase_count_[i], phase_count_[i]);
  }
  if (by_stage_) return t;
  t += "  mean chosen h by distance of the current peg to its hole (xy):\n";
  for (size_t b = 0; b + 1 < bin_edges_mm_.size(); ++b) {
    if (bin_count_[b] == 0) continue;
    const bool last = b + 2 == bin_edges_mm_.size();
    absl::StrAppendFormat(&t, "    %5g-%-5s mm %6.2f  (%.0f decisions)\n", bin_edges_mm_[b],
                          last ? "" : absl::StrCat(bin_edges_mm_[b + 1]),
                          bin_sum_[b] / bin_count_[b], bin_count_[b]);
  }
  return t;
}

}  // namespace dehp::cli

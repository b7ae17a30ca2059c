#include "learner/service/evaluation_board.h"

#include <cmath>
#include <string>
#include <tuple>

#include "absl/strings/str_cat.h"

namespace dehp::service {
namespace {

absl::Status CheckEvaluation(const v1::Evaluation& e, const char* which, int horizon,
                             int64_t published_version) {
  auto bad = [which](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("evaluation report: ", which, ".", what));
  };
  if (e.version() < 0 || e.version() > published_version) {
    return bad(absl::StrCat("version ", e.version(), " is not a published version (0..",
                            published_version, ")"));
  }
  if (e.episodes() < 1) return bad(absl::StrCat("episodes ", e.episodes(), " < 1"));
  for (const auto& [name, v, lo, hi] :
       {std::tuple{"success", e.success(), 0.0, 1.0},
        std::tuple{"stage_success", e.stage_success(), 0.0, 1.0},
        std::tuple{"mean_h", e.mean_h(), 1.0, static_cast<double>(horizon)},
        std::tuple{"calls_per_episode", e.calls_per_episode(), 0.0, 1e9},
        std::tuple{"seconds", e.seconds(), 0.0, 1e9}, std::tuple{"time", e.time(), 0.0, 1e11}}) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      return bad(absl::StrCat(name, " ", v, " is outside [", lo, ", ", hi, "]"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status EvaluationBoard::Record(const v1::EvaluationReport& report,
                                     int64_t published_version) {
  if (!report.has_last() || !report.has_best()) {
    return absl::InvalidArgumentError("evaluation report: both last and best are required");
  }
  absl::Status s = CheckEvaluation(report.last(), "last", horizon_, published_version);
  if (s.ok()) s = CheckEvaluation(report.best(), "best", horizon_, published_version);
  if (!s.ok()) return s;
  if (report.best().success() < report.last().success()) {
    return absl::InvalidArgumentError(
        absl::StrCat("evaluation report: best.success ", report.best().success(),
                     " is below last.success ", report.last().success()));
  }
  absl::MutexLock lock(&mu_);
  report_ = report;
  ++count_;
  pending_ = true;
  return absl::OkStatus();
}

void EvaluationBoard::FillStatus(v1::LearnerStatus* status) const {
  absl::MutexLock lock(&mu_);
  status->set_evaluations(count_);
  if (count_ == 0) return;
  *status->mutable_last_evaluation() = report_.last();
  *status->mutable_best_evaluation() = report_.best();
}

bool EvaluationBoard::TakePending(v1::EvaluationReport* report) {
  absl::MutexLock lock(&mu_);
  if (!pending_) return false;
  *report = report_;
  pending_ = false;
  return true;
}

}  // namespace dehp::service

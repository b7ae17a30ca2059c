#include "tools/dehp/live_eval.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "actor/client/learner_client.h"
#include "actor/rollout.h"
#include "common/dehp/head_checkpoint.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "tools/dehp/evaluate.h"
#include "tools/dehp/head_file.h"

namespace dehp::cli {
namespace fs = std::filesystem;

LiveEvaluator::LiveEvaluator(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                             v1::Learner::Stub* stub, LiveEvalOptions options)
    : task_(task), policy_(policy), stub_(stub), options_(std::move(options)) {}

LiveEvaluator::~LiveEvaluator() { Stop(); }

absl::Status LiveEvaluator::Start(bool resumed) {
  const fs::path jsonl = fs::path(options_.run_dir) / "eval.jsonl";
  std::error_code ec;
  if (!resumed) {
    // A new run: nothing of an earlier one may pass for its best head.
    fs::remove(fs::path(options_.run_dir) / "head_best.ckpt", ec);
    absl::Status s = WriteFileAtomic(jsonl.string(), "");
    if (!s.ok()) return s;
  } else if (fs::exists(jsonl)) {
    // Each row starts with the fields of v1::Evaluation in their order. A
    // torn last row (the process died while writing it) is skipped.
    std::ifstream in(jsonl);
    std::string line;
    absl::MutexLock lock(&mu_);
    while (std::getline(in, line)) {
      long long version = 0;
      int episodes = 0;
      double success = 0, stages = 0, mean_h = 0, calls = 0, seconds = 0, time = 0;
      if (std::sscanf(line.c_str(),
                      "{\"version\": %lld, \"success\": %lf, \"episodes\": %d, "
                      "\"stage_success\": %lf, \"mean_h\": %lf, \"calls_per_episode\": %lf, "
                      "\"seconds\": %lf, \"time\": %lf",
                      &version, &success, &episodes, &stages, &mean_h, &calls, &seconds,
                      &time) != 8) {
        std::fprintf(stderr, "dehp train: warning: skipping an unreadable row of %s\n",
                     jsonl.c_str());
        continue;
      }
      v1::Evaluation e;
      e.set_version(version);
      e.set_success(success);
      e.set_episodes(episodes);
      e.set_stage_success(stages);
      e.set_mean_h(mean_h);
      e.set_calls_per_episode(calls);
      e.set_seconds(seconds);
      e.set_time(time);
      last_version_ = std::max<int64_t>(last_version_, version);
      if (!have_best_ || success > best_.success()) {
        have_best_ = true;
        best_ = e;
      }
    }
  }
  thread_ = std::thread([this] { Loop(); });
  return absl::OkStatus();
}

bool LiveEvaluator::Quitting() const {
  absl::MutexLock lock(&mu_);
  return stop_ || finish_;
}

void LiveEvaluator::Loop() {
  const int64_t every = options_.eval_every;
  auto next_after = [every](int64_t v) { return (v / every + 1) * every; };
  int64_t next = last_version_ < 0 ? every : next_after(last_version_);
  std::unique_ptr<actor::WeightsSubscription> sub;
  while (!Quitting()) {
    if (sub == nullptr) {
      sub = std::make_unique<actor::WeightsSubscription>(stub_, "evaluator", options_.token);
    }
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w =
        sub->Await(next, absl::Milliseconds(500));
    if (!w.ok()) {
      if (!absl::IsDeadlineExceeded(w.status())) {
        // The learner went away (it restarts, or training ended): subscribe
        // again in a moment.
        sub.reset();
        absl::SleepFor(absl::Seconds(1));
      }
      continue;
    }
    const v1::HeadWeights& weights = **w;
    absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> head =
        ExecutionHorizonHead<float>::Create(task_.spec(), options_.head_config);
    absl::Status s = head.status();
    if (s.ok()) {
      s = diffusion::ImportTensors(weights.head(), (*head)->parameters(),
                                   absl::StrCat("head weights of version ", weights.version()));
    }
    if (!s.ok()) {
      std::fprintf(stderr, "dehp train: evaluator: %s\n", std::string(s.message()).c_str());
      next = next_after(weights.version());
      continue;
    }
    EvaluateHead(**head, weights.version(), weights.head());
    next = next_after(weights.version());
  }
  bool finishing = false;
  {
    absl::MutexLock lock(&mu_);
    finishing = finish_ && !stop_;
  }
  sub.reset();
  if (!finishing) return;
  // The final head, as the learner's last checkpoint holds it.
  const std::string path = (fs::path(options_.run_dir) / "head.ckpt").string();
  absl::StatusOr<std::unique_ptr<HeadFile>> final_head = LoadHeadFile(path, task_.spec());
  if (!final_head.ok()) {
    std::fprintf(stderr, "dehp train: evaluator: %s\n",
                 std::string(final_head.status().message()).c_str());
    return;
  }
  const int64_t version = (*final_head)->checkpoint.iteration();
  if (version > last_version_) {
    EvaluateHead(*(*final_head)->head, version, (*final_head)->checkpoint.head());
  }
}

void LiveEvaluator::EvaluateHead(const ExecutionHorizonHead<float>& head, int64_t version,
                                 const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors) {
  EvalOptions o;
  o.episodes = options_.episodes;
  o.seeds = 1;
  o.seed = options_.seed;
  o.threads = options_.threads;
  const absl::Time start = absl::Now();
  const EvalResult r = Evaluate(
      task_, policy_, [&head] { return std::make_unique<actor::HeadHorizon>(&head, false); }, o);
  v1::Evaluation e;
  e.set_version(version);
  e.set_episodes(options_.episodes);
  e.set_success(r.success_mean);
  double stages = 0;
  for (double m : r.stage_mean) stages += m;
  const int n_stages = std::max(1, task_.spec().num_stages);
  e.set_stage_success(std::min(1.0, stages / n_stages));
  e.set_mean_h(r.executed_h_mean);
  e.set_calls_per_episode(r.calls_mean);
  e.set_seconds(absl::ToDoubleSeconds(absl::Now() - start));
  e.set_time(absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch()));
  last_version_ = version;

  bool best = false;
  v1::EvaluationReport report;
  {
    absl::MutexLock lock(&mu_);
    best = !have_best_ || e.success() > best_.success();
    if (best) {
      have_best_ = true;
      best_ = e;
    }
    last_ = e;
    *report.mutable_last() = last_;
    *report.mutable_best() = best_;
  }
  if (best) {
    // The best head is written as a head-only learner checkpoint, which
    // `dehp eval --head` and `dehp inspect` read like head.ckpt.
    const v1::LearnerCheckpoint c =
        HeadOnlyCheckpoint(task_.spec(), options_.head_config, tensors, version,
                           options_.base_policy_crc32c, task_.spec().name);
    const absl::Status s =
        WriteHeadCheckpoint((fs::path(options_.run_dir) / "head_best.ckpt").string(), c);
    if (!s.ok()) {
      std::fprintf(stderr, "dehp train: evaluator: cannot keep the best head: %s\n",
                   std::string(s.message()).c_str());
    }
  }
  {
    std::ofstream out(fs::path(options_.run_dir) / "eval.jsonl", std::ios::app);
    out << absl::StrFormat(
        "{\"version\": %lld, \"success\": %.6f, \"episodes\": %d, \"stage_success\": %.6f, "
        "\"mean_h\": %.4f, \"calls_per_episode\": %.2f, \"seconds\": %.1f, \"time\": %.3f, "
        "\"best\": %s, \"seed\": %llu, \"result\": %s}\n",
        static_cast<long long>(version), e.success(), e.episodes(), e.stage_success(), e.mean_h(),
        e.calls_per_episode(), e.seconds(), e.time(), best ? "true" : "false",
        static_cast<unsigned long long>(options_.seed), r.Json());
  }
  // The learner shows the result; without it (restarting, or gone at the
  // end of the run) the files above still hold it.
  const absl::Status s = actor::ReportEvaluation(stub_, report, absl::Seconds(5), options_.token);
  if (!s.ok() && !warned_report_ && !absl::IsUnavailable(s) && !absl::IsCancelled(s)) {
    warned_report_ = true;
    std::fprintf(stderr, "dehp train: evaluator: the learner refused the report: %s\n",
                 std::string(s.message()).c_str());
  }
}

void LiveEvaluator::Finish() {
  {
    absl::MutexLock lock(&mu_);
    finish_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

void LiveEvaluator::Stop() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

std::string LiveEvaluator::Summary() const {
  absl::MutexLock lock(&mu_);
  if (last_.episodes() == 0) {
    if (!have_best_) return "";
    return absl::StrFormat("best eval %.1f%% @ v%lld", 100 * best_.success(),
                           static_cast<long long>(best_.version()));
  }
  return absl::StrFormat("eval %.1f%% @ v%lld (best %.1f%% @ v%lld)", 100 * last_.success(),
                         static_cast<long long>(last_.version()), 100 * best_.success(),
                         static_cast<long long>(best_.version()));
}

}  // namespace dehp::cli

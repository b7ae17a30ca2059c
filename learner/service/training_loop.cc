#include "learner/service/training_loop.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/log.h"
#include "common/metrics_file.h"
#include "learner/metrics_row.h"

namespace dehp::service {

namespace {
constexpr size_t kRollingIterations = 10;
}  // namespace

TrainingLoop::TrainingLoop(const TrainingLoopOptions& options, DehpLearner* learner,
                           IterationBuffer* buffer, WeightsPublisher* publisher)
    : options_(options),
      learner_(learner),
      buffer_(buffer),
      publisher_(publisher),
      checkpoints_(options.out_dir, options.train_config.keep_checkpoints()) {
  {
    absl::MutexLock lock(&mu_);
    iteration_ = learner_->iteration();
    env_steps_ = options.env_steps;
    chunks_ = options.chunks;
    hist_.assign(learner_->head().horizon(), 0);
    lag_hist_.assign(options_.train_config.max_policy_lag() + 1, 0);
    rate_start_ = absl::Now();
    done_ = iteration_ >= options_.train_config.iterations();
    checkpointed_iteration_ = learner_->iteration();
  }
  publisher_->Publish(Weights());
}

TrainingLoop::~TrainingLoop() { Join(); }

void TrainingLoop::Start() {
  if (learner_->iteration() >= options_.train_config.iterations()) {
    finished_.Notify();
    if (options_.on_finished) options_.on_finished();
    return;
  }
  thread_ = std::thread([this] { Loop(); });
}

void TrainingLoop::Join() {
  if (thread_.joinable()) thread_.join();
}

std::shared_ptr<const v1::HeadWeights> TrainingLoop::Weights() const {
  auto w = std::make_shared<v1::HeadWeights>();
  w->set_version(learner_->iteration());
  diffusion::ExportTensors(learner_->head().parameters(), w->mutable_head());
  w->set_training_done(learner_->iteration() >= options_.train_config.iterations());
  w->set_published_unix_micros(absl::ToUnixMicros(absl::Now()));
  return w;
}

void TrainingLoop::Loop() {
  const int horizon = learner_->head().horizon();
  const absl::Time loop_start = absl::Now();
  absl::Time last_eviction_check = absl::Now();
  while (true) {
    Iteration it;
    // The timeout only bounds how long a closed buffer goes unnoticed.
    const bool got = buffer_->TakeIteration(absl::Seconds(1), &it);
    if (absl::Now() - last_eviction_check >= absl::Seconds(1)) {
      last_eviction_check = absl::Now();
      const int evicted = buffer_->EvictSilent();
      if (evicted > 0) {
        Log(LogLevel::kInfo,
            "dehp-learner: evicted %d silent actor(s); their buffered chunks dropped\n", evicted);
        std::fflush(stdout);
      }
    }
    if (!got) {
      if (buffer_->closed()) return;
      continue;
    }
    if (!it.late_actors.empty()) {
      Log(LogLevel::kWarning,
          "dehp-learner: version %lld: iteration deadline passed; learning from %s "
          "without the late actor(s) %s (their chunks of this version are dropped)\n",
          static_cast<long long>(it.version), absl::StrJoin(it.actors, ", ").c_str(),
          absl::StrJoin(it.late_actors, ", ").c_str());
    }
    if (it.transitions.empty()) {
      // Every actor ended its iteration without chunks (cannot happen with
      // steps_per_env > 0); learning on nothing is meaningless.
      buffer_->Advance(it.version);
      continue;
    }
    const UpdateStats st = learner_->Learn(it.transitions);
    const int64_t version = learner_->iteration();
    buffer_->Advance(version);
    const absl::Time snap = absl::Now();
    std::shared_ptr<const v1::HeadWeights> weights = Weights();
    AddSeconds(&OffPathTimes::snapshot_seconds, absl::Now() - snap);
    publish_worker_.Post([this, w = std::move(weights)] {
      const absl::Time t0 = absl::Now();
      publisher_->Publish(w);
      AddSeconds(&OffPathTimes::publish_seconds, absl::Now() - t0);
    });

    std::vector<int64_t> hist(horizon, 0);
    std::vector<int64_t> lags(options_.train_config.max_policy_lag() + 1, 0);
    double sum_h = 0;
    int64_t max_lag = 0;
    for (const ChunkTransition& c : it.transitions) {
      ++hist[c.h - 1];
      sum_h += c.h;
      // The buffer never hands out older chunks; clamp only guards the index.
      const int64_t lag = std::clamp<int64_t>(it.version - c.policy_version, 0,
                                              options_.train_config.max_policy_lag());
      ++lags[lag];
      max_lag = std::max(max_lag, it.version - c.policy_version);
    }
    const double n = static_cast<double>(it.transitions.size());
    const double episodes = static_cast<double>(std::max<int64_t>(1, it.summary.episodes()));
    const double success = static_cast<double>(it.summary.successes()) / episodes;
    const double stages = it.summary.stage_fraction_sum() / episodes;
    std::vector<double> by_stage(options_.num_stages, 0.0);
    for (int k = 0; k < options_.num_stages && k < it.summary.stage_episodes_size(); ++k) {
      by_stage[k] = static_cast<double>(it.summary.stage_episodes(k)) / episodes;
    }
    int64_t env_steps = 0;
    {
      absl::MutexLock lock(&mu_);
      iteration_ = version;
      env_steps_ += it.summary.env_steps();
      chunks_ += static_cast<int64_t>(it.transitions.size());
      episodes_ += it.summary.episodes();
      env_steps = env_steps_;
      for (size_t k = 0; k < lags.size(); ++k) lag_hist_[k] += lags[k];
      const absl::Time now = absl::Now();
      rate_steps_ += it.summary.env_steps();
      if (now - rate_start_ >= absl::Seconds(10)) {
        env_steps_per_second_ =
            static_cast<double>(rate_steps_) / absl::ToDoubleSeconds(now - rate_start_);
        rate_start_ = now;
        rate_steps_ = 0;
      }
      // Episodes are reported only by iterations that ended some (async
      // iterations may end none).
      if (it.summary.episodes() > 0) {
        success_.push_back(success);
        stage_fraction_.push_back(stages);
        stage_success_.push_back(by_stage);
      }
      if (success_.size() > kRollingIterations) success_.pop_front();
      if (stage_fraction_.size() > kRollingIterations) stage_fraction_.pop_front();
      if (stage_success_.size() > kRollingIterations) stage_success_.pop_front();
      hist_ = hist;
      mean_h_ = sum_h / n;
      last_ = st;
      done_ = version >= options_.train_config.iterations();
    }
    {
      MetricsRow row;
      row.iteration = version - 1;
      row.version = version;
      row.env_steps = env_steps;
      row.chunks = static_cast<int64_t>(it.transitions.size());
      row.episodes = it.summary.episodes();
      row.success = success;
      row.stage_success = stages;
      row.mean_h = sum_h / n;
      row.horizon_hist = hist;
      row.stats = st;
      row.seconds = absl::ToDoubleSeconds(absl::Now() - loop_start);
      row.time = absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch());
      row.actors = it.actors;
      row.max_lag = max_lag;
      row.lag_hist = lags;
      v1::EvaluationReport report;
      if (options_.evaluations != nullptr && options_.evaluations->TakePending(&report)) {
        row.has_eval = true;
        for (const auto& [from, to] :
             {std::pair{&report.last(), &row.eval}, std::pair{&report.best(), &row.best_eval}}) {
          to->version = from->version();
          to->episodes = from->episodes();
          to->success = from->success();
          to->stage_success = from->stage_success();
          to->mean_h = from->mean_h();
        }
      }
      io_worker_.Post([this, path = std::filesystem::path(options_.out_dir) / "metrics.jsonl",
                       line = MetricsJsonLine(row)] {
        const absl::Time t0 = absl::Now();
        std::ofstream jl(path, std::ios::app);
        jl << line;
        jl.close();
        AddSeconds(&OffPathTimes::metrics_seconds, absl::Now() - t0);
      });
    }
    if (st.skipped_steps > 0) {
      Log(LogLevel::kWarning,
          "dehp-learner: iteration %lld: %d optimizer steps skipped (non-finite loss "
          "or gradient); this iteration's data came from actors %s\n",
          static_cast<long long>(version - 1), st.skipped_steps,
          absl::StrJoin(it.actors, ", ").c_str());
    }
    Log(LogLevel::kInfo,
        "dehp-learner: iteration %lld -> version %lld: %zu chunks from %zu actors, "
        "success %.1f%%, mean h %.2f, v_loss %.4f, max lag %lld\n",
        static_cast<long long>(version - 1), static_cast<long long>(version), it.transitions.size(),
        it.actors.size(), 100 * success, sum_h / n, st.value_loss, static_cast<long long>(max_lag));
    std::fflush(stdout);
    const bool last = version >= options_.train_config.iterations();
    bool retry = false;
    {
      absl::MutexLock lock(&mu_);
      retry = !checkpoint_error_.empty();
    }
    // A failed write (disk full, out of file descriptors) is retried after
    // every iteration until one succeeds.
    if (version % options_.train_config.checkpoint_every() == 0 || last || retry) {
      PostCheckpoint();
    }
    if (last) {
      // The final weights, metrics and checkpoint are out before anyone
      // hears that the run is over.
      publish_worker_.Drain();
      io_worker_.Drain();
      OffPathTimes t;
      {
        absl::MutexLock lock(&mu_);
        t = off_path_;
      }
      Log(LogLevel::kInfo,
          "dehp-learner: the learning thread spent %.2f s snapshotting; off it, %.2f s "
          "publishing weights, %.2f s appending metrics and %.2f s writing %lld checkpoints\n",
          t.snapshot_seconds, t.publish_seconds, t.metrics_seconds, t.checkpoint_seconds,
          static_cast<long long>(t.checkpoints));
      finished_.Notify();
      if (options_.on_finished) options_.on_finished();
      return;
    }
  }
}

namespace {

// The learner's state as a checkpoint message (a copy: learning may go on).
std::shared_ptr<v1::LearnerCheckpoint> Snapshot(const DehpLearner& learner, int64_t env_steps,
                                                int64_t chunks, const TrainingLoopOptions& o) {
  auto c = std::make_shared<v1::LearnerCheckpoint>();
  learner.Save(c.get());
  c->set_version(learner.iteration());
  c->set_env_steps(env_steps);
  c->set_chunks(chunks);
  c->set_base_policy_crc32c(o.base_policy_crc32c);
  c->set_task(o.task);
  return c;
}

}  // namespace

void TrainingLoop::AddSeconds(double OffPathTimes::*field, absl::Duration d) {
  absl::MutexLock lock(&mu_);
  off_path_.*field += absl::ToDoubleSeconds(d);
}

void TrainingLoop::PostCheckpoint() {
  int64_t env_steps = 0, chunks = 0;
  {
    absl::MutexLock lock(&mu_);
    env_steps = env_steps_;
    chunks = chunks_;
  }
  const absl::Time snap = absl::Now();
  std::shared_ptr<v1::LearnerCheckpoint> snapshot =
      Snapshot(*learner_, env_steps, chunks, options_);
  AddSeconds(&OffPathTimes::snapshot_seconds, absl::Now() - snap);
  io_worker_.Post([this, c = std::move(snapshot)] {
    const bool retry = [this] {
      absl::MutexLock lock(&mu_);
      return !checkpoint_error_.empty();
    }();
    const absl::Status s = WriteCheckpoint(*c);
    if (!s.ok()) {
      Log(LogLevel::kWarning,
          "dehp-learner: checkpoint at version %lld failed (retried after a later "
          "iteration): %s\n",
          static_cast<long long>(c->version()), std::string(s.message()).c_str());
    } else if (retry) {
      Log(LogLevel::kInfo,
          "dehp-learner: checkpoint at version %lld written after earlier failures\n",
          static_cast<long long>(c->version()));
    }
  });
}

absl::Status TrainingLoop::WriteCheckpoint(const v1::LearnerCheckpoint& c) {
  const absl::Time t0 = absl::Now();
  const absl::Status s = checkpoints_.Write(c);
  absl::MutexLock lock(&mu_);
  off_path_.checkpoint_seconds += absl::ToDoubleSeconds(absl::Now() - t0);
  ++off_path_.checkpoints;
  if (s.ok()) {
    checkpointed_iteration_ = c.iteration();
    checkpoint_error_.clear();
  } else {
    ++checkpoint_failures_;
    checkpoint_error_ = std::string(s.message());
  }
  return s;
}

absl::Status TrainingLoop::FinalCheckpoint() {
  publish_worker_.Drain();
  io_worker_.Drain();
  int64_t env_steps = 0, chunks = 0;
  {
    absl::MutexLock lock(&mu_);
    if (checkpointed_iteration_ == learner_->iteration()) return absl::OkStatus();
    env_steps = env_steps_;
    chunks = chunks_;
  }
  return WriteCheckpoint(*Snapshot(*learner_, env_steps, chunks, options_));
}

void TrainingLoop::FillStatus(v1::LearnerStatus* s) const {
  absl::MutexLock lock(&mu_);
  s->set_iteration(iteration_);
  s->set_version(iteration_);
  s->set_env_steps(env_steps_);
  s->set_chunks(chunks_);
  double sum = 0;
  for (double x : success_) sum += x;
  s->set_rolling_success(success_.empty() ? 0.0 : sum / static_cast<double>(success_.size()));
  double stage_sum = 0;
  for (double x : stage_fraction_) stage_sum += x;
  s->set_rolling_stage_success(
      stage_fraction_.empty() ? 0.0 : stage_sum / static_cast<double>(stage_fraction_.size()));
  for (int k = 0; k < options_.num_stages; ++k) {
    double m = 0;
    for (const std::vector<double>& v : stage_success_) m += v[k];
    s->add_rolling_stage_success_by_stage(
        stage_success_.empty() ? 0.0 : m / static_cast<double>(stage_success_.size()));
  }
  for (int64_t c : lag_hist_) s->add_used_lag_histogram(c);
  s->set_max_policy_lag(options_.train_config.max_policy_lag());
  s->set_episodes(episodes_);
  s->set_env_steps_per_second(
      absl::Now() - rate_start_ > absl::Seconds(30) ? 0.0 : env_steps_per_second_);
  s->set_mean_h(mean_h_);
  for (int64_t c : hist_) s->add_horizon_histogram(c);
  s->set_policy_loss(last_.policy_loss);
  s->set_value_loss(last_.value_loss);
  s->set_entropy(last_.entropy);
  s->set_approx_kl(last_.approx_kl);
  s->set_explained_variance(last_.explained_variance);
  s->set_training_done(done_);
  s->set_target_iterations(options_.train_config.iterations());
  s->set_checkpoint_failures(checkpoint_failures_);
  s->set_checkpoint_error(checkpoint_error_);
}

}  // namespace dehp::service

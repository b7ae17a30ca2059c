#include "actor/client/sync_actor.h"

#include <algorithm>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "actor/client/iteration_collector.h"
#include "actor/client/learner_client.h"
#include "actor/rollout.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/rng.h"
#include "google/protobuf/util/message_differencer.h"
#include "grpcpp/channel.h"
#include "proto/grpc_status.h"

namespace dehp::actor {

SyncActor::SyncActor(const SyncActorOptions& options, const Task* task,
                     const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
                     std::shared_ptr<grpc::Channel> channel)
    : options_(options),
      task_(task),
      policy_(policy),
      pool_(pool),
      stub_(v1::Learner::NewStub(channel)) {}

absl::Status SyncActor::Run() {
  absl::Duration backoff = options_.initial_backoff;
  absl::Time failing_since = absl::Now();
  // Jitter keeps restarted actors from reconnecting in lock step.
  Rng jitter(options_.incarnation, 7);
  while (true) {
    bool registered = false;
    const absl::Status s = Session(&registered);
    if (s.ok() || !IsRetryable(s)) return s;
    if (registered) {
      backoff = options_.initial_backoff;
      failing_since = absl::Now();
    }
    if (absl::Now() - failing_since > options_.give_up_after) {
      return absl::UnavailableError(absl::StrCat("learner unreachable for ",
                                                 absl::FormatDuration(options_.give_up_after), ": ",
                                                 s.message()));
    }
    const absl::Duration wait = backoff * (0.5 + jitter.Uniform());
    std::fprintf(stderr, "dehp-actor %s: %s; reconnecting in %s\n", options_.actor_id.c_str(),
                 std::string(s.message()).c_str(), absl::FormatDuration(wait).c_str());
    absl::SleepFor(wait);
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
}

absl::Status SyncActor::Session(bool* registered) {
  const TaskSpec& spec = task_->spec();
  v1::RegisterRequest req;
  req.set_actor_id(options_.actor_id);
  req.set_incarnation_id(options_.incarnation);
  req.set_task(spec.name);
  req.set_obs_dim(spec.obs_dim);
  req.set_action_dim(spec.action_dim);
  req.set_horizon(spec.horizon);
  req.set_base_policy_crc32c(options_.base_policy_crc32c);
  absl::StatusOr<v1::RegisterResponse> reg = Register(stub_.get(), req, absl::Seconds(10));
  if (!reg.ok()) return reg.status();
  *registered = true;
  if (reg->training_done()) return absl::OkStatus();
  const v1::TrainConfig& tc = reg->train_config();
  if (options_.expected_config.has_value() &&
      !google::protobuf::util::MessageDifferencer::Equals(*options_.expected_config, tc)) {
    return absl::FailedPreconditionError(
        "--config differs from the learner's run config; start both with the same file");
  }
  std::printf("dehp-actor %s: registered at version %lld (%d envs x %d steps/iteration)\n",
              options_.actor_id.c_str(), static_cast<long long>(reg->version()), tc.envs(),
              tc.steps_per_env());
  std::fflush(stdout);

  absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> head =
      ExecutionHorizonHead<float>::Create(spec.obs_dim, spec.horizon * spec.action_dim,
                                          spec.horizon, tc.head());
  if (!head.ok()) return head.status();
  WeightsSubscription weights(stub_.get(), options_.actor_id);
  TransitionStream stream(stub_.get(), options_.actor_id, options_.incarnation);
  int64_t target = reg->version();
  while (true) {
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w =
        weights.Await(target, absl::InfiniteDuration());
    if (!w.ok()) return w.status();
    const int64_t version = (*w)->version();
    if ((*w)->training_done()) {
      std::printf("dehp-actor %s: training done at version %lld\n", options_.actor_id.c_str(),
                  static_cast<long long>(version));
      return absl::OkStatus();
    }
    absl::Status s = diffusion::ImportTensors((*w)->head(), (*head)->parameters(),
                                              absl::StrCat("head weights v", version));
    if (!s.ok()) return s;
    HeadHorizon horizon(head->get(), /*greedy=*/false);
    CollectOptions co;
    co.envs = tc.envs();
    co.steps_per_env = tc.steps_per_env();
    co.seed = ActorIterationSeed(tc.seed(), options_.actor_id, version);
    co.gamma = reg->gamma();
    const CollectedIteration it = CollectIteration(*task_, *policy_, &horizon, pool_, co);
    v1::IterationSummary summary;
    summary.set_episodes(it.episodes);
    summary.set_successes(it.successes);
    summary.set_stage_fraction_sum(it.stage_fraction_sum);
    summary.set_env_steps(it.env_steps);
    s = stream.SendIteration(it.transitions, version, summary, options_.batch_size);
    if (!s.ok()) return s;
    std::printf("dehp-actor %s: sent %zu chunks of version %lld (%lld episodes, %lld successes)\n",
                options_.actor_id.c_str(), it.transitions.size(), static_cast<long long>(version),
                static_cast<long long>(it.episodes), static_cast<long long>(it.successes));
    std::fflush(stdout);
    target = version + 1;
  }
}

}  // namespace dehp::actor

// dehp status: one GetStatus call to a running dehp-learner, printed as
// "key: value" lines (stable for scripts) and one line per actor.
#include <cstdio>

#include "absl/flags/flag.h"
#include "absl/strings/str_join.h"
#include "absl/time/time.h"
#include "actor/client/learner_client.h"
#include "tools/dehp/command.h"

ABSL_FLAG(std::string, learner, "localhost:50051", "dehp-learner address, host:port");

namespace dehp::cli {
namespace {

absl::Status Run(const std::vector<std::string>&) {
  const std::string target = absl::GetFlag(FLAGS_learner);
  std::unique_ptr<v1::Learner::Stub> stub =
      v1::Learner::NewStub(actor::MakeLearnerChannel(target, 64));
  absl::StatusOr<v1::LearnerStatus> s = actor::GetStatus(stub.get(), absl::Seconds(5));
  if (!s.ok()) {
    return absl::Status(s.status().code(),
                        absl::StrCat("learner ", target, ": ", s.status().message()));
  }
  std::printf("learner: %s\nmode: %s\nversion: %lld\niteration: %lld of %d\n", target.c_str(),
              s->mode().c_str(), static_cast<long long>(s->version()),
              static_cast<long long>(s->iteration()), s->target_iterations());
  std::printf("training_done: %s\nuptime_seconds: %.1f\nenv_steps: %lld\nchunks: %lld\n",
              s->training_done() ? "true" : "false", s->uptime_seconds(),
              static_cast<long long>(s->env_steps()), static_cast<long long>(s->chunks()));
  std::printf("rolling_success: %.4f\nmean_h: %.3f\nhorizon_histogram: %s\n", s->rolling_success(),
              s->mean_h(), absl::StrJoin(s->horizon_histogram(), " ").c_str());
  std::printf(
      "policy_loss: %.6f\nvalue_loss: %.6f\nentropy: %.4f\napprox_kl: %.6f\n"
      "explained_variance: %.4f\n",
      s->policy_loss(), s->value_loss(), s->entropy(), s->approx_kl(), s->explained_variance());
  std::printf("buffered_chunks: %lld\nstale_chunks: %lld\nrejected_batches: %lld\nactors: %d\n",
              static_cast<long long>(s->buffered_chunks()),
              static_cast<long long>(s->stale_chunks()),
              static_cast<long long>(s->rejected_batches()), s->actors_size());
  for (const v1::ActorStatus& a : s->actors()) {
    std::printf(
        "actor %s: incarnation %016llx, seen %.1f s ago, chunks %lld, last_version %lld, "
        "lag %lld\n",
        a.actor_id().c_str(), static_cast<unsigned long long>(a.incarnation_id()),
        a.seconds_since_seen(), static_cast<long long>(a.chunks()),
        static_cast<long long>(a.last_version()), static_cast<long long>(a.lag()));
  }
  return absl::OkStatus();
}

}  // namespace

const Command kStatusCommand = {
    "status",
    "show a running dehp-learner's training status",
    R"(dehp status: ask a running dehp-learner for its status (one GetStatus call).

usage: dehp status [--learner=host:port]

  --learner=ADDR   the learner's address (default localhost:50051)

Prints "key: value" lines (version, iteration, env_steps, chunks, rolling_success, mean_h,
horizon_histogram, losses, buffer counters) and one "actor ID: ..." line per registered actor.
Exits 1 when the learner cannot be reached within 5 s.
)",
    Run,
};

}  // namespace dehp::cli

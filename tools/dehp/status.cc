// dehp status: GetStatus calls to a running dehp-learner, printed as
// "key: value" lines (stable for scripts) and one line per actor, or as
// JSON; --watch repeats every N seconds.
#include <cstdio>
#include <set>
#include <string>
#include <utility>

#include "absl/flags/flag.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "actor/client/learner_client.h"
#include "actor/client/security_flags.h"
#include "google/protobuf/util/json_util.h"
#include "tools/dehp/command.h"

ABSL_FLAG(std::string, learner, "localhost:50051", "dehp-learner address, host:port");
ABSL_FLAG(bool, json, false, "print the status as one JSON object per call");
ABSL_FLAG(double, watch, 0, "repeat every this many seconds until interrupted (0 = once)");
ABSL_FLAG(std::string, reason, "dehp shutdown", "why the learner is asked to drain (logged)");

namespace dehp::cli {
namespace {

// Names of the 64-bit integer fields of d and of the messages it holds.
void Int64FieldNames(const google::protobuf::Descriptor* d, std::set<std::string>* names,
                     std::set<const google::protobuf::Descriptor*>* seen) {
  if (!seen->insert(d).second) return;
  for (int i = 0; i < d->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = d->field(i);
    switch (f->cpp_type()) {
      case google::protobuf::FieldDescriptor::CPPTYPE_INT64:
      case google::protobuf::FieldDescriptor::CPPTYPE_UINT64:
        names->insert(f->name());
        break;
      case google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE:
        Int64FieldNames(f->message_type(), names, seen);
        break;
      default:
        break;
    }
  }
}

// End of the JSON string starting at json[i] == '"': the index of its closing
// quote (escapes honoured), or npos.
size_t StringEnd(const std::string& json, size_t i) {
  for (size_t k = i + 1; k < json.size(); ++k) {
    if (json[k] == '\\') {
      ++k;
    } else if (json[k] == '"') {
      return k;
    }
  }
  return std::string::npos;
}

bool IsInteger(const std::string& v) {
  size_t k = !v.empty() && v[0] == '-' ? 1 : 0;
  if (k == v.size()) return false;
  for (; k < v.size(); ++k) {
    if (v[k] < '0' || v[k] > '9') return false;
  }
  return true;
}

// Proto3 JSON writes 64-bit integers as strings ("version": "12"); scripts
// and tools/python/dehp_status.py want numbers. Unquotes the values of those
// fields (single values and arrays) in JSON printed with proto field names.
std::string Int64AsNumbers(const google::protobuf::Descriptor* d, const std::string& json) {
  std::set<std::string> names;
  std::set<const google::protobuf::Descriptor*> seen;
  Int64FieldNames(d, &names, &seen);
  std::string out;
  out.reserve(json.size());
  // Copies the string at json[*i]; unquoted when it is an integer and unquote.
  auto copy_string = [&](size_t* i, bool unquote) {
    const size_t end = StringEnd(json, *i);
    if (end == std::string::npos) {
      out.append(json, *i, std::string::npos);
      *i = json.size();
      return;
    }
    const std::string body = json.substr(*i + 1, end - *i - 1);
    out += unquote && IsInteger(body) ? body : json.substr(*i, end + 1 - *i);
    *i = end + 1;
  };
  size_t i = 0;
  while (i < json.size()) {
    if (json[i] != '"') {
      out += json[i++];
      continue;
    }
    const size_t end = StringEnd(json, i);
    const std::string key = end == std::string::npos ? "" : json.substr(i + 1, end - i - 1);
    copy_string(&i, false);
    size_t j = i;
    while (j < json.size() && json[j] == ' ') ++j;
    if (j >= json.size() || json[j] != ':' || !names.count(key)) continue;
    out.append(json, i, j + 1 - i);  // spaces and the colon
    i = j + 1;
    while (i < json.size() && json[i] == ' ') out += json[i++];
    if (i < json.size() && json[i] == '"') {
      copy_string(&i, true);
    } else if (i < json.size() && json[i] == '[') {
      out += json[i++];
      while (i < json.size() && json[i] != ']') {
        if (json[i] == '"') {
          copy_string(&i, true);
        } else {
          out += json[i++];
        }
      }
    }
  }
  return out;
}

void PrintText(const std::string& target, const v1::LearnerStatus& s) {
  std::printf("learner: %s\nmode: %s\nmax_policy_lag: %d\nversion: %lld\niteration: %lld of %d\n",
              target.c_str(), s.mode().c_str(), s.max_policy_lag(),
              static_cast<long long>(s.version()), static_cast<long long>(s.iteration()),
              s.target_iterations());
  std::printf("training_done: %s\nuptime_seconds: %.1f\nenv_steps: %lld\nchunks: %lld\n",
              s.training_done() ? "true" : "false", s.uptime_seconds(),
              static_cast<long long>(s.env_steps()), static_cast<long long>(s.chunks()));
  std::printf("episodes: %lld\nenv_steps_per_second: %.1f\nchunks_per_second: %.1f\n",
              static_cast<long long>(s.episodes()), s.env_steps_per_second(),
              s.chunks_per_second());
  std::printf(
      "rolling_success: %.4f\nrolling_stage_success: %.4f\nstage_success: %s\n",
      s.rolling_success(), s.rolling_stage_success(),
      absl::StrJoin(s.rolling_stage_success_by_stage(), " ", [](std::string* out, double v) {
        absl::StrAppend(out, v);
      }).c_str());
  std::printf("mean_h: %.3f\nhorizon_histogram: %s\n", s.mean_h(),
              absl::StrJoin(s.horizon_histogram(), " ").c_str());
  std::printf(
      "policy_loss: %.6f\nvalue_loss: %.6f\nentropy: %.4f\napprox_kl: %.6f\n"
      "explained_variance: %.4f\n",
      s.policy_loss(), s.value_loss(), s.entropy(), s.approx_kl(), s.explained_variance());
  std::printf("used_lag_histogram: %s\n", absl::StrJoin(s.used_lag_histogram(), " ").c_str());
  std::printf(
      "buffered_chunks: %lld\nstale_chunks: %lld\nduplicate_chunks: %lld\n"
      "dropped_incarnation_chunks: %lld\nrejected_batches: %lld\nevicted_actors: %lld\n"
      "rejected_requests: %lld\ndeadline_iterations: %lld\nlate_chunks: %lld\n"
      "refused_takeovers: %lld\ncheckpoint_failures: %lld\nlistener_restarts: %lld\n"
      "actors: %d\n",
      static_cast<long long>(s.buffered_chunks()), static_cast<long long>(s.stale_chunks()),
      static_cast<long long>(s.duplicate_chunks()),
      static_cast<long long>(s.dropped_incarnation_chunks()),
      static_cast<long long>(s.rejected_batches()), static_cast<long long>(s.evicted_actors()),
      static_cast<long long>(s.rejected_requests()),
      static_cast<long long>(s.deadline_iterations()), static_cast<long long>(s.late_chunks()),
      static_cast<long long>(s.refused_takeovers()),
      static_cast<long long>(s.checkpoint_failures()),
      static_cast<long long>(s.listener_restarts()), s.actors_size());
  if (!s.checkpoint_error().empty()) {
    std::printf("checkpoint_error: %s\n", s.checkpoint_error().c_str());
  }
  std::printf("evaluations: %lld\n", static_cast<long long>(s.evaluations()));
  if (s.evaluations() > 0) {
    for (const auto& [key, e] : {std::pair{"last_evaluation", &s.last_evaluation()},
                                 std::pair{"best_evaluation", &s.best_evaluation()}}) {
      std::printf("%s: version %lld, success %.4f, stage_success %.4f, mean_h %.3f, episodes %d\n",
                  key, static_cast<long long>(e->version()), e->success(), e->stage_success(),
                  e->mean_h(), e->episodes());
    }
  }
  for (const v1::ActorStatus& a : s.actors()) {
    std::printf(
        "actor %s: %s, address %s, incarnation %016llx, seen %.1f s ago, chunks %lld "
        "(%.1f/s), last_version %lld, lag %lld, dropped %lld\n",
        a.actor_id().c_str(), a.alive() ? "alive" : "silent", a.address().c_str(),
        static_cast<unsigned long long>(a.incarnation_id()), a.seconds_since_seen(),
        static_cast<long long>(a.chunks()), a.chunks_per_second(),
        static_cast<long long>(a.last_version()), static_cast<long long>(a.lag()),
        static_cast<long long>(a.dropped_chunks()));
  }
}

absl::Status Run(const std::vector<std::string>&) {
  const std::string target = absl::GetFlag(FLAGS_learner);
  const double watch = absl::GetFlag(FLAGS_watch);
  if (watch < 0) return absl::InvalidArgumentError("--watch must be >= 0 seconds");
  absl::StatusOr<actor::LearnerConnection> c =
      actor::ConnectLearner(target, 64, actor::ClientSecurityFromFlags());
  if (!c.ok()) return c.status();
  std::unique_ptr<v1::Learner::Stub> stub = v1::Learner::NewStub(c->channel);
  while (true) {
    absl::StatusOr<v1::LearnerStatus> s = actor::GetStatus(stub.get(), absl::Seconds(5), c->token);
    if (!s.ok()) {
      return absl::Status(s.status().code(),
                          absl::StrCat("learner ", target, ": ", s.status().message()));
    }
    if (absl::GetFlag(FLAGS_json)) {
      std::string json;
      google::protobuf::util::JsonPrintOptions jo;
      jo.always_print_primitive_fields = true;
      jo.preserve_proto_field_names = true;
      if (!google::protobuf::util::MessageToJsonString(*s, &json, jo).ok()) {
        return absl::InternalError("cannot print the status as JSON");
      }
      std::printf("%s\n", Int64AsNumbers(s->GetDescriptor(), json).c_str());
    } else {
      PrintText(target, *s);
    }
    std::fflush(stdout);
    if (watch <= 0) return absl::OkStatus();
    if (!absl::GetFlag(FLAGS_json)) std::printf("\n");
    absl::SleepFor(absl::Seconds(watch));
  }
}

absl::Status RunShutdown(const std::vector<std::string>&) {
  const std::string target = absl::GetFlag(FLAGS_learner);
  absl::StatusOr<actor::LearnerConnection> c =
      actor::ConnectLearner(target, 64, actor::ClientSecurityFromFlags());
  if (!c.ok()) return c.status();
  std::unique_ptr<v1::Learner::Stub> stub = v1::Learner::NewStub(c->channel);
  const absl::Status s =
      actor::Shutdown(stub.get(), absl::GetFlag(FLAGS_reason), absl::Seconds(10), c->token);
  if (!s.ok()) return absl::Status(s.code(), absl::StrCat("learner ", target, ": ", s.message()));
  std::printf("learner %s: draining (it checkpoints and exits)\n", target.c_str());
  return absl::OkStatus();
}

}  // namespace

const Command kShutdownCommand = {
    "shutdown",
    "ask a running dehp-learner to drain, checkpoint and exit",
    R"(dehp shutdown: the Shutdown RPC, for operators. The learner stops ingesting, finishes
the iteration it is learning, writes a final checkpoint and exits 0 (like SIGTERM); its
actors keep retrying until it is back or their --give_up_seconds pass.

usage: dehp shutdown [--learner=host:port] [--reason=TEXT]
                     [--token_file=F] [--tls_ca=CA [--tls_cert=C --tls_key=K] [--tls_server_name=N]]
                     (credentials as for dehp status)
)",
    RunShutdown,
};

const Command kStatusCommand = {
    "status",
    "show a running dehp-learner's training status",
    R"(dehp status: ask a running dehp-learner for its status (GetStatus).

usage: dehp status [--learner=host:port] [--json] [--watch=SECONDS] [credentials]

  --learner=ADDR     the learner's address (default localhost:50051)
  --json             one JSON object per call (field names as in proto/dehp/v1/service.proto)
  --watch=S          repeat every S seconds until interrupted
  --token_file=F     the learner's shared bearer token
  --tls_ca=PEM       CA of the learner's certificate (TLS)
  --tls_cert=PEM --tls_key=PEM   client certificate, when the learner requires one (mTLS)
  --tls_server_name=N            name in the learner's certificate if not the --learner host

Prints "key: value" lines (mode, version, iteration, env_steps, throughput, rolling and
per-stage success, mean_h, horizon_histogram, losses, used_lag_histogram, buffer counters)
and one "actor ID: ..." line per registered actor (alive or silent, address, chunks/s, lag).
Exits 1 when the learner cannot be reached within 5 s or refuses the credentials.
)",
    Run,
};

}  // namespace dehp::cli

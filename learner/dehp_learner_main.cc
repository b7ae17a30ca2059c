// dehp-learner: the distributed DEHP learner. Serves dehp.v1.Learner over
// gRPC; actors (dehp-actor) register, stream chunk transitions and receive
// head weights. In sync mode every iteration learns only from chunks of the
// current head version; in async mode from chunks at most max_policy_lag
// versions old, with their recorded behaviour log-probabilities. SIGTERM /
// SIGINT / the Shutdown RPC drain: stop ingesting, finish the iteration
// being learned, checkpoint, exit 0.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "common/crc32c.h"
#include "common/dehp/obs_bounds.h"
#include "common/dehp/task_setup.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/flag_help.h"
#include "common/log.h"
#include "common/metrics_file.h"
#include "common/text_config.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "learner/dehp_learner.h"
#include "learner/service/checkpoint_dir.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/learner_service.h"
#include "learner/service/listener_watchdog.h"
#include "learner/service/server_security.h"
#include "learner/service/training_loop.h"
#include "learner/service/weights_publisher.h"

ABSL_FLAG(std::string, host, "127.0.0.1",
          "address to listen on (0.0.0.0 = every interface; needs credentials or --insecure)");
ABSL_FLAG(int, port, 50051, "port to listen on (0 = any free port, written to <out>/learner.port)");
ABSL_FLAG(std::string, policy, "", "frozen base policy checkpoint (dehp pretrain)");
ABSL_FLAG(std::string, task, "point_insert", "task name or a TaskConfig .textproto file");
ABSL_FLAG(std::string, config, "", "TrainConfig textproto (every field has a default)");
ABSL_FLAG(std::string, out, "", "run directory: metrics.jsonl, ckpt-NNNNNN.ckpt, head.ckpt");
ABSL_FLAG(int, actors, 0,
          "actors whose complete iteration an iteration waits for (0 = every registered actor)");
ABSL_FLAG(std::string, mode, "",
          "sync: each iteration learns only from chunks of the current head version, actors "
          "wait for new weights; async: actors never wait, chunks up to --max_policy_lag "
          "versions old are learned from (default: the config's mode, sync)");
ABSL_FLAG(int, learner_threads, 1,
          "threads of each PPO minibatch (data-parallel shards, summed in a fixed order: the "
          "same thread count gives the same bits; 1 is the unsharded path)");
ABSL_FLAG(int, max_policy_lag, -1,
          "async: oldest usable chunk, in versions behind the learner (default: the config's, "
          "2)");
ABSL_FLAG(int64_t, chunks_per_iteration, -1,
          "learn once this many usable chunks are buffered (sync: 0 = whole actor iterations; "
          "async: 0 = about one sync iteration's chunks, estimated from the episode lengths "
          "and horizons measured so far; default: the config's, 0)");
ABSL_FLAG(double, actor_timeout_s, 60,
          "evict an actor that sent nothing, not even a heartbeat (actors send one every "
          "timeout/4 s while they collect or wait), for this many seconds; its partial data is "
          "dropped, it may register again, and until then its id cannot be taken over");
ABSL_FLAG(double, iteration_timeout_s, 300,
          "sync: once this many seconds have passed since a version was published and at least "
          "one actor has delivered its iteration, learn from those that did; the late actors' "
          "chunks of that version are dropped and counted (0 = wait for every actor)");
ABSL_FLAG(std::string, tls_cert, "", "PEM server certificate chain (enables TLS)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA; clients must present a certificate it signed (mTLS)");
ABSL_FLAG(std::string, token_file, "",
          "file holding a shared bearer token every call must carry (authorization metadata)");
ABSL_FLAG(bool, status_open, false, "answer GetStatus without the token");
ABSL_FLAG(bool, insecure, false,
          "allow listening on a non-loopback address without TLS or a token");
ABSL_FLAG(int, keepalive_s, 20,
          "expect client keepalive pings no more often than this (dehp-actor pings every 30 s)");
ABSL_FLAG(int64_t, max_buffered_chunks, 1 << 20, "buffer bound; reading stops while full");
ABSL_FLAG(int64_t, max_chunks_per_actor, 0,
          "per-actor buffer bound (0 = only --max_buffered_chunks); that actor's stream stops "
          "being read while it is at its bound");
ABSL_FLAG(int, max_message_mb, 64, "largest gRPC message, MiB");
ABSL_FLAG(int, max_actors, 256, "registered actors at most; a new one beyond is refused");
ABSL_FLAG(int, max_streams_per_connection, 100, "concurrent calls one client connection may hold");
ABSL_FLAG(int, max_connection_idle_s, 300,
          "close a client connection that has held no call for this long (clients reconnect)");
ABSL_FLAG(bool, fresh, false,
          "start a new run even though --out holds checkpoints none of which is readable: "
          "they, head.ckpt and metrics.jsonl are moved to --out/corrupt-<time>/ first");

namespace dehp {
namespace {

// A drain request from a signal, the Shutdown RPC or the end of the run.
class DrainRequest {
 public:
  void Request(const std::string& reason) {
    absl::MutexLock lock(&mu_);
    if (reason_.empty()) reason_ = reason;
  }
  std::string Await() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(this, &DrainRequest::RequestedLocked));
    return reason_;
  }

 private:
  bool RequestedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !reason_.empty(); }
  absl::Mutex mu_;
  std::string reason_ ABSL_GUARDED_BY(mu_);
};

// SIGTERM / SIGINT are turned into a byte on this pipe (the only
// async-signal-safe hand-off); a thread turns the byte into a DrainRequest.
// Blocking the signals instead is not enough: libraries start threads
// before main (OpenBLAS) and those would take the default action.
int g_signal_pipe[2] = {-1, -1};

void OnSignal(int sig) {
  const unsigned char b = static_cast<unsigned char>(sig);
  (void)!write(g_signal_pipe[1], &b, 1);
}

absl::Status InstallSignalHandlers() {
  if (pipe(g_signal_pipe) != 0) return absl::InternalError("pipe() failed");
  struct sigaction sa = {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  if (sigaction(SIGTERM, &sa, nullptr) != 0 || sigaction(SIGINT, &sa, nullptr) != 0) {
    return absl::InternalError("sigaction() failed");
  }
  return absl::OkStatus();
}

// Continues from out's newest readable checkpoint (restoring the learner and
// lo's counters, and truncating metrics.jsonl to it), or starts a new run:
// with no checkpoint, or, with --fresh, beside unreadable ones moved aside.
absl::Status ResumeOrStart(const std::string& out, const v1::TrainConfig& tc, uint32_t policy_crc,
                           const std::string& task, const std::string& policy_path,
                           DehpLearner* learner, service::TrainingLoopOptions* lo) {
  namespace fs = std::filesystem;
  service::CheckpointDir dir(out, tc.keep_checkpoints());
  std::string from;
  absl::StatusOr<v1::LearnerCheckpoint> c = dir.Newest(&from);
  if (c.ok()) {
    if (c->base_policy_crc32c() != policy_crc || c->task() != task) {
      return absl::FailedPreconditionError(absl::StrCat(
          from, " was trained on another base policy or task than '", policy_path, "'"));
    }
    absl::Status s = learner->Restore(*c, from);
    if (!s.ok()) return s;
    lo->env_steps = c->env_steps();
    lo->chunks = c->chunks();
    // Iterations logged after this checkpoint are learned again: drop them.
    s = TruncateMetricsFile((fs::path(out) / "metrics.jsonl").string(), c->iteration() - 1,
                            /*csv=*/false);
    if (!s.ok()) return s;
    Log(LogLevel::kInfo, "dehp-learner: resumed from %s at version %lld\n", from.c_str(),
        static_cast<long long>(c->iteration()));
  } else if (absl::IsDataLoss(c.status()) && absl::GetFlag(FLAGS_fresh)) {
    // Keep the unreadable run for inspection, start over beside it.
    const fs::path aside =
        fs::path(out) / absl::StrCat("corrupt-", absl::ToUnixSeconds(absl::Now()));
    std::error_code ec;
    fs::create_directories(aside, ec);
    std::vector<std::string> moved = dir.Files();
    for (const char* f : {"head.ckpt", "metrics.jsonl", "head_best.ckpt", "eval.jsonl"}) {
      if (fs::exists(fs::path(out) / f)) moved.push_back((fs::path(out) / f).string());
    }
    for (const std::string& f : moved) {
      fs::rename(f, aside / fs::path(f).filename(), ec);
      if (ec) {
        return absl::PermissionDeniedError(
            absl::StrCat("--fresh: cannot move '", f, "' to ", aside.string(), ": ", ec.message()));
      }
    }
    Log(LogLevel::kInfo,
        "dehp-learner: %s; --fresh: moved %zu files to %s, starting at version 0\n",
        std::string(c.status().message()).c_str(), moved.size(), aside.c_str());
  } else if (absl::IsDataLoss(c.status())) {
    return absl::DataLossError(absl::StrCat(
        c.status().message(), ": refusing to start over on top of them (that would overwrite ",
        "head.ckpt and repeat metrics.jsonl); restore a checkpoint, or pass --fresh to move them "
        "aside and start a new run"));
  } else if (!absl::IsNotFound(c.status())) {
    return c.status();
  } else {
    // No checkpoint: a new run, whatever metrics an earlier start left.
    absl::Status s = TruncateMetricsFile((fs::path(out) / "metrics.jsonl").string(), -1,
                                         /*csv=*/false);
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

// Builds and starts the server on host:want_port (0: any free port, then
// *bound says which); again with the same port when the watchdog rebuilds it.
std::unique_ptr<grpc::Server> BuildServer(const std::string& host, int want_port,
                                          std::shared_ptr<grpc::ServerCredentials> credentials,
                                          grpc::Service* service, int* bound) {
  grpc::ServerBuilder builder;
  const std::string address = absl::StrCat(
      absl::StrContains(host, ':') && host.front() != '[' ? absl::StrCat("[", host, "]") : host,
      ":", want_port);
  builder.AddListeningPort(address, credentials, bound);
  // Without this a second learner on a busy port would start silently.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  // Keepalive, agreed with dehp-actor (which pings every 30 s, also without
  // calls): pings closer than --keepalive_s are abuse and end the
  // connection; a peer that stops answering the server's own pings (every
  // 60 s, 20 s timeout) is dropped, which ends its streams.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             absl::GetFlag(FLAGS_keepalive_s) * 1000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60 * 1000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20 * 1000);
  // Bounds on what one client can hold: streams per connection, a
  // connection that never completes its handshake, one without calls.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS,
                             absl::GetFlag(FLAGS_max_streams_per_connection));
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, 10 * 1000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS,
                             absl::GetFlag(FLAGS_max_connection_idle_s) * 1000);
  const int max_bytes = absl::GetFlag(FLAGS_max_message_mb) << 20;
  builder.SetMaxReceiveMessageSize(max_bytes);
  builder.SetMaxSendMessageSize(max_bytes);
  builder.RegisterService(service);
  return builder.BuildAndStart();
}

// The ingest buffer's options: the run config's mode, lag and iteration
// size, the flags' timeouts and bounds.
absl::StatusOr<service::IterationBufferOptions> BufferOptions(const v1::TrainConfig& tc) {
  service::IterationBufferOptions bo;
  bo.async = IsAsync(tc);
  bo.max_policy_lag = tc.max_policy_lag();
  bo.actor_timeout = absl::Seconds(absl::GetFlag(FLAGS_actor_timeout_s));
  bo.iteration_timeout = absl::Seconds(absl::GetFlag(FLAGS_iteration_timeout_s));
  bo.expected_actors = absl::GetFlag(FLAGS_actors);
  bo.chunks_per_iteration = tc.chunks_per_iteration();
  bo.steps_per_env = tc.steps_per_env();
  bo.max_chunks = absl::GetFlag(FLAGS_max_buffered_chunks);
  bo.max_chunks_per_actor = absl::GetFlag(FLAGS_max_chunks_per_actor);
  bo.envs_per_actor = tc.envs();
  bo.max_actors = absl::GetFlag(FLAGS_max_actors);
  if (bo.max_actors < 1) return absl::InvalidArgumentError("--max_actors must be >= 1");
  return bo;
}

// The listener watchdog (listener_watchdog.h): connections that stay in the
// accept queue for three checks in a row mean gRPC stopped accepting; the
// server is rebuilt on the same port (actors reconnect on their own). Runs
// until `stop`; asks for a drain if the port cannot be bound again.
void WatchListener(int port, absl::Mutex* server_mu, std::unique_ptr<grpc::Server>* server,
                   const std::function<std::unique_ptr<grpc::Server>(int, int*)>& build,
                   DrainRequest* drain, service::LearnerService* service,
                   absl::Notification* stop) {
  int stuck = 0;
  while (!stop->WaitForNotificationWithTimeout(absl::Seconds(2))) {
    const std::optional<int> queued = service::AcceptQueueLength(port);
    stuck = queued.has_value() && *queued > 0 ? stuck + 1 : 0;
    if (stuck < 3) continue;
    stuck = 0;
    Log(LogLevel::kWarning,
        "dehp-learner: %d connection(s) waited over 4 s to be accepted (%d of %ld file "
        "descriptors open): gRPC stopped accepting; rebuilding the server on port %d\n",
        *queued, service::OpenFileCount(), service::OpenFileLimit(), port);
    absl::MutexLock lock(server_mu);
    (*server)->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(1)));
    server->reset();
    for (int attempt = 0; attempt < 50 && *server == nullptr; ++attempt) {
      int again = 0;
      *server = build(port, &again);
      if (*server == nullptr || again != port) {
        server->reset();
        absl::SleepFor(absl::Milliseconds(200));
      }
    }
    if (*server == nullptr) {
      drain->Request(absl::StrCat("could not listen on port ", port, " again"));
      return;
    }
    service->CountListenerRestart();
    Log(LogLevel::kWarning, "dehp-learner: listening again on port %d\n", port);
  }
}

absl::Status Run() {
  namespace fs = std::filesystem;
  const std::string out = absl::GetFlag(FLAGS_out);
  const std::string policy_path = absl::GetFlag(FLAGS_policy);
  if (out.empty() || policy_path.empty()) {
    return absl::InvalidArgumentError("--policy=FILE and --out=DIR are required");
  }
  if (absl::GetFlag(FLAGS_max_streams_per_connection) < 4) {
    return absl::InvalidArgumentError("--max_streams_per_connection must be >= 4");
  }
  if (absl::GetFlag(FLAGS_max_connection_idle_s) < 1) {
    return absl::InvalidArgumentError("--max_connection_idle_s must be >= 1");
  }
  // Many actors, or a client holding many connections, should meet the hard
  // limit rather than a low default soft one.
  const std::string raised = service::RaiseOpenFileLimit();
  if (!raised.empty()) {
    Log(LogLevel::kInfo, "dehp-learner: open file limit raised %s\n", raised.c_str());
  }
  if (absl::GetFlag(FLAGS_port) < 0 || absl::GetFlag(FLAGS_port) > 65535) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--port must be in 0..65535 (0: any free port), got ", absl::GetFlag(FLAGS_port)));
  }
  if (!(absl::GetFlag(FLAGS_actor_timeout_s) > 0)) {
    return absl::InvalidArgumentError("--actor_timeout_s must be > 0");
  }
  if (!(absl::GetFlag(FLAGS_iteration_timeout_s) >= 0)) {
    return absl::InvalidArgumentError("--iteration_timeout_s must be >= 0 (0: no deadline)");
  }
  service::ServerSecurityOptions sec;
  sec.tls_cert_file = absl::GetFlag(FLAGS_tls_cert);
  sec.tls_key_file = absl::GetFlag(FLAGS_tls_key);
  sec.tls_client_ca_file = absl::GetFlag(FLAGS_tls_client_ca);
  sec.token_file = absl::GetFlag(FLAGS_token_file);
  sec.status_open = absl::GetFlag(FLAGS_status_open);
  sec.insecure = absl::GetFlag(FLAGS_insecure);
  absl::StatusOr<service::ServerSecurity> security =
      service::MakeServerSecurity(sec, absl::GetFlag(FLAGS_host));
  if (!security.ok()) return security.status();
  TrainConfigOverrides overrides;
  overrides.mode = absl::GetFlag(FLAGS_mode);
  overrides.max_policy_lag = absl::GetFlag(FLAGS_max_policy_lag);
  overrides.chunks_per_iteration = absl::GetFlag(FLAGS_chunks_per_iteration);
  absl::StatusOr<v1::TrainConfig> loaded_config =
      LoadTrainConfig(absl::GetFlag(FLAGS_config), overrides);
  if (!loaded_config.ok()) return loaded_config.status();
  const v1::TrainConfig tc = *loaded_config;
  const bool async = IsAsync(tc);
  const int max_lag = tc.max_policy_lag();

  absl::StatusOr<v1::TaskConfig> task_config = ParseTaskArgument(absl::GetFlag(FLAGS_task));
  if (!task_config.ok()) return task_config.status();
  // No simulator here: the shapes are the base policy's, the rest the task's
  // facts (common/dehp/task_setup.h); actors that disagree are refused at
  // Register.
  absl::StatusOr<TaskFacts> facts = TaskFactsFor(*task_config);
  if (!facts.ok()) return facts.status();
  absl::StatusOr<PolicyForTask> loaded = LoadPolicyForTask(*task_config, policy_path);
  if (!loaded.ok()) return loaded.status();
  const diffusion::DiffusionPolicy& policy = *loaded->policy;
  // The run: the policy's chunk shape and the task's facts.
  const ChunkShape& shape = policy.shape();
  const TaskFacts& spec = *facts;
  const uint32_t policy_crc = loaded->policy_crc32c;

  LearnerSpec learner_spec = LearnerSpecFor(shape, tc);
  learner_spec.threads = absl::GetFlag(FLAGS_learner_threads);
  absl::StatusOr<std::unique_ptr<DehpLearner>> learner =
      DehpLearner::Create(learner_spec, policy.obs_normalizer());
  if (!learner.ok()) return learner.status();

  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat("cannot create '", out, "'"));
  service::TrainingLoopOptions lo;
  lo.train_config = tc;
  lo.out_dir = out;
  lo.base_policy_crc32c = policy_crc;
  lo.task = spec.name;
  lo.num_stages = spec.num_stages;
  service::EvaluationBoard evaluations(shape.horizon);
  lo.evaluations = &evaluations;
  // A restarted learner continues from the newest readable checkpoint.
  if (absl::Status r =
          ResumeOrStart(out, tc, policy_crc, spec.name, policy_path, learner->get(), &lo);
      !r.ok()) {
    return r;
  }

  DrainRequest drain;
  lo.on_finished = [&drain] { drain.Request("training done"); };
  absl::StatusOr<service::IterationBufferOptions> buffer_options = BufferOptions(tc);
  if (!buffer_options.ok()) return buffer_options.status();
  const service::IterationBufferOptions& bo = *buffer_options;
  service::IterationBuffer buffer(bo, (*learner)->iteration());
  service::WeightsPublisher publisher;
  service::TrainingLoop loop(lo, learner->get(), &buffer, &publisher);

  service::LearnerServiceOptions so;
  so.task = spec.name;
  static_cast<ChunkShape&>(so.shape) = shape;
  so.shape.envs = tc.envs();
  so.shape.num_stages = spec.num_stages;
  so.shape.max_steps = spec.max_steps;
  so.shape.reward_min = spec.reward_min;
  so.shape.reward_max = spec.reward_max;
  service::SetValueBounds(policy.norm_stats(), dehp::kSaneObsMargin, &so.shape);
  so.base_policy_crc32c = policy_crc;
  so.train_config = tc;
  so.gamma = (*learner)->ppo().gamma();
  so.heartbeat_seconds = absl::GetFlag(FLAGS_actor_timeout_s) / 4;
  std::random_device rd;
  so.learner_incarnation = (static_cast<uint64_t>(rd()) << 32) ^ rd() ^
                           static_cast<uint64_t>(absl::ToUnixNanos(absl::Now()));
  so.token = security->token;
  so.status_open = security->status_open;
  so.client_auth = security->client_auth;
  so.request_drain = [&drain](const std::string& reason) { drain.Request(reason); };
  service::LearnerService service(so, &buffer, &publisher, loop, &evaluations);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  const std::string host = absl::GetFlag(FLAGS_host);
  auto build_server = [&](int want_port, int* bound) {
    return BuildServer(host, want_port, security->credentials, &service, bound);
  };
  int port = 0;
  std::unique_ptr<grpc::Server> server = build_server(absl::GetFlag(FLAGS_port), &port);
  if (server == nullptr || port == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", host, ":", absl::GetFlag(FLAGS_port)));
  }
  absl::Mutex server_mu;  // guards `server` against the watchdog's rebuild
  absl::Status s =
      WriteFileAtomic((fs::path(out) / "learner.port").string(), absl::StrCat(port, "\n"));
  if (!s.ok()) return s;
  Log(LogLevel::kInfo,
      "dehp-learner: %s, %s mode%s, %s, listening on %s port %d, version %lld of %d\n",
      spec.name.c_str(), ModeName(tc.mode()),
      async ? absl::StrCat(" (max lag ", max_lag, ", ",
                           bo.chunks_per_iteration > 0
                               ? absl::StrCat(bo.chunks_per_iteration, " chunks per iteration")
                               : std::string("iterations sized as sync's"),
                           ")")
                  .c_str()
            : "",
      security->description.c_str(), host.c_str(), port,
      static_cast<long long>((*learner)->iteration()), tc.iterations());
  std::fflush(stdout);

  // Detached: it may still be blocked in read() when main returns.
  std::thread([&drain] {
    unsigned char sig = 0;
    while (read(g_signal_pipe[0], &sig, 1) != 1) {
    }
    drain.Request(sig == SIGINT ? "SIGINT" : "SIGTERM");
  }).detach();
  loop.Start();

  absl::Notification stop_watchdog;
  std::thread watchdog([&] {
    WatchListener(port, &server_mu, &server, build_server, &drain, &service, &stop_watchdog);
  });

  const std::string reason = drain.Await();
  Log(LogLevel::kInfo, "dehp-learner: draining (%s)\n", reason.c_str());
  std::fflush(stdout);
  stop_watchdog.Notify();
  watchdog.join();
  if (server != nullptr) server->GetHealthCheckService()->SetServingStatus(false);
  buffer.Close();
  loop.Join();
  s = loop.FinalCheckpoint();
  publisher.Close();
  publisher.AwaitAllFinished(absl::Seconds(3));
  if (server != nullptr) server->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(2)));
  if (!s.ok()) return s;
  Log(LogLevel::kInfo, "dehp-learner: stopped at version %lld\n",
      static_cast<long long>((*learner)->iteration()));
  return absl::OkStatus();
}

}  // namespace
}  // namespace dehp

int main(int argc, char** argv) {
  const std::string help =
      "usage: dehp-learner --policy=policy.ckpt --out=run/ [--task=point_insert] "
      "[--config=train.textproto]\n"
      "                    [--port=50051] [--actors=N] [--mode=sync|async]\n"
      "                    [--host=0.0.0.0 --token_file=F [--tls_cert=C --tls_key=K "
      "[--tls_client_ca=CA]]]\n\n"
      "Trains the DEHP head and critic from the chunk transitions dehp-actor processes stream\n"
      "to it, and pushes new head weights back. Restarted with the same --out it resumes from\n"
      "the newest valid checkpoint. `dehp status --learner=HOST:PORT` shows a running job.\n"
      "Without credentials it listens on loopback only (deploy/README.md, Security).";
  if (dehp::MaybePrintHelp(
          argc, argv, help,
          {{"The run", {"policy", "task", "config", "out", "fresh", "learner_threads"}},
           {"Actors and iterations",
            {"actors", "mode", "max_policy_lag", "chunks_per_iteration", "iteration_timeout_s",
             "actor_timeout_s"}},
           {"Network and security",
            {"host", "port", "token_file", "tls_cert", "tls_key", "tls_client_ca", "status_open",
             "insecure", "keepalive_s"}},
           {"Limits",
            {"max_actors", "max_buffered_chunks", "max_chunks_per_actor", "max_message_mb",
             "max_streams_per_connection", "max_connection_idle_s"}}},
          {"dehp_learner_main"})) {
    return 0;
  }
  absl::SetProgramUsageMessage(help);
  // --help lists this program's own flags (not only those of a file
  // named like the binary, absl's default).
  absl::FlagsUsageConfig usage;
  usage.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "dehp_learner_main");
  };
  usage.contains_helpshort_flags = usage.contains_help_flags;
  absl::SetFlagsUsageConfig(usage);
  absl::ParseCommandLine(argc, argv);
  absl::Status s = dehp::InstallSignalHandlers();
  if (s.ok()) s = dehp::Run();
  if (!s.ok()) {
    dehp::Log(dehp::LogLevel::kError, "dehp-learner: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  return 0;
}

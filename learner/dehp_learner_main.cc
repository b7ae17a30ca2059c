// dehp-learner: the distributed DEHP learner. Serves dehp.v1.Learner over
// gRPC; actors (dehp-actor) register, stream chunk transitions and receive
// head weights. In sync mode every iteration learns only from chunks of the
// current head version. SIGTERM / SIGINT / the Shutdown RPC drain: stop
// ingesting, finish the iteration being learned, checkpoint, exit 0.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/crc32c.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/metrics_file.h"
#include "common/text_config.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "learner/dehp_learner.h"
#include "learner/service/checkpoint_dir.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/learner_service.h"
#include "learner/service/sync_training_loop.h"
#include "learner/service/weights_publisher.h"

ABSL_FLAG(std::string, host, "0.0.0.0", "address to listen on");
ABSL_FLAG(int, port, 50051, "port to listen on (0 = any free port, written to <out>/learner.port)");
ABSL_FLAG(std::string, policy, "", "frozen base policy checkpoint (dehp pretrain)");
ABSL_FLAG(std::string, task, "point_insert", "task name or a TaskConfig .textproto file");
ABSL_FLAG(std::string, config, "", "TrainConfig textproto (every field has a default)");
ABSL_FLAG(std::string, out, "", "run directory: metrics.jsonl, ckpt-NNNNNN.ckpt, head.ckpt");
ABSL_FLAG(int, actors, 0,
          "actors whose complete iteration an iteration waits for (0 = every registered actor)");
ABSL_FLAG(std::string, mode, "sync", "sync (strictly on-policy); async is not implemented yet");
ABSL_FLAG(int64_t, chunks_per_iteration, 0,
          "learn once this many current-version chunks are buffered (0 = whole iterations)");
ABSL_FLAG(int64_t, max_buffered_chunks, 1 << 20, "buffer bound; reading stops while full");
ABSL_FLAG(int, max_message_mb, 64, "largest gRPC message, MiB");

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

absl::Status Run() {
  namespace fs = std::filesystem;
  const std::string out = absl::GetFlag(FLAGS_out);
  const std::string policy_path = absl::GetFlag(FLAGS_policy);
  if (out.empty() || policy_path.empty()) {
    return absl::InvalidArgumentError("--policy=FILE and --out=DIR are required");
  }
  if (absl::GetFlag(FLAGS_mode) != "sync") {
    return absl::UnimplementedError(
        absl::StrCat("--mode=", absl::GetFlag(FLAGS_mode), ": only sync is implemented"));
  }
  v1::TrainConfig tc;
  if (!absl::GetFlag(FLAGS_config).empty()) {
    absl::Status s = LoadTextConfig(absl::GetFlag(FLAGS_config), &tc);
    if (!s.ok()) return s;
  }
  tc = ResolveTrainConfig(tc);

  absl::StatusOr<v1::TaskConfig> task_config = actor::ParseTaskArgument(absl::GetFlag(FLAGS_task));
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded = actor::LoadTaskAndPolicy(*task_config, policy_path);
  if (!loaded.ok()) return loaded.status();
  const actor::Task& task = *loaded->task;
  const diffusion::DiffusionPolicy& policy = *loaded->policy;
  const actor::TaskSpec& spec = task.spec();
  const uint32_t policy_crc = loaded->policy_crc32c;

  absl::StatusOr<std::unique_ptr<DehpLearner>> learner = DehpLearner::Create(
      LearnerSpecFor(spec.obs_dim, spec.action_dim, spec.horizon, tc), policy.obs_normalizer());
  if (!learner.ok()) return learner.status();

  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat("cannot create '", out, "'"));
  service::SyncTrainingLoopOptions lo;
  lo.train_config = tc;
  lo.out_dir = out;
  lo.base_policy_crc32c = policy_crc;
  lo.task = spec.name;
  // A restarted learner continues from the newest readable checkpoint.
  {
    service::CheckpointDir dir(out, tc.keep_checkpoints());
    std::string from;
    absl::StatusOr<v1::LearnerCheckpoint> c = dir.Newest(&from);
    if (c.ok()) {
      if (c->base_policy_crc32c() != policy_crc || c->task() != spec.name) {
        return absl::FailedPreconditionError(absl::StrCat(
            from, " was trained on another base policy or task than '", policy_path, "'"));
      }
      absl::Status s = (*learner)->Restore(*c, from);
      if (!s.ok()) return s;
      lo.env_steps = c->env_steps();
      lo.chunks = c->chunks();
      // Iterations logged after this checkpoint are learned again: drop them.
      s = TruncateMetricsFile((fs::path(out) / "metrics.jsonl").string(), c->iteration() - 1,
                              /*csv=*/false);
      if (!s.ok()) return s;
      std::printf("dehp-learner: resumed from %s at version %lld\n", from.c_str(),
                  static_cast<long long>(c->iteration()));
    } else if (!absl::IsNotFound(c.status())) {
      return c.status();
    }
  }

  DrainRequest drain;
  lo.on_finished = [&drain] { drain.Request("training done"); };
  service::IterationBufferOptions bo;
  bo.expected_actors = absl::GetFlag(FLAGS_actors);
  bo.chunks_per_iteration = absl::GetFlag(FLAGS_chunks_per_iteration);
  bo.max_chunks = absl::GetFlag(FLAGS_max_buffered_chunks);
  bo.envs_per_actor = tc.envs();
  service::IterationBuffer buffer(bo, (*learner)->iteration());
  service::WeightsPublisher publisher;
  service::SyncTrainingLoop loop(lo, learner->get(), &buffer, &publisher);

  service::LearnerServiceOptions so;
  so.task = spec.name;
  so.shape = {spec.obs_dim, spec.action_dim, spec.horizon, tc.envs()};
  so.base_policy_crc32c = policy_crc;
  so.train_config = tc;
  so.gamma = (*learner)->ppo().gamma();
  so.mode = "sync";
  so.request_drain = [&drain](const std::string& reason) { drain.Request(reason); };
  service::LearnerService service(so, &buffer, &publisher, &loop);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  int port = 0;
  const std::string address =
      absl::StrCat(absl::GetFlag(FLAGS_host), ":", absl::GetFlag(FLAGS_port));
  builder.AddListeningPort(address, grpc::InsecureServerCredentials(), &port);
  // Without this a second learner on a busy port would start silently.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  const int max_bytes = absl::GetFlag(FLAGS_max_message_mb) << 20;
  builder.SetMaxReceiveMessageSize(max_bytes);
  builder.SetMaxSendMessageSize(max_bytes);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", address));
  }
  absl::Status s =
      WriteFileAtomic((fs::path(out) / "learner.port").string(), absl::StrCat(port, "\n"));
  if (!s.ok()) return s;
  std::printf("dehp-learner: %s, sync mode, listening on port %d, version %lld of %d\n",
              spec.name.c_str(), port, static_cast<long long>((*learner)->iteration()),
              tc.iterations());
  std::fflush(stdout);

  // Detached: it may still be blocked in read() when main returns.
  std::thread([&drain] {
    unsigned char sig = 0;
    while (read(g_signal_pipe[0], &sig, 1) != 1) {
    }
    drain.Request(sig == SIGINT ? "SIGINT" : "SIGTERM");
  }).detach();
  loop.Start();

  const std::string reason = drain.Await();
  std::printf("dehp-learner: draining (%s)\n", reason.c_str());
  std::fflush(stdout);
  server->GetHealthCheckService()->SetServingStatus(false);
  buffer.Close();
  loop.Join();
  s = loop.FinalCheckpoint();
  publisher.Close();
  publisher.AwaitAllFinished(absl::Seconds(3));
  server->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(2)));
  if (!s.ok()) return s;
  std::printf("dehp-learner: stopped at version %lld\n",
              static_cast<long long>((*learner)->iteration()));
  return absl::OkStatus();
}

}  // namespace
}  // namespace dehp

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "dehp-learner --policy=policy.ckpt --out=run/ [--task=point_insert] "
      "[--config=train.textproto]"
      " [--port=50051] [--actors=N]");
  absl::ParseCommandLine(argc, argv);
  absl::Status s = dehp::InstallSignalHandlers();
  if (s.ok()) s = dehp::Run();
  if (!s.ok()) {
    std::fprintf(stderr, "dehp-learner: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  return 0;
}

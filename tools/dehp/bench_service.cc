// dehp bench service: the gRPC service's costs, measured in this process on
// loopback with synthetic actors: ingest rate (chunk transitions/s through
// validation, decoding and the buffer, for 1..K concurrent actor streams),
// bytes per transition on the wire, and head-weight push latency (publish
// to arrival at K subscribers, p50/p99). The learner's PPO work is not part
// of it (a drain thread takes and discards iterations).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "actor/client/iteration_collector.h"
#include "actor/client/learner_client.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/rng.h"
#include "common/text_config.h"
#include "common/thread_pool.h"
#include "grpcpp/grpcpp.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/learner_service.h"
#include "learner/service/weights_publisher.h"
#include "tools/dehp/bench_record.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/task_flags.h"

ABSL_FLAG(std::string, streams, "1,2,4", "bench service: concurrent actor streams to measure");

namespace dehp::cli {
namespace {

// A task's name and chunk shape.
struct Shape : ChunkShape {
  std::string task;
};

// The transition shapes of these tasks, from the tasks themselves.
absl::StatusOr<std::vector<Shape>> TaskShapes(const std::vector<std::string>& names) {
  std::vector<Shape> out;
  for (const std::string& name : names) {
    absl::StatusOr<v1::TaskConfig> config = actor::ParseTaskArgument(name);
    if (!config.ok()) return config.status();
    absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(*config);
    if (!task.ok()) return task.status();
    const actor::TaskSpec& spec = (*task)->spec();
    Shape s;
    static_cast<ChunkShape&>(s) = spec;
    s.task = spec.name;
    out.push_back(s);
  }
  return out;
}

v1::TransitionBatch SyntheticBatch(const Shape& s, const std::string& actor, int n, Rng* rng) {
  v1::TransitionBatch b;
  b.set_actor_id(actor);
  b.set_incarnation_id(1);
  for (int k = 0; k < n; ++k) {
    v1::ChunkTransitionProto* t = b.add_transitions();
    t->set_env_id(k % 64);
    t->set_episode_id(k / 64);
    t->set_chunk_index(k);
    t->set_t_start(4 * k);
    for (int j = 0; j < s.obs_dim; ++j) t->add_obs(static_cast<float>(2 * rng->Uniform() - 1));
    for (int j = 0; j < s.chunk_size(); ++j) {
      t->add_chunk(static_cast<float>(2 * rng->Uniform() - 1));
    }
    const int h = 1 + k % s.horizon;
    t->set_h(h);
    t->set_executed(h);
    t->set_logp_old(-2.0);
    t->set_reward_disc(0.0);
    t->set_stages_done(0);
    for (int j = 0; j < s.obs_dim; ++j) t->add_next_obs(static_cast<float>(2 * rng->Uniform() - 1));
    t->set_policy_version(0);
  }
  return b;
}

// A learner service without learning, on a loopback port.
class IngestServer {
 public:
  explicit IngestServer(const Shape& s) {
    service::IterationBufferOptions bo;
    bo.async = true;
    bo.max_policy_lag = 1 << 20;
    bo.chunks_per_iteration = 8192;
    bo.max_chunks = 1 << 16;
    bo.envs_per_actor = 64;
    buffer_ = std::make_unique<service::IterationBuffer>(bo, 0);
    service::LearnerServiceOptions so;
    so.task = s.task;
    static_cast<ChunkShape&>(so.shape) = s;
    so.shape.envs = 64;
    v1::TrainConfig tc;
    tc.set_mode(v1::TrainConfig::ASYNC);
    so.train_config = ResolveTrainConfig(tc);
    so.gamma = 0.99;
    so.request_drain = [](const std::string&) {};
    service_ =
        std::make_unique<service::LearnerService>(so, buffer_.get(), &publisher_, no_learning_);
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.SetMaxReceiveMessageSize(64 << 20);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    drain_ = std::thread([this] {
      service::Iteration it;
      while (!buffer_->closed()) {
        if (buffer_->TakeIteration(absl::Milliseconds(50), &it)) {
          taken_ += static_cast<int64_t>(it.transitions.size());
        }
      }
    });
  }
  ~IngestServer() {
    buffer_->Close();
    drain_.join();
    publisher_.Close();
    server_->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(1)));
  }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  bool ok() const { return server_ != nullptr && port_ != 0; }
  service::WeightsPublisher* publisher() { return &publisher_; }

 private:
  std::unique_ptr<service::IterationBuffer> buffer_;
  service::WeightsPublisher publisher_;
  // Ingest only: no learning fields in GetStatus.
  struct NoLearning : service::StatusSource {
    void FillStatus(v1::LearnerStatus*) const override {}
  } no_learning_;
  std::unique_ptr<service::LearnerService> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::thread drain_;
  std::atomic<int64_t> taken_{0};
};

// Separate channels (and TCP connections) per actor, as separate processes
// would have.
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& target, int k) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(64 << 20);
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetInt("dehp.bench_channel", k);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
}

// Transitions per second accepted over `seconds` from `streams` actors.
double Ingest(const Shape& s, int streams, int batch, double seconds) {
  IngestServer server(s);
  if (!server.ok()) return -1;
  std::atomic<int64_t> total{0};
  std::atomic<bool> failed{false};
  const absl::Time start = absl::Now() + absl::Milliseconds(300);  // after every Register
  const absl::Time end = start + absl::Seconds(seconds);
  std::vector<std::thread> threads;
  for (int k = 0; k < streams; ++k) {
    threads.emplace_back([&, k] {
      auto stub = v1::Learner::NewStub(OwnChannel(server.address(), k));
      const std::string id = absl::StrCat("bench-", k);
      v1::RegisterRequest req;
      req.set_actor_id(id);
      req.set_incarnation_id(1);
      req.set_task(s.task);
      *req.mutable_shape() = ToProto(s);
      if (!actor::Register(stub.get(), req, absl::Seconds(5)).ok()) {
        failed = true;
        return;
      }
      Rng rng(9, k);
      v1::TransitionBatch b = SyntheticBatch(s, id, batch, &rng);
      actor::TransitionStream stream(stub.get());
      uint64_t seq = 0;
      int64_t mine = 0;
      while (absl::Now() < end) {
        b.set_sequence(++seq);
        absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(b);
        if (!ack.ok()) {
          failed = true;
          return;
        }
        if (absl::Now() >= start) mine += ack->accepted();
      }
      total += mine;
    });
  }
  for (std::thread& t : threads) t.join();
  if (failed) return -1;
  return static_cast<double>(total) / seconds;
}

struct Latency {
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
  size_t bytes = 0;
};

// Publish `versions` head-weight versions (10 ms apart) to `subscribers`.
Latency WeightPush(const Shape& s, int subscribers, int versions) {
  IngestServer server(s);
  const v1::TrainConfig tc = ResolveTrainConfig(v1::TrainConfig());
  auto head = ExecutionHorizonHead<float>::Create(s, tc.head());
  Latency out;
  if (!server.ok() || !head.ok()) return out;
  Rng init(1, 1);
  (*head)->Initialize(&init);
  std::vector<absl::Time> published(versions + 1, absl::InfiniteFuture());
  absl::Mutex mu;
  std::vector<double> ms;
  auto make = [&](int v) {
    auto w = std::make_shared<v1::HeadWeights>();
    w->set_version(v);
    diffusion::ExportTensors((*head)->parameters(), w->mutable_head());
    return w;
  };
  out.bytes = make(0)->ByteSizeLong();
  server.publisher()->Publish(make(0));
  std::atomic<int> ready{0};
  std::vector<std::thread> subs;
  for (int k = 0; k < subscribers; ++k) {
    subs.emplace_back([&, k] {
      auto stub = v1::Learner::NewStub(OwnChannel(server.address(), 100 + k));
      actor::WeightsSubscription sub(stub.get(), absl::StrCat("sub-", k));
      if (!sub.Await(0, absl::Seconds(5)).ok()) return;
      ++ready;
      for (int v = 1; v <= versions; ++v) {
        absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = sub.Await(v, absl::Seconds(5));
        const absl::Time now = absl::Now();
        if (!w.ok()) return;
        absl::MutexLock lock(&mu);
        if ((*w)->version() == v) ms.push_back(absl::ToDoubleMilliseconds(now - published[v]));
      }
    });
  }
  const absl::Time wait_end = absl::Now() + absl::Seconds(10);
  while (ready < subscribers && absl::Now() < wait_end) absl::SleepFor(absl::Milliseconds(10));
  for (int v = 1; v <= versions; ++v) {
    auto w = make(v);
    {
      absl::MutexLock lock(&mu);
      published[v] = absl::Now();
    }
    server.publisher()->Publish(std::move(w));
    absl::SleepFor(absl::Milliseconds(10));
  }
  for (std::thread& t : subs) t.join();
  if (ms.empty()) return out;
  std::sort(ms.begin(), ms.end());
  out.p50_ms = ms[ms.size() / 2];
  out.p99_ms = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  out.max_ms = ms.back();
  return out;
}

}  // namespace

absl::Status RunServiceBench() {
  std::vector<int> streams;
  for (absl::string_view v : absl::StrSplit(absl::GetFlag(FLAGS_streams), ',', absl::SkipEmpty())) {
    int n = 0;
    if (!absl::SimpleAtoi(v, &n) || n < 1 || n > 64) {
      return absl::InvalidArgumentError(absl::StrCat("--streams: bad entry '", v, "'"));
    }
    streams.push_back(n);
  }
  const int batch = absl::GetFlag(FLAGS_batch) > 0 ? absl::GetFlag(FLAGS_batch) : 256;
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 3.0;
  std::printf(
      "bench service: loopback gRPC in this process, %d transitions per batch, %.1f s per "
      "point, %u hardware threads\n\n",
      batch, seconds, std::thread::hardware_concurrency());
  std::printf("%-16s %8s %14s %16s %12s\n", "task", "streams", "transitions/s", "vs 100k target",
              "bytes/trans");
  absl::StatusOr<std::vector<Shape>> shapes = TaskShapes({"point_insert", "multi_insertion"});
  if (!shapes.ok()) return shapes.status();
  for (const Shape& s : *shapes) {
    Rng rng(3, 3);
    const size_t bytes = SyntheticBatch(s, "bench-0", batch, &rng).ByteSizeLong();
    for (int n : streams) {
      const double rate = Ingest(s, n, batch, seconds);
      if (rate < 0) return absl::InternalError("ingest benchmark: a synthetic actor failed");
      BenchRecord::Get().Add(absl::StrCat("service/", s.task, "/streams", n, "/transitions_per_s"),
                             rate, "transitions/s");
      std::printf("%-16s %8d %14.0f %15.2fx %12.1f\n", s.task.c_str(), n, rate, rate / 1e5,
                  static_cast<double>(bytes) / batch);
      std::fflush(stdout);
    }
  }
  std::printf(
      "\nbytes/trans: serialized TransitionBatch / transitions (HTTP/2 and TCP framing "
      "excluded)\n\n");
  std::printf("%-16s %12s %12s %10s %10s %10s\n", "weight push", "subscribers", "bytes", "p50 ms",
              "p99 ms", "max ms");
  for (const Shape& s : *shapes) {
    for (int n : {1, 4}) {
      const Latency l = WeightPush(s, n, 200);
      const std::string key = absl::StrCat("service/", s.task, "/push", n);
      BenchRecord::Get().Add(key + "/p50_ms", l.p50_ms, "ms");
      BenchRecord::Get().Add(key + "/p99_ms", l.p99_ms, "ms");
      std::printf("%-16s %12d %12zu %10.3f %10.3f %10.3f\n", s.task.c_str(), n, l.bytes, l.p50_ms,
                  l.p99_ms, l.max_ms);
      std::fflush(stdout);
    }
  }
  return absl::OkStatus();
}

absl::Status RunRolloutBench() {
  // The simulation-only limit of an actor: its iteration collection (envs,
  // base policy, a freshly initialised head) without any service.
  absl::StatusOr<v1::TaskConfig> config = TaskConfigFromFlags();
  if (!config.ok()) return config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded =
      actor::LoadTaskAndPolicy(*config, absl::GetFlag(FLAGS_policy));
  if (!loaded.ok()) return loaded.status();
  absl::StatusOr<v1::TrainConfig> loaded_config = LoadTrainConfig(absl::GetFlag(FLAGS_config));
  if (!loaded_config.ok()) return loaded_config.status();
  const v1::TrainConfig tc = *loaded_config;
  const actor::TaskSpec& spec = loaded->task->spec();
  auto head = ExecutionHorizonHead<float>::Create(spec, tc.head());
  if (!head.ok()) return head.status();
  Rng init(tc.seed(), 11);
  (*head)->Initialize(&init);
  const int threads = std::max(1, absl::GetFlag(FLAGS_threads));
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 20.0;
  ThreadPool pool(threads);
  actor::HeadHorizon horizon(head->get(), false);
  int64_t steps = 0;
  int iterations = 0;
  const absl::Time start = absl::Now();
  while (absl::Now() - start < absl::Seconds(seconds)) {
    actor::CollectOptions co;
    co.envs = tc.envs();
    co.steps_per_env = tc.steps_per_env();
    co.seed = actor::ActorIterationSeed(tc.seed(), "bench", iterations);
    co.gamma = 0.99;
    steps += actor::CollectIteration(*loaded->task, *loaded->policy, &horizon, &pool, co)
                 .tally.env_steps;
    ++iterations;
  }
  const double dt = absl::ToDoubleSeconds(absl::Now() - start);
  BenchRecord::Get().Add(
      absl::StrCat("rollout/", spec.name, "/threads", threads, "/env_steps_per_s"),
      static_cast<double>(steps) / dt, "env steps/s");
  std::printf(
      "bench rollout: %s, %d thread(s), %d envs x %d steps: %d iterations, %.0f env "
      "steps/s\n",
      spec.name.c_str(), threads, tc.envs(), tc.steps_per_env(), iterations,
      static_cast<double>(steps) / dt);
  return absl::OkStatus();
}

}  // namespace dehp::cli

// `dehp bench load`: one real dehp-learner (async mode, learning) on loopback
// against N actor processes that send recorded real transitions at a set
// rate (issue 17, item 4). The transitions are recorded once, in this
// process, from the task's envs with the base policy and a fresh head; each
// load actor (`dehp bench load-actor`, a child of this process) replays them
// with its own sequence numbers, stamped with the newest head version it has,
// and subscribes to the weights like a real actor. Measured per N: the
// learner's sustained ingest (accepted chunks/s), what it learns meanwhile
// (iterations/s, learned chunks/s, the lag histogram), weight-push latency
// (publish to arrival, same clock), ack round trips and the learner's RSS.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/declare.h"
#include "absl/flags/flag.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "actor/client/iteration_collector.h"
#include "actor/client/learner_client.h"
#include "actor/run_setup.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/dehp/train_config.h"
#include "common/dehp/transition_codec.h"
#include "common/file_io.h"
#include "common/rng.h"
#include "common/thread_pool.h"
#include "google/protobuf/text_format.h"
#include "tools/dehp/bench_record.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/supervisor.h"
#include "tools/dehp/task_flags.h"

ABSL_FLAG(std::string, load_actors, "16,32,64", "bench load: numbers of actor processes");
ABSL_FLAG(double, rate, 100, "bench load: chunks per second each load actor offers");
ABSL_DECLARE_FLAG(std::string, learner);

namespace dehp::cli {
namespace {

namespace fs = std::filesystem;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

// A process's peak resident memory (VmHWM), MB; 0 when unreadable.
double PeakRssMb(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  for (std::string line; std::getline(in, line);) {
    double kb = 0;
    if (line.rfind("VmHWM:", 0) == 0 &&
        absl::SimpleAtod(absl::StripSuffix(absl::StripAsciiWhitespace(line.substr(6)), " kB"),
                         &kb)) {
      return kb / 1024;
    }
  }
  return 0.0;
}

}  // namespace

// A load actor (a child of `dehp bench load`): reads DIR/register.bin and
// DIR/transitions.bin, registers as load-<seed>, sends batches of --batch
// chunks at --rate chunks/s for --seconds, and writes DIR/actor-<seed>.txt:
// "accepted stale sent_batches" then one push latency (ms) per line prefixed
// "w", one ack round trip (ms) per line prefixed "a".
absl::Status RunLoadActor() {
  const std::string dir = absl::GetFlag(FLAGS_dir);
  const uint64_t index = absl::GetFlag(FLAGS_seed);
  absl::StatusOr<std::string> reg_bytes = ReadFile(dir + "/register.bin");
  if (!reg_bytes.ok()) return reg_bytes.status();
  absl::StatusOr<std::string> batch_bytes = ReadFile(dir + "/transitions.bin");
  if (!batch_bytes.ok()) return batch_bytes.status();
  v1::RegisterRequest req;
  v1::TransitionBatch recorded;
  if (!req.ParseFromString(*reg_bytes) || !recorded.ParseFromString(*batch_bytes) ||
      recorded.transitions_size() == 0) {
    return absl::DataLossError(absl::StrCat(dir, ": unreadable recording"));
  }
  const std::string id = absl::StrCat("load-", index);
  req.set_actor_id(id);
  req.set_incarnation_id((absl::ToUnixNanos(absl::Now()) << 8) ^ index);
  auto channel = actor::MakeLearnerChannel(absl::GetFlag(FLAGS_learner), 64);
  auto stub = v1::Learner::NewStub(channel);
  absl::StatusOr<v1::RegisterResponse> reg = actor::Register(stub.get(), req, absl::Seconds(30));
  if (!reg.ok()) return reg.status();

  std::vector<double> push_ms, ack_ms;
  std::atomic<int64_t> version{reg->version()};
  std::atomic<bool> stop{false};
  actor::WeightsSubscription sub(stub.get(), id);
  std::thread watcher([&] {
    int64_t next = version.load();
    while (!stop.load()) {
      absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w =
          sub.Await(next, absl::Milliseconds(200));
      if (!w.ok()) continue;
      const double ms =
          static_cast<double>(absl::ToUnixMicros(absl::Now()) - (*w)->published_unix_micros()) /
          1000.0;
      if ((*w)->published_unix_micros() > 0 && (*w)->version() > 0) push_ms.push_back(ms);
      version = (*w)->version();
      next = (*w)->version() + 1;
    }
  });

  const int batch = std::max(1, absl::GetFlag(FLAGS_batch) > 0 ? absl::GetFlag(FLAGS_batch) : 64);
  const double rate = std::max(1.0, absl::GetFlag(FLAGS_rate));
  const absl::Duration period = absl::Seconds(batch / rate);
  const absl::Time end = absl::Now() + absl::Seconds(absl::GetFlag(FLAGS_seconds));
  actor::TransitionStream stream(stub.get());
  int64_t accepted = 0, stale = 0, sent = 0;
  uint64_t sequence = 0;
  int offset = static_cast<int>(index * 97 % recorded.transitions_size());
  absl::Time next_send = absl::Now();
  absl::Status status;
  v1::TransitionBatch b;
  b.set_actor_id(id);
  b.set_incarnation_id(req.incarnation_id());
  while (absl::Now() < end) {
    b.clear_transitions();
    const int64_t v = version.load();
    for (int k = 0; k < batch; ++k) {
      v1::ChunkTransitionProto* t = b.add_transitions();
      *t = recorded.transitions(offset);
      t->set_policy_version(v);
      offset = (offset + 1) % recorded.transitions_size();
    }
    b.set_sequence(++sequence);
    const absl::Time sent_at = absl::Now();
    absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(b);
    if (!ack.ok()) {
      status = ack.status();
      break;
    }
    ack_ms.push_back(absl::ToDoubleMilliseconds(absl::Now() - sent_at));
    accepted += ack->accepted();
    stale += ack->stale();
    ++sent;
    next_send += period;
    const absl::Time now = absl::Now();
    if (next_send > now) {
      absl::SleepFor(next_send - now);
    } else if (now - next_send > absl::Seconds(1)) {
      next_send = now;  // behind by more than a second: do not burst to catch up
    }
  }
  stop = true;
  watcher.join();
  std::string out = absl::StrCat(accepted, " ", stale, " ", sent, "\n");
  for (double ms : push_ms) absl::StrAppend(&out, "w ", ms, "\n");
  for (double ms : ack_ms) absl::StrAppend(&out, "a ", ms, "\n");
  absl::Status w = WriteFileAtomic(absl::StrCat(dir, "/actor-", index, ".txt"), out);
  return status.ok() ? w : status;
}

absl::Status RunLoadBench() {
  std::vector<int> counts;
  for (absl::string_view v :
       absl::StrSplit(absl::GetFlag(FLAGS_load_actors), ',', absl::SkipEmpty())) {
    int n = 0;
    if (!absl::SimpleAtoi(v, &n) || n < 1 || n > 200) {
      return absl::InvalidArgumentError(
          absl::StrCat("--load_actors: bad entry '", v, "' (1..200)"));
    }
    counts.push_back(n);
  }
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 10.0;
  const double rate = absl::GetFlag(FLAGS_rate);
  if (!(rate > 0)) return absl::InvalidArgumentError("--rate must be > 0 chunks/s");
  const int batch = absl::GetFlag(FLAGS_batch) > 0 ? absl::GetFlag(FLAGS_batch) : 64;
  absl::StatusOr<v1::TaskConfig> task_config = TaskConfigFromFlags();
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded =
      actor::LoadTaskAndPolicy(*task_config, absl::GetFlag(FLAGS_policy));
  if (!loaded.ok()) return loaded.status();
  TrainConfigOverrides async;
  async.mode = "async";
  absl::StatusOr<v1::TrainConfig> loaded_config =
      LoadTrainConfig(absl::GetFlag(FLAGS_config), async);
  if (!loaded_config.ok()) return loaded_config.status();
  v1::TrainConfig tc = *loaded_config;
  tc.set_iterations(100000000);  // the learner runs until stopped
  tc.set_checkpoint_every(100000000);
  tc.set_eval_every(-1);
  const actor::TaskSpec& spec = loaded->task->spec();
  absl::StatusOr<std::string> learner_bin = FindBinary("", "dehp-learner", "learner");
  if (!learner_bin.ok()) return learner_bin.status();

  std::string dir = absl::GetFlag(FLAGS_dir);
  if (dir.empty()) dir = absl::StrCat(fs::temp_directory_path().string(), "/dehp-load-", getpid());
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(dir, ": ", ec.message()));

  // Record real transitions: one iteration of the run's envs, base policy
  // and a fresh head (the h distribution a run starts with).
  auto head = ExecutionHorizonHead<float>::Create(spec, tc.head());
  if (!head.ok()) return head.status();
  Rng init(tc.seed(), 11);
  (*head)->Initialize(&init);
  ThreadPool pool(1);
  actor::HeadHorizon horizon(head->get(), false);
  actor::CollectOptions co;
  co.envs = tc.envs();
  co.steps_per_env = tc.steps_per_env();
  co.seed = actor::ActorIterationSeed(tc.seed(), "load", 0);
  co.gamma = tc.ppo().gamma();
  const absl::Time rec_start = absl::Now();
  actor::CollectedIteration rec =
      actor::CollectIteration(*loaded->task, *loaded->policy, &horizon, &pool, co);
  const double rec_seconds = absl::ToDoubleSeconds(absl::Now() - rec_start);
  v1::TransitionBatch recorded;
  for (const ChunkTransition& t : rec.transitions)
    *recorded.add_transitions() = EncodeTransition(t);
  const double chunks_per_step =
      static_cast<double>(rec.transitions.size()) / static_cast<double>(rec.tally.env_steps);
  const double actor_steps_per_s = static_cast<double>(rec.tally.env_steps) / rec_seconds;
  v1::RegisterRequest req;
  req.set_task(spec.name);
  *req.mutable_shape() = ToProto(spec);
  req.set_base_policy_crc32c(loaded->policy_crc32c);
  std::string task_text, tc_text;
  google::protobuf::TextFormat::PrintToString(*task_config, &task_text);
  google::protobuf::TextFormat::PrintToString(tc, &tc_text);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"register.bin", req.SerializeAsString()},
           {"transitions.bin", recorded.SerializeAsString()},
           {"task.textproto", task_text},
           {"train.textproto", tc_text}}) {
    absl::Status s = WriteFileAtomic(dir + "/" + name, bytes);
    if (!s.ok()) return s;
  }
  std::printf(
      "bench load: %s, recorded %zu real transitions (%" PRId64
      " env steps, %.3f chunks per env step, one actor core %.0f env steps/s); load actors send "
      "%d-chunk batches at %.0f chunks/s each for %.0f s; async learner (max lag %d, %lld chunks "
      "per iteration, %d epochs)\n\n",
      spec.name.c_str(), rec.transitions.size(), rec.tally.env_steps, chunks_per_step,
      actor_steps_per_s, batch, rate, seconds, tc.max_policy_lag(),
      static_cast<long long>(tc.chunks_per_iteration()), tc.ppo().epochs());
  std::printf("%7s %11s %11s %9s %11s %15s %9s %9s %9s %9s\n", "actors", "offered/s", "accepted/s",
              "iters/s", "learned/s", "lag 0/1/2+ %", "push p50", "push p99", "ack p99", "RSS MB");
  std::fflush(stdout);

  for (int n : counts) {
    const std::string run = absl::StrCat(dir, "/run-", n);
    fs::remove_all(run, ec);
    Child learner;
    learner.name = "learner";
    learner.log = absl::StrCat(dir, "/learner-", n, ".log");
    learner.argv = {*learner_bin,
                    "--host=127.0.0.1",
                    "--port=0",
                    absl::StrCat("--policy=", absl::GetFlag(FLAGS_policy)),
                    absl::StrCat("--task=", dir, "/task.textproto"),
                    absl::StrCat("--config=", dir, "/train.textproto"),
                    absl::StrCat("--out=", run),
                    "--actors=0",
                    absl::StrCat("--max_actors=", std::max(256, n + 8))};
    absl::Status s = Spawn(&learner);
    if (!s.ok()) return s;
    std::string address;
    for (int i = 0; i < 600 && address.empty(); ++i) {
      absl::StatusOr<std::string> port = ReadFile(run + "/learner.port");
      if (port.ok() && !port->empty()) {
        address = absl::StrCat("127.0.0.1:", absl::StripAsciiWhitespace(*port));
      }
      int st = 0;
      if (Exited(&learner, &st)) {
        return absl::InternalError(
            absl::StrCat("dehp-learner exited (", Describe(st), "); see ", learner.log));
      }
      absl::SleepFor(absl::Milliseconds(50));
    }
    if (address.empty()) {
      Stop(&learner, SIGKILL, absl::Seconds(1));
      return absl::DeadlineExceededError(
          absl::StrCat("no learner.port in 30 s; see ", learner.log));
    }
    std::vector<Child> actors(n);
    for (int k = 0; k < n; ++k) {
      fs::remove(absl::StrCat(dir, "/actor-", k, ".txt"), ec);
      actors[k].name = absl::StrCat("load-", k);
      actors[k].log = absl::StrCat(dir, "/actors-", n, ".log");
      actors[k].argv = {"/proc/self/exe",
                        "bench",
                        "load-actor",
                        absl::StrCat("--learner=", address),
                        absl::StrCat("--dir=", dir),
                        absl::StrCat("--seed=", k),
                        absl::StrCat("--rate=", rate),
                        absl::StrCat("--batch=", batch),
                        absl::StrCat("--seconds=", seconds)};
      s = Spawn(&actors[k]);
      if (!s.ok()) return s;
    }
    auto stub = v1::Learner::NewStub(actor::MakeLearnerChannel(address, 64));
    // The window starts once every actor has registered and sent (2 s of
    // warm-up) and ends before the first ones stop.
    absl::SleepFor(absl::Seconds(std::min(2.0, seconds / 4)));
    absl::StatusOr<v1::LearnerStatus> a = actor::GetStatus(stub.get(), absl::Seconds(10));
    const absl::Time ta = absl::Now();
    absl::SleepFor(absl::Seconds(std::max(1.0, seconds - 2 * std::min(2.0, seconds / 4))));
    absl::StatusOr<v1::LearnerStatus> b = actor::GetStatus(stub.get(), absl::Seconds(10));
    const double window = absl::ToDoubleSeconds(absl::Now() - ta);
    const double hwm = PeakRssMb(learner.pid);
    int failed = 0;
    for (Child& c : actors) {
      int st = 0;
      const absl::Time deadline = absl::Now() + absl::Seconds(seconds + 60);
      while (!Exited(&c, &st) && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(20));
      if (c.pid > 0 && !Exited(&c, &st)) Stop(&c, SIGKILL, absl::Seconds(1));
      failed += !(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    Stop(&learner, SIGTERM, absl::Seconds(30));
    if (!a.ok() || !b.ok()) {
      return absl::InternalError(
          absl::StrCat("GetStatus failed: ", a.status().ToString(), " ", b.status().ToString()));
    }
    std::vector<double> push, ack;
    int64_t accepted = 0;
    for (int k = 0; k < n; ++k) {
      std::ifstream in(absl::StrCat(dir, "/actor-", k, ".txt"));
      int64_t acc = 0, st = 0, sent = 0;
      if (!(in >> acc >> st >> sent)) continue;
      accepted += acc;
      std::string tag;
      double ms = 0;
      while (in >> tag >> ms) (tag == "w" ? push : ack).push_back(ms);
    }
    const double learned = static_cast<double>(b->chunks() - a->chunks()) / window;
    const double iters = static_cast<double>(b->iteration() - a->iteration()) / window;
    // Ingest over the window from the learner's own counters.
    const double ingest =
        static_cast<double>((b->chunks() + b->buffered_chunks() + b->stale_chunks()) -
                            (a->chunks() + a->buffered_chunks() + a->stale_chunks())) /
        window;
    int64_t lag_total = 0, lag0 = 0, lag1 = 0;
    for (int i = 0; i < b->used_lag_histogram_size(); ++i) {
      const int64_t d = b->used_lag_histogram(i) -
                        (i < a->used_lag_histogram_size() ? a->used_lag_histogram(i) : 0);
      lag_total += d;
      if (i == 0) lag0 = d;
      if (i == 1) lag1 = d;
    }
    auto pct = [&](int64_t x) { return lag_total > 0 ? 100.0 * x / lag_total : 0.0; };
    const std::string lag =
        absl::StrFormat("%.0f/%.0f/%.0f", pct(lag0), pct(lag1), pct(lag_total - lag0 - lag1));
    std::printf("%7d %11.0f %11.0f %9.2f %11.0f %15s %8.1fms %8.1fms %8.1fms %9.0f%s\n", n,
                n * rate, ingest, iters, learned, lag.c_str(), Percentile(push, 0.5),
                Percentile(push, 0.99), Percentile(ack, 0.99), hwm,
                failed > 0 ? absl::StrCat("  (", failed, " actor(s) failed; see ", dir, "/actors-",
                                          n, ".log)")
                                 .c_str()
                           : "");
    std::fflush(stdout);
    const std::string key = absl::StrCat("load/", spec.name, "/actors", n);
    BenchRecord::Get().Add(key + "/offered_chunks_per_s", n * rate, "chunks/s");
    BenchRecord::Get().Add(key + "/ingest_chunks_per_s", ingest, "chunks/s");
    BenchRecord::Get().Add(key + "/acked_chunks_per_s", static_cast<double>(accepted) / seconds,
                           "chunks/s");
    BenchRecord::Get().Add(key + "/learned_chunks_per_s", learned, "chunks/s");
    BenchRecord::Get().Add(key + "/iterations_per_s", iters, "1/s");
    BenchRecord::Get().Add(key + "/push_p99_ms", Percentile(push, 0.99), "ms");
    BenchRecord::Get().Add(key + "/ack_p99_ms", Percentile(ack, 0.99), "ms");
    BenchRecord::Get().Add(key + "/learner_peak_rss_mb", hwm, "MB");
  }
  std::printf(
      "\nOne actor core makes %.0f chunks/s here (%.0f env steps/s x %.3f chunks per step): "
      "divide a row's learned/s by it for the actor cores one learner keeps up with.\n",
      actor_steps_per_s * chunks_per_step, actor_steps_per_s, chunks_per_step);
  BenchRecord::Get().Add(absl::StrCat("load/", spec.name, "/actor_core_chunks_per_s"),
                         actor_steps_per_s * chunks_per_step, "chunks/s");
  return absl::OkStatus();
}

}  // namespace dehp::cli

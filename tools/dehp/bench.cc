// dehp bench policy: DDIM-5 chunk sampling and pretraining throughput of our
// Eigen/OpenBLAS implementation against the PyTorch reference, single-
// threaded, with the machine's sgemm rate measured in the same run.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/diffusion_trainer.h"
#include "common/nn/gemm.h"
#include "common/nn/packed_matrix.h"
#include "common/text_config.h"
#include "tools/dehp/bench_record.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"

ABSL_FLAG(std::string, batches, "1,16,64,256", "bench: sampling batch sizes");
ABSL_FLAG(std::string, configs, "configs/policy_1024x3.textproto,configs/policy_512x3.textproto",
          "bench: policy configs to measure");
ABSL_FLAG(std::string, torch, "auto", "bench: auto (run if /usr/bin/python3 has torch) | off");
ABSL_FLAG(std::string, gemm, "auto", "bench: float GEMM backend: auto | eigen | blas");
ABSL_FLAG(std::string, packed_kernel, "auto",
          "bench: the sampler's small-batch kernel: auto | avx512 | avx2 | plain");
ABSL_FLAG(std::string, isa, "auto",
          "bench policy: auto (every side at its best) | avx2 (an AVX2-only machine emulated: "
          "our AVX2 kernel, OpenBLAS Haswell kernels, torch ATEN_CPU_CAPABILITY=avx2)");
ABSL_FLAG(int, rounds, 3,
          "bench policy: paired rounds per config (torch, sgemm, then ours, back to back); "
          "the table shows each figure's median over the rounds and the ratio's range, so "
          "that a load change on a shared machine shows as spread instead of as a ratio");
ABSL_FLAG(std::string, record, "",
          "bench: also write the run as a JSON record to this file (CPU model and flags, load "
          "average before and after, git commit, every figure); compare two with "
          "tools/bench/compare.py");

namespace dehp::cli {
namespace {

using nn::MatrixF;

// Runs fn until `seconds` have passed (after one warm-up call); calls/s.
template <typename Fn>
double CallsPerSecond(Fn fn, double seconds) {
  fn();
  int64_t n = 0;
  const absl::Time start = absl::Now();
  double elapsed = 0.0;
  do {
    fn();
    ++n;
    elapsed = absl::ToDoubleSeconds(absl::Now() - start);
  } while (elapsed < seconds);
  return n / elapsed;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double MinOf(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end());
}
double MaxOf(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

double SgemmGflops(double seconds) {
  const int n = 1024;
  MatrixF a = MatrixF::Random(n, n), b = MatrixF::Random(n, n), c(n, n);
  const double calls = CallsPerSecond(
      [&] { nn::Gemm<float>(nn::View(a), false, nn::View(b), false, 1.0f, 0.0f, &c); }, seconds);
  return calls * 2.0 * n * n * n / 1e9;
}

// Multiply-adds x2 that one DDIM chunk actually executes in our sampler (the
// cond encoder and its first-layer product once per chunk; time rows are
// cached per sampler).
double ExecutedFlopsPerChunk(const v1::DiffusionMlpConfig& m, int k) {
  const double w = m.mlp_dims(0);
  const ChunkShape shape = ChunkShapeOf(m);
  const double ha = shape.chunk_size();
  const double blocks = (m.mlp_dims_size() - 1) / 2;
  double once = 0.0;
  int prev = shape.obs_dim;
  for (int c : m.cond_mlp_dims()) {
    once += 2.0 * prev * c;
    prev = c;
  }
  once += 2.0 * prev * w;
  const double per_step = 2.0 * ha * w + blocks * 2.0 * (2.0 * w * w) + 2.0 * w * ha;
  return once + k * per_step;
}

std::string ConfigJson(const v1::DiffusionMlpConfig& m) {
  const ChunkShape shape = ChunkShapeOf(m);
  return absl::StrCat(
      "{\"obs_dim\": ", shape.obs_dim, ", \"action_dim\": ", shape.action_dim,
      ", \"horizon\": ", shape.horizon, ", \"time_dim\": ", m.time_dim(), ", \"mlp_dims\": [",
      absl::StrJoin(m.mlp_dims(), ", "), "], \"cond_mlp_dims\": ",
      m.cond_mlp_dims_size() ? absl::StrCat("[", absl::StrJoin(m.cond_mlp_dims(), ", "), "]")
                             : std::string("null"),
      ", \"use_layernorm\": ", m.use_layernorm() ? "true" : "false", "}");
}

struct TorchResult {
  bool ok = false;
  std::string error;
  std::map<int, double> sample;  // batch -> chunks/s
  double train = 0.0;
};

// Pulls `"key": number` pairs out of the one-line JSON of bench_torch.py.
TorchResult ParseTorchJson(const std::string& text) {
  TorchResult r;
  const size_t s = text.find("\"sample\": {");
  const size_t t = text.find("\"train_samples_per_s\": ");
  if (s == std::string::npos || t == std::string::npos) {
    r.error = "unexpected output: " + text;
    return r;
  }
  const size_t end = text.find('}', s);
  for (absl::string_view kv : absl::StrSplit(text.substr(s + 11, end - s - 11), ',')) {
    std::vector<std::string> parts = absl::StrSplit(kv, ':');
    if (parts.size() != 2) continue;
    absl::string_view key = absl::StripAsciiWhitespace(parts[0]);
    key = absl::StripSuffix(absl::StripPrefix(key, "\""), "\"");
    int b;
    double v;
    if (absl::SimpleAtoi(key, &b) && absl::SimpleAtod(absl::StripAsciiWhitespace(parts[1]), &v)) {
      r.sample[b] = v;
    }
  }
  std::string tail = text.substr(t + 23);
  tail = tail.substr(0, tail.find_first_of(",}"));
  r.ok = absl::SimpleAtod(absl::StripAsciiWhitespace(tail), &r.train);
  if (!r.ok) r.error = "cannot parse train rate";
  return r;
}

TorchResult RunTorch(const v1::DiffusionMlpConfig& m, const std::string& batches, double seconds,
                     bool avx2) {
  // One thread for torch and for its BLAS; the AVX2-limiting variables are
  // already unset in this process (see Run), or set for all of it (--isa=avx2).
  const std::string cmd = absl::StrCat(
      avx2 ? "ATEN_CPU_CAPABILITY=avx2 " : "",
      "OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 /usr/bin/python3 tools/reference/bench_torch.py "
      "--config '",
      ConfigJson(m), "' --batches ", batches, " --seconds ", seconds, " 2>&1");
  TorchResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) {
    r.error = "cannot start python";
    return r;
  }
  std::string out;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  const int rc = ::pclose(p);
  if (rc != 0) {
    r.error = absl::StrCat("bench_torch.py failed: ", out);
    return r;
  }
  const size_t json = out.find("{\"torch_version\"");
  if (json == std::string::npos) {
    r.error = absl::StrCat("bench_torch.py printed no result: ", out);
    return r;
  }
  return ParseTorchJson(out.substr(json));
}

// OpenBLAS reads OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE at load time and they
// cap it at AVX2 kernels, so the bench re-executes itself without them; with
// --isa=avx2 (an AVX2 machine emulated) it re-executes with the cap instead.
void ReexecWithoutBlasLimits(char** argv_for_exec) {
  bool avx2 = false;
  for (char** a = argv_for_exec; *a != nullptr; ++a)
    avx2 = avx2 || std::strcmp(*a, "--isa=avx2") == 0;
  if (avx2) {
    const char* core = std::getenv("OPENBLAS_CORETYPE");
    if (core != nullptr && std::strcmp(core, "Haswell") == 0) return;
    ::setenv("OPENBLAS_CORETYPE", "Haswell", 1);
    std::fprintf(stderr, "bench: re-running with OPENBLAS_CORETYPE=Haswell (--isa=avx2)\n");
    ::execv("/proc/self/exe", argv_for_exec);
    std::perror("bench: execv");
    return;
  }
  if (std::getenv("OPENBLAS_CORETYPE") == nullptr && std::getenv("OPENBLAS_L2_SIZE") == nullptr) {
    return;
  }
  ::unsetenv("OPENBLAS_CORETYPE");
  ::unsetenv("OPENBLAS_L2_SIZE");
  std::fprintf(stderr, "bench: re-running with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset\n");
  ::execv("/proc/self/exe", argv_for_exec);
  std::perror("bench: execv");  // fall through and measure as is
}

absl::Status RunPolicyBench(const std::vector<std::string>& args);

absl::Status Run(const std::vector<std::string>& args) {
  BenchRecord::Get().Begin(absl::StrJoin(args, " "));
  absl::Status s;
  if (args.size() >= 2 && args[1] == "envs") {
    s = RunEnvBench();
  } else if (args.size() >= 2 && args[1] == "service") {
    s = RunServiceBench();
  } else if (args.size() >= 2 && args[1] == "rollout") {
    s = RunRolloutBench();
  } else if (args.size() >= 2 && args[1] == "learner") {
    s = RunLearnerBench();
  } else if (args.size() >= 2 && args[1] == "load") {
    s = RunLoadBench();
  } else if (args.size() >= 2 && args[1] == "load-actor") {
    return RunLoadActor();  // a child of `bench load`: no record
  } else {
    s = RunPolicyBench(args);
  }
  if (s.ok() && !absl::GetFlag(FLAGS_record).empty()) {
    s = BenchRecord::Get().Write(absl::GetFlag(FLAGS_record));
    if (s.ok()) std::printf("record: %s\n", absl::GetFlag(FLAGS_record).c_str());
  }
  return s;
}

absl::Status RunPolicyBench(const std::vector<std::string>& args) {
  if (args.size() < 2 || args[1] != "policy") {
    return absl::InvalidArgumentError(
        "usage: dehp bench policy|envs|service|rollout|learner|load [flags] (see dehp bench "
        "--help)");
  }
  const std::string gemm = absl::GetFlag(FLAGS_gemm);
  if (gemm == "eigen")
    nn::SetGemmBackend(nn::GemmBackend::kEigen);
  else if (gemm == "blas")
    nn::SetGemmBackend(nn::GemmBackend::kBlas);
  else if (gemm != "auto")
    return absl::InvalidArgumentError("--gemm must be auto, eigen or blas");
  const std::string isa = absl::GetFlag(FLAGS_isa);
  if (isa != "auto" && isa != "avx2")
    return absl::InvalidArgumentError("--isa must be auto or avx2");
  const bool avx2 = isa == "avx2";
  const std::string kernel_flag = absl::GetFlag(FLAGS_packed_kernel);
  nn::PackedKernel kernel = avx2 ? nn::PackedKernel::kAvx2 : nn::PackedKernel::kAuto;
  if (kernel_flag == "avx512") {
    kernel = nn::PackedKernel::kAvx512;
  } else if (kernel_flag == "avx2") {
    kernel = nn::PackedKernel::kAvx2;
  } else if (kernel_flag == "plain") {
    kernel = nn::PackedKernel::kPlain;
  } else if (kernel_flag != "auto") {
    return absl::InvalidArgumentError("--packed_kernel must be auto, avx512, avx2 or plain");
  }
  if (!nn::PackedMatrix::SetKernel(kernel)) {
    return absl::FailedPreconditionError(
        absl::StrCat("--packed_kernel=", kernel_flag, ": this CPU cannot run it (best: ",
                     nn::PackedKernelName(nn::PackedMatrix::BestKernel()), ")"));
  }
  const double seconds = absl::GetFlag(FLAGS_seconds) > 0 ? absl::GetFlag(FLAGS_seconds) : 2.0;
  std::vector<int> batches;
  for (absl::string_view b : absl::StrSplit(absl::GetFlag(FLAGS_batches), ',', absl::SkipEmpty())) {
    int v;
    if (!absl::SimpleAtoi(b, &v) || v < 1) {
      return absl::InvalidArgumentError(absl::StrCat("--batches: bad entry '", b, "'"));
    }
    batches.push_back(v);
  }
  const int rounds = absl::GetFlag(FLAGS_rounds);
  if (rounds < 1 || rounds > 20) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rounds must be 1 to 20 (paired torch/ours rounds), got ", rounds));
  }
  const bool want_torch = absl::GetFlag(FLAGS_torch) != "off" &&
                          std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;

  // The sgemm reference is measured in every round, beside the figures it scales.
  std::vector<double> all_sgemms;
  std::printf("single-thread sgemm 1024^3 reference: %s, measured in each round\n",
              nn::HaveBlas() && gemm != "eigen" ? "OpenBLAS" : "Eigen");
  if (avx2) {
    std::printf(
        "isa: avx2 (an AVX2 machine emulated: our AVX2 kernel, OpenBLAS Haswell kernels for "
        "sgemm and torch, torch ATEN_CPU_CAPABILITY=avx2)\n");
  }
  std::printf("backend: %s; sampler kernel: %s; %s\n\n", gemm.c_str(),
              nn::PackedKernelName(nn::PackedMatrix::ActiveKernel()),
              want_torch
                  ? "torch: /usr/bin/python3, torch.set_num_threads(1), OPENBLAS_NUM_THREADS=1"
                  : "torch: not measured");

  for (absl::string_view path :
       absl::StrSplit(absl::GetFlag(FLAGS_configs), ',', absl::SkipEmpty())) {
    v1::PolicySpec spec;
    absl::Status s = LoadTextConfig(std::string(path), &spec);
    if (!s.ok()) return s;
    v1::NormStats norm;
    const ChunkShape shape = ChunkShapeOf(spec.model());
    for (int i = 0; i < shape.obs_dim; ++i) {
      norm.add_obs_min(-1);
      norm.add_obs_max(1);
    }
    for (int i = 0; i < shape.action_dim; ++i) {
      norm.add_action_min(-1);
      norm.add_action_max(1);
    }
    absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
        diffusion::DiffusionPolicy::Create(spec.model(), spec.sampler(), norm);
    if (!policy.ok()) return policy.status();
    Rng init(1);
    (*policy)->model().InitializeDefault(&init);
    const v1::DiffusionMlpConfig& m = (*policy)->model().config();
    const int k = (*policy)->sampler_config().ddim_steps();
    const double flops = ExecutedFlopsPerChunk(m, k);

    std::map<int, MatrixF> obs;
    for (int b : batches) obs[b] = MatrixF::Random(b, shape.obs_dim);
    const int tb = 256;  // pretraining step: forward + backward + AdamW + EMA
    absl::StatusOr<std::unique_ptr<diffusion::DiffusionTrainer>> trainer =
        diffusion::DiffusionTrainer::Create(policy->get(), spec.pretrain());
    if (!trainer.ok()) return trainer.status();
    MatrixF obs_n = MatrixF::Random(tb, shape.obs_dim);
    MatrixF x0 = MatrixF::Random(tb, shape.chunk_size());
    Rng rng(3);

    // Paired rounds: torch, the sgemm reference and ours back to back, so each
    // round's ratios compare figures taken under the same load.
    std::map<int, std::vector<double>> ours, theirs, ratio, share;
    std::vector<double> sgemms, train, train_torch, train_ratio;
    bool torch_ok = want_torch;
    for (int r = 0; r < rounds; ++r) {
      TorchResult torch;
      if (torch_ok) torch = RunTorch(m, absl::GetFlag(FLAGS_batches), seconds, avx2);
      if (torch_ok && !torch.ok) {
        std::printf("torch failed: %s\n", torch.error.c_str());
        torch_ok = false;
      }
      const double sg = SgemmGflops(seconds);
      sgemms.push_back(sg);
      all_sgemms.push_back(sg);
      for (int b : batches) {
        diffusion::ChunkSampler sampler(policy->get());
        std::vector<Rng> rngs;
        for (int i = 0; i < b; ++i) rngs.emplace_back(7, i);
        MatrixF chunks;
        const double rate =
            b * CallsPerSecond([&] { sampler.SampleDdim(obs[b], absl::MakeSpan(rngs), &chunks); },
                               seconds);
        ours[b].push_back(rate);
        share[b].push_back(rate * flops / 1e9 / sg);
        const auto it = torch.sample.find(b);
        if (torch.ok && it != torch.sample.end()) {
          theirs[b].push_back(it->second);
          ratio[b].push_back(rate / it->second);
        }
      }
      train.push_back(tb * CallsPerSecond([&] { (*trainer)->Step(obs_n, x0, &rng); }, seconds));
      if (torch.ok) {
        train_torch.push_back(torch.train);
        train_ratio.push_back(train.back() / torch.train);
      }
    }

    std::printf("== %s: [%d]x%d, obs %d, action %d, H %d, DDIM-%d, %lld parameters\n",
                std::string(path).c_str(), m.mlp_dims(0), m.mlp_dims_size(), shape.obs_dim,
                shape.action_dim, shape.horizon, k,
                static_cast<long long>((*policy)->model().num_parameters()));
    std::printf(
        "   %d paired round(s) of %.1f s per figure: medians; sgemm %.1f GFLOP/s (%.1f-%.1f)\n",
        rounds, seconds, Median(sgemms), MinOf(sgemms), MaxOf(sgemms));
    if (want_torch && static_cast<int>(train_torch.size()) < rounds) {
      std::printf("   torch ran in %zu of the %d rounds: its medians and ratios are over those\n",
                  train_torch.size(), rounds);
    }
    const std::string pkey = absl::StrCat("policy/", path);
    BenchRecord::Get().Add(pkey + "/sgemm_1024_gflops", Median(sgemms), "GFLOP/s");
    std::printf("  %6s %14s %14s %8s %13s %10s %10s\n", "batch", "ours chunks/s", "torch chunks/s",
                "ratio", "ratio range", "GFLOP/s", "of sgemm");
    for (int b : batches) {
      const double rate = Median(ours[b]);
      const double gflops = rate * flops / 1e9;
      const std::string key = absl::StrCat(pkey, "/batch", b);
      BenchRecord::Get().Add(key + "/ours_chunks_per_s", rate, "chunks/s");
      BenchRecord::Get().Add(key + "/of_sgemm", Median(share[b]), "fraction");
      if (!ratio[b].empty()) {
        BenchRecord::Get().Add(key + "/torch_chunks_per_s", Median(theirs[b]), "chunks/s");
        BenchRecord::Get().Add(key + "/ratio_to_torch", Median(ratio[b]), "x");
        BenchRecord::Get().Add(key + "/ratio_to_torch_min", MinOf(ratio[b]), "x");
        BenchRecord::Get().Add(key + "/ratio_to_torch_max", MaxOf(ratio[b]), "x");
        std::printf("  %6d %14.1f %14.1f %8.2f %6.2f-%-6.2f %10.1f %9.0f%%\n", b, rate,
                    Median(theirs[b]), Median(ratio[b]), MinOf(ratio[b]), MaxOf(ratio[b]), gflops,
                    100.0 * Median(share[b]));
      } else {
        std::printf("  %6d %14.1f %14s %8s %13s %10.1f %9.0f%%\n", b, rate, "-", "-", "-", gflops,
                    100.0 * Median(share[b]));
      }
    }
    BenchRecord::Get().Add(pkey + "/train_samples_per_s", Median(train), "samples/s");
    if (!train_ratio.empty()) {
      BenchRecord::Get().Add(pkey + "/train_ratio_to_torch", Median(train_ratio), "x");
      std::printf(
          "  train step (batch %d): ours %.0f samples/s, torch %.0f samples/s, ratio %.2f "
          "(%.2f-%.2f)\n\n",
          tb, Median(train), Median(train_torch), Median(train_ratio), MinOf(train_ratio),
          MaxOf(train_ratio));
    } else {
      std::printf("  train step (batch %d): ours %.0f samples/s\n\n", tb, Median(train));
    }
  }
  // every round of every config: the figure earlier records carry under this name
  BenchRecord::Get().Add("policy/sgemm_1024_gflops", Median(all_sgemms), "GFLOP/s");
  return absl::OkStatus();
}

}  // namespace

const Command kBenchCommand = {
    "bench", "benchmarks: policy (vs PyTorch), envs (vs raw MuJoCo), service (gRPC costs)",
    "dehp bench envs [--tasks=point_insert,multi_insertion,bimanual_insertion] [--envs=8] "
    "[--seconds=2]\n"
    "  env control steps/s through the batched runner vs a raw mj_step loop on the same\n"
    "  model (same run), 1 -> 2 thread scaling, and the expert-driven cost per step.\n\n"
    "dehp bench policy [--configs=a.textproto,b.textproto] [--batches=1,16,64,256]\n"
    "                  [--seconds=2] [--torch=auto|off] [--gemm=auto|eigen|blas]\n"
    "                  [--packed_kernel=auto|avx512|avx2|plain] [--isa=auto|avx2]\n\n"
    "Single-threaded DDIM chunk sampling throughput (chunks/s) per batch size and the\n"
    "pretraining step rate (samples/s, batch 256), against tools/reference/bench_torch.py\n"
    "run in the same invocation with torch.set_num_threads(1), plus the machine's\n"
    "single-thread sgemm rate (1024^3). GFLOP/s counts the multiply-adds our sampler\n"
    "executes. OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are unset for the run (the bench\n"
    "re-executes itself). Run from the repository root. --isa=avx2 measures an AVX2-only\n"
    "machine on this one: our AVX2 + FMA kernel, OpenBLAS capped at its Haswell kernels\n"
    "(OPENBLAS_CORETYPE=Haswell) for the sgemm reference and torch, and torch with\n"
    "ATEN_CPU_CAPABILITY=avx2. --rounds=R pairs the sides R times per config (torch,\n"
    "sgemm, ours, back to back) and prints medians with the ratio's range over the rounds:\n"
    "on a shared machine a wide range says the load moved, not the code. For a record,\n"
    "pin it (`taskset -c 1 dehp bench policy ...`; torch inherits the pin).\n\n"
    "dehp bench service [--streams=1,2,4] [--batch=256] [--seconds=3]\n"
    "  the gRPC service on loopback with synthetic actors: chunk transitions/s ingested\n"
    "  (validated, decoded, buffered) per number of concurrent actor streams against the\n"
    "  100k/s target, bytes per transition on the wire, and head-weight push latency\n"
    "  (p50/p99 from Publish to arrival at 1 and 4 subscribers). tools/bench/service_e2e.sh\n"
    "  measures dehp train's end-to-end env steps/s against the batched runner alone.\n\n"
    "dehp bench learner [--threads=2] [--chunks=4714] [--shape=44,7,16] [--config=F]\n"
    "                   [--seconds=5]\n"
    "  the learner's PPO iteration (GAE, critic and head epochs; the config's PPO settings,\n"
    "  default configs/multi_insertion_train.textproto) on synthetic chunks of the given\n"
    "  shape, at 1 and at --threads learner threads: the data-parallel speed-up.\n\n"
    "dehp bench load --task=T --policy=P [--config=train.textproto] [--load_actors=16,32,64]\n"
    "                [--rate=100] [--batch=64] [--seconds=10] [--dir=WORK]\n"
    "  one real dehp-learner (async, learning) on loopback against N actor processes that\n"
    "  send recorded real transitions of the task (one iteration of the config's envs with\n"
    "  the base policy and a fresh head) at --rate chunks/s each: the learner's sustained\n"
    "  ingest and learning rate, the lag histogram of what it learned, weight-push p50/p99\n"
    "  (publish to arrival), ack round trips and its peak RSS, and how many chunks/s one\n"
    "  actor core makes, so that learned/s divided by it is the actor cores one learner\n"
    "  keeps up with. The load actors are `dehp bench load-actor --learner=ADDR --dir=WORK\n"
    "  --seed=K --rate=R --batch=B --seconds=S` children (internal).\n\n"
    "dehp bench rollout --task=T --policy=P [--config=train.textproto] [--threads=T]\n"
    "                   [--seconds=20]\n"
    "  env steps/s of an actor's iteration collection without any service (envs, base\n"
    "  policy and a freshly initialised head): the simulation-only limit.\n\n"
    "Every bench takes --record=FILE: a JSON record of the run (CPU model and SIMD flags,\n"
    "cores, load average before and after, git commit, command line, every figure by\n"
    "name). `tools/bench/compare.py A.json B.json` prints the ratios between two records.\n",
    &Run};

// Called from main() before flag parsing.
void MaybeReexecBench(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "bench") == 0) ReexecWithoutBlasLimits(argv);
}

}  // namespace dehp::cli

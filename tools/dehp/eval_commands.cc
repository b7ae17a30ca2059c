// dehp eval / dehp sweep: fixed-horizon (or trained-head) evaluation of a
// frozen base policy.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "actor/run_setup.h"
#include "actor/speed_cut_horizon.h"
#include "actor/stage_oracle.h"
#include "actor/strategies.h"
#include "actor/task.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "tools/dehp/command.h"
#include "tools/dehp/evaluate.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/head_file.h"
#include "tools/dehp/horizon_trace.h"
#include "tools/dehp/task_flags.h"
#include "tools/dehp/video.h"

ABSL_FLAG(int, ddim_steps, 0,
          "eval/sweep: sample with this many DDIM steps instead of the policy's own (0)");

ABSL_FLAG(std::string, binary_action, "",
          "eval/sweep: DIM:THRESHOLD, e.g. 6:-0.5: action component DIM of every sampled "
          "chunk becomes +1 above THRESHOLD, else -1, instead of the policy's own setting "
          "(sampler.binary_actions); 'none' makes every channel continuous");
ABSL_FLAG(std::string, oracle_radii_mm, "",
          "sweep: instead of fixed h, the two-phase oracle (h_near within R mm of the current "
          "target hole, h_far elsewhere, from the privileged state) for every (h_near, h_far) "
          "pair of --hs at each radius R of this list");
ABSL_FLAG(std::string, oracle, "",
          "eval: the two-phase oracle H_NEAR,H_FAR,RADIUS_MM instead of a fixed h (issue 13 "
          "item 4): h_near while the current peg is within RADIUS_MM of its hole");
ABSL_FLAG(std::string, strategy, "",
          "eval: a horizon strategy instead of --h: fixed, speed_cut, temporal_ensemble, "
          "similarity, entropy, queue, bid (issue 14), or the diagnostic stage_oracle");
ABSL_FLAG(std::string, strategy_args, "",
          "eval: the strategy's knobs as k=v,... (see dehp eval --help)");
ABSL_FLAG(double, blend_seams, 0.0,
          "eval: blend each new chunk's first actions with the previous chunk's predictions "
          "for the same steps, W x old + (1 - W) x new (W in (0, 1); 0: off), under --h, "
          "--head, --oracle or a one-sample strategy (fixed, speed_cut)");
ABSL_FLAG(std::string, video, "",
          "eval: also film N episodes (MP4 per episode + a contact sheet PNG beside --out); "
          "replay: the MP4 file to write");
ABSL_FLAG(std::string, video_size, "480x360", "eval/replay --video: frame size WIDTHxHEIGHT");
ABSL_FLAG(bool, greedy, false,
          "eval --head: execute the head's most likely h (argmax) instead of sampling it");
ABSL_FLAG(bool, allow_task_mismatch, false,
          "eval/sweep: run a policy on a task other than the one it records (a warning, not "
          "an error): robustness studies, e.g. under other physics settings");

namespace dehp::cli {
namespace {

struct Loaded {
  std::unique_ptr<actor::Task> task;
  std::unique_ptr<diffusion::DiffusionPolicy> policy;
  uint32_t policy_crc32c = 0;
};

absl::StatusOr<Loaded> LoadTaskAndPolicy() {
  absl::StatusOr<v1::TaskConfig> config = TaskConfigFromFlags();
  if (!config.ok()) return config.status();
  absl::StatusOr<actor::TaskAndPolicy> tp = actor::LoadTaskAndPolicy(
      *config, absl::GetFlag(FLAGS_policy), absl::GetFlag(FLAGS_allow_task_mismatch));
  if (!tp.ok()) return tp.status();
  Loaded l;
  l.task = std::move(tp->task);
  l.policy = std::move(tp->policy);
  l.policy_crc32c = tp->policy_crc32c;
  if (absl::GetFlag(FLAGS_ddim_steps) > 0) {
    v1::SamplerConfig sc = l.policy->sampler_config();
    sc.set_ddim_steps(absl::GetFlag(FLAGS_ddim_steps));
    absl::Status s = l.policy->SetSamplerConfig(sc);
    if (!s.ok()) return absl::Status(s.code(), absl::StrCat("--ddim_steps: ", s.message()));
  }
  const std::string binary = absl::GetFlag(FLAGS_binary_action);
  if (!binary.empty()) {
    v1::SamplerConfig sc = l.policy->sampler_config();
    sc.clear_binary_actions();
    if (binary != "none") {
      std::vector<std::string> parts = absl::StrSplit(binary, ':');
      int dim;
      float threshold;
      if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &dim) ||
          !absl::SimpleAtof(parts[1], &threshold)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--binary_action: '", binary, "' is not DIM:THRESHOLD (e.g. 6:-0.5) or 'none'"));
      }
      v1::BinaryAction* b = sc.add_binary_actions();
      b->set_dim(dim);
      b->set_threshold(threshold);
    }
    absl::Status s = l.policy->SetSamplerConfig(sc);
    if (!s.ok()) return absl::Status(s.code(), absl::StrCat("--binary_action: ", s.message()));
  }
  return l;
}

absl::StatusOr<EvalOptions> OptionsFromFlags() {
  EvalOptions o;
  absl::StatusOr<int> episodes = EpisodesFlag(100);
  if (!episodes.ok()) return episodes.status();
  o.episodes = *episodes;
  o.seeds = std::max(1, absl::GetFlag(FLAGS_seeds));
  o.seed = absl::GetFlag(FLAGS_seed);
  o.envs = absl::GetFlag(FLAGS_envs) > 0 ? absl::GetFlag(FLAGS_envs) : 32;
  o.threads = std::max(1, absl::GetFlag(FLAGS_threads));
  return o;
}

std::string StageText(const EvalResult& r) {
  std::string s;
  for (size_t k = 0; k < r.stage_mean.size(); ++k) {
    absl::StrAppendFormat(&s, " stage%zu %.1f±%.1f%%", k + 1, 100 * r.stage_mean[k],
                          100 * r.stage_std[k]);
  }
  return s;
}

absl::StatusOr<std::vector<double>> ParseList(const std::string& flag, const std::string& text);

// A training-free strategy (issue 14) from its name and "k=v,..." knobs:
// speed_cut as a HorizonPolicy (one chunk per decision), the others as
// HorizonStrategies (horizon_strategy.h).
struct StrategyCell {
  std::function<std::unique_ptr<actor::HorizonPolicy>()> make;  // or
  StrategyFactory make_strategy;
  std::string what;    // for the output
  std::string params;  // CSV-safe knobs, "fraction=0.3 min_h=1"
};

constexpr char kStrategyNames[] =
    "fixed, speed_cut, temporal_ensemble, similarity, entropy, queue, bid, stage_oracle";

absl::StatusOr<StrategyCell> MakeStrategy(const std::string& name, const std::string& args,
                                          const actor::TaskSpec& spec,
                                          const diffusion::DiffusionPolicy* policy) {
  // Each strategy's knobs, their defaults and their ranges.
  struct Knob {
    std::string key;
    double value, lo, hi;
    bool integer;
  };
  const int H = spec.horizon;
  std::vector<Knob> knobs;
  std::string weak_path;
  if (name == "fixed") {
    knobs = {{"h", double(H), 1, double(H), true}};
  } else if (name == "speed_cut") {
    knobs = {{"fraction", 0.3, 0, 1, false}, {"min_h", 1, 1, double(H), true}};
  } else if (name == "temporal_ensemble") {
    knobs = {{"m", 0.01, 0, 10, false}};
  } else if (name == "similarity") {
    knobs = {{"tau", 0.9, -1, 1, false}};
  } else if (name == "entropy") {
    knobs = {{"n", 8, 2, 64, true}, {"tau", 0.1, 0, 10, false}};
  } else if (name == "queue") {
    knobs = {{"fraction", 0.5, 0, 1, false}};
  } else if (name == "bid") {
    knobs = {{"n", 16, 2, 64, true}, {"h", double(H) / 2, 1, double(H), true}};
  } else if (name == "stage_oracle") {
    // h1 for chunks begun with no stage done, h2 with one done, ...
    for (int k = 1; k <= std::max(1, spec.num_stages); ++k) {
      knobs.push_back({absl::StrCat("h", k), double(std::max(1, H / 2)), 1, double(H), true});
    }
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--strategy=", name, ": the strategies are: ", kStrategyNames));
  }
  auto usage = [&] {
    std::string u;
    for (const Knob& k : knobs) {
      absl::StrAppend(&u, u.empty() ? "" : ", ", k.key, "=", k.integer ? "N" : "X", " (", k.lo,
                      "..", k.hi, ")");
    }
    if (name == "bid") absl::StrAppend(&u, ", weak=POLICY.ckpt (required)");
    return u;
  };
  for (absl::string_view kv : absl::StrSplit(args, ',', absl::SkipEmpty())) {
    const std::pair<std::string, std::string> p = absl::StrSplit(kv, absl::MaxSplits('=', 1));
    bool ok = false;
    if (name == "bid" && p.first == "weak") {
      weak_path = p.second;
      ok = !weak_path.empty();
    }
    for (Knob& k : knobs) {
      if (p.first != k.key) continue;
      double v = 0;
      ok = absl::SimpleAtod(p.second, &v) && v >= k.lo && v <= k.hi &&
           (!k.integer || v == std::floor(v));
      if (ok) k.value = v;
    }
    if (!ok) {
      return absl::InvalidArgumentError(
          absl::StrCat("strategy arguments: '", kv, "': ", name, " takes ", usage()));
    }
  }
  auto get = [&](const char* key) {
    for (const Knob& k : knobs) {
      if (k.key == key) return k.value;
    }
    return 0.0;
  };
  StrategyCell c;
  for (const Knob& k : knobs) {
    absl::StrAppend(&c.params, c.params.empty() ? "" : " ", k.key, "=",
                    absl::StrFormat("%g", k.value));
  }
  const int A = spec.action_dim;
  const diffusion::MinMaxNormalizer* norm = &policy->action_normalizer();
  if (name == "fixed") {
    const int h = static_cast<int>(get("h"));
    c.make = [h] { return std::make_unique<actor::FixedHorizon>(h); };
  } else if (name == "speed_cut") {
    const double fraction = get("fraction");
    const int min_h = static_cast<int>(get("min_h"));
    c.make = [=] { return std::make_unique<actor::SpeedCutHorizon>(norm, H, 3, fraction, min_h); };
  } else if (name == "temporal_ensemble") {
    const double m = get("m");
    c.make_strategy = [=](int envs, ThreadPool*, uint64_t) {
      return std::make_unique<actor::TemporalEnsemble>(envs, H, A, m);
    };
  } else if (name == "similarity") {
    const double tau = get("tau");
    c.make_strategy = [=](int, ThreadPool*, uint64_t) {
      return std::make_unique<actor::SimilaritySwitch>(norm, H, A, tau);
    };
  } else if (name == "entropy") {
    const int n = static_cast<int>(get("n"));
    const double tau = get("tau");
    c.make_strategy = [=](int, ThreadPool*, uint64_t) {
      return std::make_unique<actor::EntropyCut>(n, H, A, tau);
    };
  } else if (name == "queue") {
    const double fraction = get("fraction");
    c.make_strategy = [=](int, ThreadPool*, uint64_t) {
      return std::make_unique<actor::QueueThreshold>(H, A, fraction);
    };
  } else if (name == "stage_oracle") {
    std::vector<int> hs;
    for (const Knob& k : knobs) hs.push_back(static_cast<int>(k.value));
    c.make_strategy = [=](int, ThreadPool*, uint64_t) {
      return std::make_unique<actor::StageOracle>(hs, H, A);
    };
  } else {  // bid
    if (weak_path.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--strategy=bid needs weak=POLICY.ckpt in --strategy_args: an earlier checkpoint of "
          "the base policy's pretraining run (the forward-contrast negatives)"));
    }
    absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> weak =
        diffusion::LoadPolicy(weak_path, nullptr);
    if (!weak.ok()) return weak.status();
    const absl::Status same =
        CheckSameChunkShape((*weak)->shape(), absl::StrCat("weak policy '", weak_path, "'"),
                            policy->shape(), "the base policy");
    if (!same.ok()) return same;
    std::shared_ptr<const diffusion::DiffusionPolicy> shared(std::move(*weak));
    const int n = static_cast<int>(get("n"));
    const int h = static_cast<int>(get("h"));
    c.make_strategy = [=](int envs, ThreadPool* pool, uint64_t seed) {
      return std::make_unique<actor::Bid>(shared.get(), pool, seed, envs, n, h, H, A);
    };
    const std::string base = std::filesystem::path(weak_path).filename().string();
    absl::StrAppend(&c.params, " weak=", base);
  }
  c.what = absl::StrCat(name, " ", c.params);
  return c;
}

absl::Status RunEval(const std::vector<std::string>&) {
  absl::StatusOr<Loaded> l = LoadTaskAndPolicy();
  if (!l.ok()) return l.status();
  const actor::TaskSpec& spec = l->task->spec();
  absl::StatusOr<EvalOptions> options = OptionsFromFlags();
  if (!options.ok()) return options.status();
  const EvalOptions o = *options;
  int video_episodes = 0;
  if (!absl::GetFlag(FLAGS_video).empty() &&
      (!absl::SimpleAtoi(absl::GetFlag(FLAGS_video), &video_episodes) || video_episodes < 1 ||
       video_episodes > 100)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--video=N films N episodes, 1..100, not '", absl::GetFlag(FLAGS_video), "'"));
  }
  if (video_episodes > 0 && absl::GetFlag(FLAGS_out).empty()) {
    return absl::InvalidArgumentError("--video needs --out=FILE.json: the videos go beside it");
  }
  std::unique_ptr<HeadFile> head;
  std::function<std::unique_ptr<actor::HorizonPolicy>()> make;
  StrategyFactory make_strategy;  // instead of make, for the multi-sample strategies
  std::string what;
  if (!absl::GetFlag(FLAGS_head).empty()) {
    absl::StatusOr<std::unique_ptr<HeadFile>> h = LoadHeadFile(absl::GetFlag(FLAGS_head), spec);
    if (!h.ok()) return h.status();
    head = std::move(*h);
    const uint32_t want = head->checkpoint.base_policy_crc32c();
    if (want != 0 && want != l->policy_crc32c) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "head '%s' was trained on the base policy with checkpoint CRC %08x, but --policy '%s' "
          "has CRC %08x; pass the policy the head was trained with",
          absl::GetFlag(FLAGS_head), want, absl::GetFlag(FLAGS_policy), l->policy_crc32c));
    }
    const bool greedy = absl::GetFlag(FLAGS_greedy);
    make = [&head, greedy] {
      return std::make_unique<actor::HeadHorizon>(head->head.get(), greedy);
    };
    what = absl::StrCat(greedy ? "greedy head " : "head ", absl::GetFlag(FLAGS_head));
  } else if (!absl::GetFlag(FLAGS_strategy).empty()) {
    if (absl::GetFlag(FLAGS_greedy) || absl::GetFlag(FLAGS_h) > 0 ||
        !absl::GetFlag(FLAGS_oracle).empty()) {
      return absl::InvalidArgumentError("--strategy replaces --h, --oracle and --greedy");
    }
    absl::StatusOr<StrategyCell> cell = MakeStrategy(
        absl::GetFlag(FLAGS_strategy), absl::GetFlag(FLAGS_strategy_args), spec, l->policy.get());
    if (!cell.ok()) return cell.status();
    make = cell->make;
    make_strategy = cell->make_strategy;
    what = cell->what;
  } else if (!absl::GetFlag(FLAGS_oracle).empty()) {
    if (absl::GetFlag(FLAGS_greedy) || absl::GetFlag(FLAGS_h) > 0) {
      return absl::InvalidArgumentError("--oracle replaces --h and --greedy: pass one of them");
    }
    absl::StatusOr<std::vector<double>> v = ParseList("oracle", absl::GetFlag(FLAGS_oracle));
    if (!v.ok()) return v.status();
    const std::vector<double>& o3 = *v;
    auto is_h = [&spec](double h) { return h >= 1 && h <= spec.horizon && h == std::floor(h); };
    if (o3.size() != 3 || !is_h(o3[0]) || !is_h(o3[1]) || !(o3[2] > 0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--oracle=H_NEAR,H_FAR,RADIUS_MM: two horizons in 1..", spec.horizon,
                       " and a radius > 0 in mm, e.g. --oracle=2,8,20; got '",
                       absl::GetFlag(FLAGS_oracle), "'"));
    }
    if (spec.name != "multi_insertion" && spec.name != "point_insert") {
      return absl::InvalidArgumentError(absl::StrCat(
          "--oracle needs the privileged target state of multi_insertion or point_insert, not ",
          spec.name));
    }
    const int near = static_cast<int>(o3[0]), far = static_cast<int>(o3[1]);
    const double radius = o3[2] * 1e-3;
    const diffusion::DiffusionPolicy* policy = l->policy.get();
    const std::string task_name = spec.name;
    make = [=] { return std::make_unique<OracleHorizon>(task_name, policy, near, far, radius); };
    what = absl::StrCat("oracle h_near=", near, " h_far=", far, " within ", o3[2], " mm");
  } else {
    if (absl::GetFlag(FLAGS_greedy)) {
      return absl::InvalidArgumentError("--greedy applies to a trained head: pass --head=FILE");
    }
    const int h = absl::GetFlag(FLAGS_h) > 0 ? absl::GetFlag(FLAGS_h) : spec.horizon;
    if (h > spec.horizon) {
      return absl::InvalidArgumentError(
          absl::StrCat("--h must be in 1..", spec.horizon, " (H of ", spec.name, "), got ", h));
    }
    make = [h] { return std::make_unique<actor::FixedHorizon>(h); };
    what = absl::StrCat("fixed h=", h);
  }
  const double blend = absl::GetFlag(FLAGS_blend_seams);
  if (blend != 0.0) {
    if (!(blend > 0.0 && blend < 1.0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--blend_seams=W is the old chunk's weight, in (0, 1) (0: off), e.g. 0.3; got ", blend));
    }
    if (make_strategy) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--blend_seams goes with --h, --head, --oracle or --strategy=fixed / speed_cut, not "
          "--strategy=",
          absl::GetFlag(FLAGS_strategy), ", which writes its own queue"));
    }
    if (video_episodes > 0) {
      return absl::InvalidArgumentError("--video does not film --blend_seams runs");
    }
    if (!head && absl::GetFlag(FLAGS_strategy).empty() && absl::GetFlag(FLAGS_oracle).empty() &&
        (absl::GetFlag(FLAGS_h) <= 0 || absl::GetFlag(FLAGS_h) >= spec.horizon)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--blend_seams at h = H (", spec.horizon,
          ") has nothing to blend: a chunk run to its end leaves no predictions for the next "
          "one; pass --h below H, --head or --oracle"));
    }
    const int H = spec.horizon, A = spec.action_dim;
    make_strategy = [make, blend, H, A](int envs, ThreadPool*, uint64_t) {
      return std::make_unique<actor::SeamBlend>(make(), envs, H, A, blend);
    };
    absl::StrAppend(&what, absl::StrFormat(", seams blended %g old + %g new", blend, 1 - blend));
  }
  // The head's decision trace and distance profile need Evaluate's observer,
  // which the strategy loop (--blend_seams) does not have.
  const bool traced = head && !make_strategy;
  const DecisionFeature feature = traced ? DistanceToHoleFeature(*l->task) : nullptr;
  std::unique_ptr<HorizonTrace> trace;
  DecisionObserver observer;
  if (traced) {
    trace = std::make_unique<HorizonTrace>(spec, head->head.get(), l->policy.get());
    observer = [&trace](int s, const ChunkTransition& c) { trace->Observe(s, c); };
  }
  if (make_strategy && video_episodes > 0) {
    return absl::InvalidArgumentError(
        "--video films fixed h, a head, speed_cut or the oracle, not --strategy=" +
        absl::GetFlag(FLAGS_strategy));
  }
  const EvalResult r = make_strategy ? EvaluateStrategy(*l->task, *l->policy, make_strategy, o)
                                     : Evaluate(*l->task, *l->policy, make, o, feature, observer);
  std::printf(
      "eval %s, %s, noise %g: %d episodes x %d seeds\n  success %.1f ± %.1f%%%s\n"
      "  mean episode length %.1f, mean executed h %.2f, base-policy calls/episode %.1f, "
      "%.1f ms/episode on %d threads\n",
      spec.name.c_str(), what.c_str(), l->task->config().action_noise(), o.episodes, o.seeds,
      100 * r.success_mean, 100 * r.success_std, StageText(r).c_str(), r.length_mean,
      r.executed_h_mean, r.calls_mean, r.ms_per_episode, r.threads);
  std::string json = r.Json();
  if (blend != 0.0) {  // what the run was, in the file (strategies_table.py checks it)
    json = absl::StrCat(json.substr(0, json.size() - 1),
                        ", \"blend_seams\": ", absl::StrFormat("%g", blend), "}");
  }
  if (feature) {
    DistanceProfile prof;
    prof.Add(r.decisions);
    std::printf("  chosen h by distance to the hole:\n%s", prof.Table().c_str());
    json = absl::StrCat(json.substr(0, json.size() - 1), ", \"h_vs_distance\": ", prof.Json(), "}");
  }
  if (trace) {
    std::printf("%s", trace->Table().c_str());
    json = absl::StrCat(json.substr(0, json.size() - 1),
                        ", \"decisions\": ", trace->AggregateJson(), "}");
  }
  const std::string out = absl::GetFlag(FLAGS_out);
  if (!out.empty()) {
    absl::Status s = WriteFileAtomic(out, json + "\n");
    if (!s.ok()) return s;
  }
  if (video_episodes > 0) {
    VideoOptions vo;
    vo.episodes = video_episodes;
    vo.seed = o.seed;
    vo.gamma = o.gamma;
    if (std::sscanf(absl::GetFlag(FLAGS_video_size).c_str(), "%dx%d", &vo.width, &vo.height) != 2) {
      return absl::InvalidArgumentError("--video_size must be WIDTHxHEIGHT, e.g. 480x360");
    }
    vo.stem = (absl::EndsWith(out, ".json") ? out.substr(0, out.size() - 5) : out) + "_video";
    std::vector<std::string> written;
    absl::Status s = WriteVideos(*l->task, *l->policy, make, vo, &written);
    if (!s.ok()) return s;
    std::printf("  video: %s\n", absl::StrJoin(written, ", ").c_str());
  }
  if (trace && !out.empty()) {
    // Beside the JSON: the traced episode and the two plots (issue 13, item 5).
    const std::string stem = absl::EndsWith(out, ".json") ? out.substr(0, out.size() - 5) : out;
    const std::string trace_path = stem + ".trace.json";
    absl::Status s = WriteFileAtomic(trace_path, trace->TraceJson() + "\n");
    if (!s.ok()) return s;
    std::string script = "tools/experiments/plot_heatmap.py";
    if (const char* env = std::getenv("DEHP_PLOT_HEATMAP")) script = env;
    if (!std::filesystem::exists(script)) script = DEHP_PLOT_HEATMAP_SCRIPT;
    if (!std::filesystem::exists(script)) {
      std::printf("  (heatmaps not drawn: no plot_heatmap.py; set DEHP_PLOT_HEATMAP)\n");
      return absl::OkStatus();
    }
    const std::string cmd =
        absl::StrCat("/usr/bin/python3 '", script, "' '", trace_path, "' '", out, "' '", stem, "'");
    std::fflush(stdout);
    if (std::system(cmd.c_str()) != 0) {
      std::printf("  (heatmaps not drawn: %s failed; the data is in %s)\n", cmd.c_str(),
                  trace_path.c_str());
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<double>> ParseList(const std::string& flag, const std::string& text) {
  std::vector<double> out;
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipEmpty())) {
    double v;
    if (!absl::SimpleAtod(part, &v)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", flag, ": '", part, "' is not a number (expected e.g. 1,2,4)"));
    }
    out.push_back(v);
  }
  if (out.empty()) return absl::InvalidArgumentError(absl::StrCat("--", flag, " is empty"));
  return out;
}

absl::Status RunSweep(const std::vector<std::string>&) {
  absl::StatusOr<Loaded> l = LoadTaskAndPolicy();
  if (!l.ok()) return l.status();
  const actor::TaskSpec& spec = l->task->spec();
  std::string hs_text = absl::GetFlag(FLAGS_hs);
  if (hs_text.empty()) {
    // Every h up to H = 8; beyond, the paper's grid up to H.
    for (int h = 1; h <= spec.horizon; ++h) {
      const bool on_grid = spec.horizon <= 8 || h <= 4 || h == 6 || h % 4 == 0;
      if (on_grid) absl::StrAppend(&hs_text, hs_text.empty() ? "" : ",", h);
    }
  }
  absl::StatusOr<std::vector<double>> hs = ParseList("hs", hs_text);
  if (!hs.ok()) return hs.status();
  absl::StatusOr<std::vector<double>> noises = ParseList("noises", absl::GetFlag(FLAGS_noises));
  if (!noises.ok()) return noises.status();
  for (double h : *hs) {
    if (h < 1 || h > spec.horizon || h != std::floor(h)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--hs: ", h, " is not an integer in 1..", spec.horizon));
    }
  }
  const std::string out = absl::GetFlag(FLAGS_out).empty() ? "sweep.csv" : absl::GetFlag(FLAGS_out);
  absl::StatusOr<EvalOptions> options = OptionsFromFlags();
  if (!options.ok()) return options.status();
  const EvalOptions o = *options;

  // The cells: every fixed h of --hs, or with --oracle_radii_mm every
  // (h_near, h_far) pair of --hs at every radius (issue 13 item 4).
  struct Cell {
    std::vector<std::string> key;  // the CSV's leading columns
    std::function<std::unique_ptr<actor::HorizonPolicy>()> make;
    StrategyFactory make_strategy;  // instead of make
  };
  std::vector<std::string> key_names = {"h"};
  std::vector<Cell> cells;
  if (!absl::GetFlag(FLAGS_strategy).empty()) {
    // One cell per ';'-separated set of knobs of --strategy_args.
    key_names = {"strategy", "params"};
    std::vector<std::string> sets =
        absl::StrSplit(absl::GetFlag(FLAGS_strategy_args), ';', absl::SkipEmpty());
    if (sets.empty()) sets.push_back("");
    for (const std::string& set : sets) {
      absl::StatusOr<StrategyCell> c =
          MakeStrategy(absl::GetFlag(FLAGS_strategy), set, spec, l->policy.get());
      if (!c.ok()) return c.status();
      cells.push_back({{absl::GetFlag(FLAGS_strategy), c->params}, c->make, c->make_strategy});
    }
  } else if (absl::GetFlag(FLAGS_oracle_radii_mm).empty()) {
    for (double hd : *hs) {
      const int h = static_cast<int>(hd);
      cells.push_back(
          {{absl::StrCat(h)}, [h] { return std::make_unique<actor::FixedHorizon>(h); }, nullptr});
    }
  } else {
    absl::StatusOr<std::vector<double>> radii =
        ParseList("oracle_radii_mm", absl::GetFlag(FLAGS_oracle_radii_mm));
    if (!radii.ok()) return radii.status();
    key_names = {"h_near", "h_far", "radius_mm"};
    const diffusion::DiffusionPolicy* policy = l->policy.get();
    const std::string task_name = spec.name;
    for (double r : *radii) {
      if (!(r > 0)) return absl::InvalidArgumentError("--oracle_radii_mm: radii must be > 0");
      for (double hn : *hs) {
        for (double hf : *hs) {
          const int near = static_cast<int>(hn), far = static_cast<int>(hf);
          cells.push_back({{absl::StrCat(near), absl::StrCat(far), absl::StrCat(r)},
                           [=] {
                             return std::make_unique<OracleHorizon>(task_name, policy, near, far,
                                                                    r * 1e-3);
                           },
                           nullptr});
        }
      }
    }
  }
  const size_t K = key_names.size();

  // Resumable: rows already in the CSV for the same cell (key, noise), count
  // (episodes, seeds), first seed and base policy (its checkpoint CRC) are
  // not rerun; a row for another seed or policy is kept and rerun beside it.
  std::set<std::pair<std::string, std::string>> done;
  std::string header =
      absl::StrCat(absl::StrJoin(key_names, ","),
                   ",noise,episodes,seeds,seed,policy_crc32c,success_mean,success_std");
  for (int k = 0; k < spec.num_stages; ++k) absl::StrAppend(&header, ",stage", k + 1, "_mean");
  for (int k = 0; k < spec.num_stages; ++k) absl::StrAppend(&header, ",stage", k + 1, "_std");
  absl::StrAppend(&header, ",mean_length,mean_executed_h,calls_per_episode");
  // Strategy sweeps account wall time too (fixed-h sweeps keep their header,
  // so that their CSVs resume).
  const bool timed = !absl::GetFlag(FLAGS_strategy).empty();
  if (timed) absl::StrAppend(&header, ",ms_per_episode");
  const std::string crc_text = absl::StrFormat("%08x", l->policy_crc32c);
  if (std::filesystem::exists(out)) {
    std::ifstream in(out);
    std::string line;
    std::getline(in, line);
    if (line != header) {
      return absl::FailedPreconditionError(absl::StrCat(
          "'", out, "' exists with a different header (a sweep of another task or kind, or one ",
          "written before rows carried their seed and policy CRC); move it away or pick another "
          "--out"));
    }
    while (std::getline(in, line)) {
      std::vector<std::string> f = absl::StrSplit(line, ',');
      if (f.size() > K + 4 && f[K + 1] == absl::StrCat(o.episodes) &&
          f[K + 2] == absl::StrCat(o.seeds) && f[K + 3] == absl::StrCat(o.seed) &&
          f[K + 4] == crc_text) {
        done.insert({absl::StrJoin(f.begin(), f.begin() + K, ","), f[K]});
      }
    }
  } else {
    absl::Status s = WriteFileAtomic(out, header + "\n");
    if (!s.ok()) return s;
  }
  std::printf("sweep %s: %d episodes x %d seeds per cell -> %s\n", spec.name.c_str(), o.episodes,
              o.seeds, out.c_str());
  const std::string key_title = absl::StrJoin(key_names, "/");
  std::printf("  %6s %12s %16s%s %8s %8s %8s\n", "noise", key_title.c_str(), "success %", "",
              "length", "exec h", "calls");
  for (double noise : *noises) {
    v1::TaskConfig config = l->task->config();
    config.set_action_noise(noise);
    absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(config);
    if (!task.ok()) return task.status();
    for (const Cell& cell : cells) {
      const std::string key = absl::StrJoin(cell.key, ",");
      const std::string label = absl::StrJoin(cell.key, "/");
      const std::string noise_text = absl::StrCat(noise);
      if (done.count({key, noise_text})) {
        std::printf("  %6s %12s   (already in %s)\n", noise_text.c_str(), label.c_str(),
                    out.c_str());
        continue;
      }
      const EvalResult r = cell.make_strategy
                               ? EvaluateStrategy(**task, *l->policy, cell.make_strategy, o)
                               : Evaluate(**task, *l->policy, cell.make, o);
      std::string row = absl::StrFormat("%s,%s,%d,%d,%d,%s,%.4f,%.4f", key, noise_text, o.episodes,
                                        o.seeds, o.seed, crc_text, r.success_mean, r.success_std);
      for (double m : r.stage_mean) absl::StrAppendFormat(&row, ",%.4f", m);
      for (double m : r.stage_std) absl::StrAppendFormat(&row, ",%.4f", m);
      absl::StrAppendFormat(&row, ",%.2f,%.3f,%.2f", r.length_mean, r.executed_h_mean,
                            r.calls_mean);
      if (timed) absl::StrAppendFormat(&row, ",%.2f", r.ms_per_episode);
      row += "\n";
      std::ofstream app(out, std::ios::app);
      app << row;
      app.flush();
      if (!app) return absl::DataLossError(absl::StrCat("cannot append to '", out, "'"));
      std::printf("  %6s %12s %7.1f ± %5.1f%s %8.1f %8.2f %8.1f\n", noise_text.c_str(),
                  label.c_str(), 100 * r.success_mean, 100 * r.success_std, StageText(r).c_str(),
                  r.length_mean, r.executed_h_mean, r.calls_mean);
      std::fflush(stdout);
    }
  }
  return absl::OkStatus();
}

}  // namespace

const Command kEvalCommand = {
    "eval",
    "evaluate a frozen policy with a fixed horizon h or a trained head",
    R"(dehp eval: run a frozen base policy over N episodes x S seeds.

usage: dehp eval --task=point_insert --policy=policy.ckpt --h=4 [--head=head.ckpt]

  --policy=FILE     base-policy checkpoint (dehp pretrain)
  --task=NAME|FILE  task name or TaskConfig .textproto
  --h=N             fixed execution horizon 1..H (default H); ignored with --head
  --head=FILE       trained horizon head (dehp train / train-local); samples h from pi_len
  --greedy          with --head: execute the most likely h (argmax of pi_len) instead
  --oracle=N,F,R    the two-phase oracle instead of a fixed h: h = N while the current peg
                    is within R mm of its hole (privileged state), F elsewhere
  --blend_seams=W   blend each new chunk's first actions with the previous chunk's
                    predictions for the same steps, W old + (1 - W) new (LeRobot's queue uses
                    0.3), and execute the chosen h of the blend; with --h, --head, --oracle,
                    or --strategy=fixed / speed_cut (the head's decision trace is not drawn);
                    a chunk run to its end (h = H) leaves nothing to blend into the next;
                    the JSON records "blend_seams": W
  --video=N         also film N episodes of one env on seed --seed (headless EGL + ffmpeg):
                    OUT_video_ep0.mp4 ... and OUT_video_sheet.png beside --out, with the step,
                    the stages done and the chunk's h (a bar coloured by h) overlaid
  --strategy=NAME [--strategy_args=k=v,...]  a training-free horizon strategy (issue 14)
                    instead of --h; each one's source is in actor/strategies.h:
      fixed              h=N (H): the fixed horizon as a strategy (the same episodes as --h=N;
                         in a strategy sweep it puts the baseline's wall time beside the others)
      speed_cut          fraction=F (0.3), min_h=N (1): cut each chunk at its first slow
                         point (commanded speed <= F x the chunk's peak, at step >= N)
      temporal_ensemble  m=X (0.01): ACT; query every step, execute the exp(-m i)-weighted
                         average of every overlapping chunk's action (i = 0 the oldest)
      similarity         tau=X (0.9): sample every step, switch to the new chunk when its
                         cosine similarity to the remaining one falls below tau
      entropy            n=N (8), tau=X (0.1): sample N chunks, execute up to the first step
                         whose spread across samples exceeds tau, the most typical sample
      queue              fraction=F (0.5): LeRobot's async queue; replan when <= F x H actions
                         remain, blend the overlap 0.3 old + 0.7 new
      bid                n=N (16), h=N (H/2), weak=POLICY.ckpt (required): bidirectional
                         decoding; N samples from the policy and N from the weaker one per
                         decision, backward coherence + forward contrast, execute h
      stage_oracle       h1=N, h2=N, ... (H/2 each, one per stage of the task): a diagnostic,
                         not a baseline; h_k for each chunk begun while stage k is worked on,
                         replanning when the stage changes, read from the env's progress
                         (privileged): what a horizon chosen by the stage alone gives
                    Compute is accounted as base-policy calls per episode (BID counts the weak
                    policy's too) and wall ms per episode on --threads.
  --noise=SIGMA     action noise at execution (default: the task config's)
  --episodes=N      episodes per seed (default 100);  --seeds=S  seeds (default 3)
  --envs=B          parallel environments (default 32);  --threads=T (default 2)
  --ddim_steps=K    sample with K DDIM steps instead of the policy's own
  --binary_action=DIM:THRESHOLD  action DIM of every chunk becomes +1 above THRESHOLD,
                    else -1 (a gripper; 'none': continuous), instead of the policy's own
  --allow_task_mismatch  run even if --task differs from the task the policy records
  --seed=S          evaluation seeds are S..S+seeds-1 in the evaluation seed domain,
                    disjoint from demo and training seeds
  --out=FILE        also write the result as JSON

Reports success and per-stage success (mean ± std over seeds), mean episode length,
mean executed horizon and base-policy calls per episode; with --head also the mean chosen
h by distance to the hole (point_insert). DEHP_EVAL_DEBUG=1 prints the final observation
of every truncated episode to stderr.
)",
    RunEval,
};

const Command kSweepCommand = {
    "sweep",
    "fixed-horizon sweep: eval over h x noise, table + resumable CSV",
    R"(dehp sweep: evaluate every fixed horizon at every noise level.

usage: dehp sweep --task=point_insert --policy=policy.ckpt --out=sweep.csv
                  [--hs=1,2,4,6,8] [--noises=0,0.05,0.1,0.15] [--episodes=N --seeds=S]

Each (h, noise) cell runs `dehp eval`'s evaluation and appends one CSV row at once;
rerunning with the same --out, --episodes, --seeds, --seed and --policy skips the cells
already there (rows record the first seed and the policy checkpoint's CRC), so an
interrupted sweep resumes. Default --hs: every h from 1 to H when H <= 8, else
1,2,3,4,6,8,12,16,20,24,28,32 up to H. Flags as `dehp eval` (--seed, --threads,
--ddim_steps, --binary_action, --allow_task_mismatch).

--strategy=NAME --strategy_args='fraction=0.1;fraction=0.2,min_h=2' sweeps a training-free
strategy instead (names and knobs: dehp eval --help), one cell per ';'-separated set of
knobs (CSV columns strategy,params, and ms_per_episode last).

--oracle_radii_mm=R1,R2 sweeps the two-phase oracle instead (issue 13 item 4): h_near while
the current peg is within R mm of its hole (xy, from the privileged state), h_far elsewhere,
for every (h_near, h_far) pair of --hs; the CSV's leading columns are h_near,h_far,radius_mm.
)",
    RunSweep,
};

}  // namespace dehp::cli

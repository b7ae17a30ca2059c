#include "tools/dehp/evaluate.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "common/thread_pool.h"
#include "tools/dehp/task_flags.h"

namespace dehp::cli {
namespace {

void MeanStd(const std::vector<double>& v, double* mean, double* std) {
  double m = 0;
  for (double x : v) m += x;
  m /= v.size();
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  *mean = m;
  *std = v.size() > 1 ? std::sqrt(s / (v.size() - 1)) : 0.0;
}

SeedResult Summarize(const actor::TaskSpec& spec,
                     const std::vector<actor::EpisodeSummary>& episodes, int64_t executed,
                     int64_t chunks) {
  SeedResult r;
  r.stage_success.assign(spec.num_stages, 0.0);
  for (const auto& e : episodes) {
    r.success += e.success;
    for (int k = 0; k < e.stages_done && k < spec.num_stages; ++k) r.stage_success[k] += 1;
    r.mean_length += e.length;
    r.calls_per_episode += e.decisions;
    r.warning_rate += e.warning;
  }
  const double n = static_cast<double>(episodes.size());
  r.success /= n;
  for (double& x : r.stage_success) x /= n;
  r.mean_length /= n;
  r.calls_per_episode /= n;
  r.warning_rate /= n;
  r.mean_executed_h = chunks > 0 ? static_cast<double>(executed) / chunks : 0.0;
  return r;
}

void Aggregate(const actor::TaskSpec& spec, EvalResult* out) {
  EvalResult& result = *out;
  std::vector<double> v;
  for (const auto& r : result.seeds) v.push_back(r.success);
  MeanStd(v, &result.success_mean, &result.success_std);
  result.stage_mean.resize(spec.num_stages);
  result.stage_std.resize(spec.num_stages);
  for (int k = 0; k < spec.num_stages; ++k) {
    v.clear();
    for (const auto& r : result.seeds) v.push_back(r.stage_success[k]);
    MeanStd(v, &result.stage_mean[k], &result.stage_std[k]);
  }
  double unused;
  v.clear();
  for (const auto& r : result.seeds) v.push_back(r.mean_length);
  MeanStd(v, &result.length_mean, &unused);
  v.clear();
  for (const auto& r : result.seeds) v.push_back(r.mean_executed_h);
  MeanStd(v, &result.executed_h_mean, &unused);
  v.clear();
  for (const auto& r : result.seeds) v.push_back(r.calls_per_episode);
  MeanStd(v, &result.calls_mean, &unused);
}

}  // namespace

EvalResult Evaluate(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                    const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                    const EvalOptions& o, const DecisionFeature& feature,
                    const DecisionObserver& observer) {
  const absl::Time start = absl::Now();
  const actor::TaskSpec& spec = task.spec();
  ThreadPool pool(o.threads);
  EvalResult result;
  result.episodes_per_seed = o.episodes;
  result.action_noise = task.config().action_noise();
  for (int s = 0; s < o.seeds; ++s) {
    const uint64_t seed = DomainSeed(o.seed + s, SeedDomain::kEval);
    const int b = std::min(o.envs, o.episodes);
    actor::BatchedEnvs envs(&task, b, seed, task.config().action_noise(), &pool);
    actor::Rollout rollout(&envs, &policy, &pool, seed, o.gamma);
    rollout.Reset();
    std::unique_ptr<actor::HorizonPolicy> horizon = make_horizon();
    int started = b;  // each env begins one episode
    std::vector<ChunkTransition> transitions;
    std::vector<actor::EpisodeSummary> episodes;
    int64_t executed = 0, chunks = 0;
    while (envs.num_active() > 0) {
      transitions.clear();
      const size_t before = episodes.size();
      rollout.Step(horizon.get(), &transitions, &episodes);
      for (const ChunkTransition& c : transitions) {
        executed += c.executed;
        ++chunks;
        if (feature) result.decisions.emplace_back(feature(c.obs), c.h);
        if (observer) observer(s, c);
        if (std::getenv("DEHP_EVAL_DEBUG") && c.truncated) {
          std::string o;
          for (float x : c.next_obs) absl::StrAppendFormat(&o, " %.4f", x);
          std::fprintf(stderr, "truncated env %d:%s\n", c.env, o.c_str());
        }
      }
      for (size_t k = before; k < episodes.size(); ++k) {
        // The env has already begun its next episode; keep it only while
        // the budget of episodes to start lasts.
        if (started < o.episodes) {
          ++started;
        } else {
          envs.SetActive(episodes[k].env, false);
        }
      }
    }
    result.seeds.push_back(Summarize(spec, episodes, executed, chunks));
  }
  Aggregate(spec, &result);
  result.threads = o.threads;
  result.ms_per_episode = 1e3 * absl::ToDoubleSeconds(absl::Now() - start) / (o.episodes * o.seeds);
  return result;
}

EvalResult EvaluateStrategy(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                            const StrategyFactory& make_strategy, const EvalOptions& o) {
  const absl::Time start = absl::Now();
  const actor::TaskSpec& spec = task.spec();
  ThreadPool pool(o.threads);
  EvalResult result;
  result.episodes_per_seed = o.episodes;
  result.action_noise = task.config().action_noise();
  for (int s = 0; s < o.seeds; ++s) {
    const uint64_t seed = DomainSeed(o.seed + s, SeedDomain::kEval);
    const int b = std::min(o.envs, o.episodes);
    actor::BatchedEnvs envs(&task, b, seed, task.config().action_noise(), &pool);
    std::unique_ptr<actor::HorizonStrategy> strategy = make_strategy(b, &pool, seed);
    actor::StrategyRollout rollout(&envs, &policy, &pool, seed, strategy.get());
    rollout.Reset();
    int started = b;
    std::vector<actor::EpisodeSummary> episodes;
    int64_t steps = 0;
    while (envs.num_active() > 0) {
      const size_t before = episodes.size();
      steps += envs.num_active();
      rollout.Step(&episodes);
      for (size_t k = before; k < episodes.size(); ++k) {
        if (started < o.episodes) {
          ++started;
        } else {
          envs.SetActive(episodes[k].env, false);
        }
      }
    }
    result.seeds.push_back(Summarize(spec, episodes, steps, rollout.adopted()));
  }
  Aggregate(spec, &result);
  result.threads = o.threads;
  result.ms_per_episode = 1e3 * absl::ToDoubleSeconds(absl::Now() - start) / (o.episodes * o.seeds);
  return result;
}

std::string EvalResult::Json() const {
  std::vector<std::string> seeds_json;
  for (const auto& r : seeds) {
    seeds_json.push_back(absl::StrFormat(
        "{\"success\": %.4f, \"stage_success\": [%s], \"mean_length\": %.2f, "
        "\"mean_executed_h\": %.3f, \"calls_per_episode\": %.2f, \"warning_rate\": %.4f}",
        r.success, absl::StrJoin(r.stage_success, ", "), r.mean_length, r.mean_executed_h,
        r.calls_per_episode, r.warning_rate));
  }
  return absl::StrFormat(
      "{\"episodes_per_seed\": %d, \"num_seeds\": %zu, \"action_noise\": %g, "
      "\"success_mean\": %.4f, \"success_std\": %.4f, \"stage_mean\": [%s], \"stage_std\": "
      "[%s], \"mean_length\": %.2f, \"mean_executed_h\": %.3f, \"calls_per_episode\": %.2f, "
      "\"ms_per_episode\": %.3f, \"threads\": %d, \"seeds\": [%s]}",
      episodes_per_seed, seeds.size(), action_noise, success_mean, success_std,
      absl::StrJoin(stage_mean, ", "), absl::StrJoin(stage_std, ", "), length_mean, executed_h_mean,
      calls_mean, ms_per_episode, threads, absl::StrJoin(seeds_json, ", "));
}

DecisionFeature DistanceToHoleFeature(const actor::Task& task) {
  if (task.spec().name != "point_insert") return nullptr;
  return [](const std::vector<float>& obs) {
    return std::hypot(static_cast<double>(obs[0]) - obs[9], static_cast<double>(obs[1]) - obs[10]);
  };
}

void DistanceProfile::Add(const std::vector<std::pair<double, int>>& d) {
  sum_h.assign(edges.size() - 1, 0.0);
  count.assign(edges.size() - 1, 0.0);
  for (const auto& [dist, h] : d) {
    for (size_t b = 0; b + 1 < edges.size(); ++b) {
      if (dist >= edges[b] && dist < edges[b + 1]) {
        sum_h[b] += h;
        count[b] += 1;
      }
    }
  }
}

std::string DistanceProfile::Json() const {
  std::vector<std::string> bins;
  for (size_t b = 0; b < sum_h.size(); ++b) {
    bins.push_back(absl::StrFormat(
        "{\"from_mm\": %.0f, \"to_mm\": %.0f, \"decisions\": %.0f, \"mean_h\": %.3f}",
        edges[b] * 1e3, std::min(edges[b + 1] * 1e3, 1e6), count[b],
        count[b] > 0 ? sum_h[b] / count[b] : 0.0));
  }
  return absl::StrCat("[", absl::StrJoin(bins, ", "), "]");
}

std::string DistanceProfile::Table() const {
  std::string t = "  distance to hole      decisions   mean h\n";
  for (size_t b = 0; b < sum_h.size(); ++b) {
    const std::string range =
        edges[b + 1] > 1.0 ? absl::StrFormat(">= %.0f mm", edges[b] * 1e3)
                           : absl::StrFormat("%.0f-%.0f mm", edges[b] * 1e3, edges[b + 1] * 1e3);
    absl::StrAppendFormat(&t, "  %-18s %12.0f %8.2f\n", range, count[b],
                          count[b] > 0 ? sum_h[b] / count[b] : 0.0);
  }
  return t;
}

}  // namespace dehp::cli

// Development probe: runs the scripted expert over many seeds and prints the
// success rate and episode lengths (used to tune tasks; not a test).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/text_config.h"

int main(int argc, char** argv) {
  dehp::v1::TaskConfig config;
  if (argc > 1 && argv[1][0] != 0) {
    auto s = dehp::LoadTextConfig(argv[1], &config);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", std::string(s.message()).c_str());
      return 1;
    }
  }
  const int n = argc > 2 ? std::atoi(argv[2]) : 100;
  // A third argument "v" prints the step at which each stage completed.
  const bool verbose = argc > 3 && std::string(argv[3]) == "v";
  auto task = dehp::actor::MakeTask(config);
  if (!task.ok()) {
    std::fprintf(stderr, "%s\n", std::string(task.status().message()).c_str());
    return 1;
  }
  const auto& spec = (*task)->spec();
  dehp::actor::Env env(task->get(), config.action_noise());
  auto expert = (*task)->NewExpert();
  std::vector<float> obs(spec.obs_dim), act(spec.action_dim);
  int ok = 0, warn = 0;
  double len = 0;
  for (int e = 0; e < n; ++e) {
    dehp::Rng rng(1234, e);
    env.Reset(&rng, obs.data());
    expert->Reset(env.task_env(), &rng);
    std::vector<int> stage_steps;
    for (;;) {
      expert->Act(env.task_env(), act.data());
      auto r = env.Step(act.data(), &rng, obs.data());
      while (static_cast<int>(stage_steps.size()) < r.stages_done) stage_steps.push_back(env.t());
      if (r.done()) {
        if (verbose) {
          std::printf("seed %d: %s at %d, stages at", e, r.success ? "success" : "failure",
                      env.t());
          for (int t : stage_steps) std::printf(" %d", t);
          std::printf("\n");
        }
        ok += r.success;
        warn += r.warning;
        len += env.t();
        if (!r.success && e < 1000)
          std::printf("fail seed %d: t=%d z=%.4f pos=(%.4f,%.4f) hole=(%.4f,%.4f)\n", e, env.t(),
                      obs[2], obs[0], obs[1], obs[9], obs[10]);
        break;
      }
    }
  }
  std::printf("success %d/%d, warnings %d, mean length %.1f\n", ok, n, warn, len / n);
}

// Development probe: runs a base policy with a fixed h in one env and prints
// a trace (hand, fingers, peg 1, hole 1 for multi_insertion-like layouts)
// every N steps, to see where a BC policy goes wrong (not a test).
//
//   policy_probe TASK POLICY H [EPISODES] [EVERY]
//   policy_probe TASK POLICY sens OBS_INDEX    how the planned motion (sum of
//       the chunk's first three action dims) moves when obs[OBS_INDEX] of the
//       first state is shifted by -30..+30 mm (conditioning sensitivity)
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/run_setup.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/thread_pool.h"

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: policy_probe TASK POLICY H [EPISODES] [EVERY]\n");
    return 2;
  }
  auto config = dehp::actor::ParseTaskArgument(argv[1]);
  if (!config.ok()) return 1;
  auto loaded = dehp::actor::LoadTaskAndPolicy(*config, argv[2]);
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", std::string(loaded.status().message()).c_str());
    return 1;
  }
  const auto& spec = loaded->task->spec();
  dehp::ThreadPool pool(1);
  dehp::diffusion::ShardedChunkSampler sampler(loaded->policy.get(), &pool);
  dehp::actor::Env env(loaded->task.get(), config->action_noise());
  if (std::string(argv[3]) == "sens") {
    const int idx = argc > 4 ? std::atoi(argv[4]) : 22;
    std::vector<float> o0(spec.obs_dim);
    dehp::Rng r0(777, 1);
    env.Reset(&r0, o0.data());
    const int B = 64;
    for (double d : {-0.03, -0.015, 0.0, 0.015, 0.03}) {
      dehp::nn::MatrixF o(B, spec.obs_dim), c;
      std::vector<dehp::Rng> rs;
      for (int b = 0; b < B; ++b) {
        for (int j = 0; j < spec.obs_dim; ++j) o(b, j) = o0[j];
        o(b, idx) += static_cast<float>(d);
        rs.emplace_back(5, b);
      }
      sampler.SampleDdim(o, absl::MakeSpan(rs), &c);
      double m[3] = {0, 0, 0};
      for (int b = 0; b < B; ++b)
        for (int a = 0; a < spec.horizon; ++a)
          for (int k = 0; k < 3; ++k) m[k] += c(b, a * spec.action_dim + k) / B;
      std::printf("obs[%d] %+.3f: planned motion (sum of chunk actions) %.3f %.3f %.3f\n", idx, d,
                  m[0], m[1], m[2]);
    }
    return 0;
  }
  const int h = std::atoi(argv[3]);
  const int episodes = argc > 4 ? std::atoi(argv[4]) : 2;
  const int every = argc > 5 ? std::atoi(argv[5]) : 20;
  std::vector<float> obs(spec.obs_dim);
  dehp::nn::MatrixF o(1, spec.obs_dim), chunk;
  for (int e = 0; e < episodes; ++e) {
    dehp::Rng rng(777, e);
    std::vector<dehp::Rng> prng = {dehp::Rng(778, e)};
    env.Reset(&rng, obs.data());
    int k = 0;
    for (bool done = false; !done;) {
      for (int j = 0; j < spec.obs_dim; ++j) o(0, j) = obs[j];
      sampler.SampleDdim(o, absl::MakeSpan(prng), &chunk);
      for (int a = 0; a < h && !done; ++a, ++k) {
        const float* act = chunk.data() + a * spec.action_dim;  // row-major (1, H*A)
        auto r = env.Step(act, &rng, obs.data());
        done = r.done();
        if (k % every == 0 || done) {
          std::printf(
              "ep %d t %3d stages %d ee (%.3f %.3f %.3f) fing %.4f peg1 (%.3f %.3f %.3f) "
              "hole1 (%.3f %.3f) act (%.2f %.2f %.2f | %.2f)\n",
              e, k, r.stages_done, obs[0], obs[1], obs[2], obs[15], obs[22], obs[23], obs[24],
              obs[43], obs[44], act[0], act[1], act[2], act[6]);
        }
      }
    }
  }
}

// Development probe: runs a base policy with a fixed h in one env and prints
// a trace (hand, fingers, peg 1, hole 1 for multi_insertion-like layouts)
// every N steps, to see where a BC policy goes wrong (not a test).
//
//   policy_probe TASK POLICY H [EPISODES] [EVERY]
//   policy_probe TASK POLICY sens OBS_INDEX    how the planned motion (sum of
//       the chunk's first three action dims) moves when obs[OBS_INDEX] of the
//       first state is shifted by -30..+30 mm (conditioning sensitivity)
//   policy_probe TASK POLICY failures H EPISODES   (multi_insertion layouts) for
//       each episode that ends with a stage undone, what became of the peg of
//       the first undone stage: never lifted (grasp failed), still in the hand
//       (ran out of time carrying or aligning; with its xy error to the hole),
//       or lifted and let go off the hole; plus when the previous stage was done
#include <algorithm>
#include <cmath>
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
  // One probe episode: fixed h, its own reset and policy streams (777 / 778,
  // stream e); on_reset() after the reset, on_step(step index, result, action)
  // after every env step (obs holds the observation either time).
  std::vector<float> obs(spec.obs_dim);
  dehp::nn::MatrixF o(1, spec.obs_dim), chunk;
  auto run_episode = [&](int e, int h, const auto& on_reset, const auto& on_step) {
    dehp::Rng rng(777, e);
    std::vector<dehp::Rng> prng = {dehp::Rng(778, e)};
    env.Reset(&rng, obs.data());
    on_reset();
    int k = 0;
    for (bool done = false; !done;) {
      for (int j = 0; j < spec.obs_dim; ++j) o(0, j) = obs[j];
      sampler.SampleDdim(o, absl::MakeSpan(prng), &chunk);
      for (int a = 0; a < h && !done; ++a, ++k) {
        const float* act = chunk.data() + a * spec.action_dim;  // row-major (1, H*A)
        const auto r = env.Step(act, &rng, obs.data());
        done = r.done();
        on_step(k, r, act);
      }
    }
  };
  // multi_insertion's observation layout (actor/tasks/multi_insertion.h).
  constexpr int kFingers = 15, kPeg0 = 22, kPegStride = 7, kHole0 = 43, kHoleStride = 2;
  auto peg = [&](int p) { return obs.data() + kPeg0 + kPegStride * p; };
  auto hole = [&](int p) { return obs.data() + kHole0 + kHoleStride * p; };
  auto to_hand = [&](int p) {
    const float* q = peg(p);
    return std::hypot(std::hypot(q[0] - obs[0], q[1] - obs[1]), q[2] - obs[2]);
  };
  auto to_hole_xy = [&](int p) {
    return std::hypot(peg(p)[0] - hole(p)[0], peg(p)[1] - hole(p)[1]);
  };
  constexpr float kLifted = 0.02f;  // above its start height: the peg was picked up
  constexpr float kInHand = 0.03f;  // peg centre to grasp site: the peg is held

  if (std::string(argv[3]) == "failures") {
    const int h = argc > 4 ? std::atoi(argv[4]) : 4;
    const int episodes = argc > 5 ? std::atoi(argv[5]) : 50;
    int success = 0, never_lifted = 0, in_hand = 0, let_go = 0;
    for (int e = 0; e < episodes; ++e) {
      // Per peg: its start height and the highest it reached.
      float z0[3], zmax[3];
      int stages = 0, stage_step[3] = {-1, -1, -1};
      // When the peg of the current stage last left the hand after being lifted:
      // the step, the finger opening then and its xy distance to its hole.
      int drop_step = -1;
      float drop_fingers = 0, drop_to_hole = 0, drop_height = 0;
      // Gripper commands of the last 8 executed actions, and at the drop their
      // minimum and the step of the first one below 0.5 (a loosening grip).
      float grip_hist[8] = {1, 1, 1, 1, 1, 1, 1, 1};
      float drop_grip_min = 1;
      int drop_loosen = 0;
      bool held = false;
      auto start = [&] {
        for (int p = 0; p < 3; ++p) z0[p] = zmax[p] = peg(p)[2];
      };
      run_episode(e, h, start, [&](int k, const auto& r, const float* act) {
        grip_hist[k % 8] = act[6];
        for (int p = 0; p < 3; ++p) zmax[p] = std::max(zmax[p], peg(p)[2]);
        for (int s = stages; s < r.stages_done; ++s) stage_step[s] = k + 1;
        if (r.stages_done != stages) held = false, drop_step = -1;
        stages = r.stages_done;
        if (stages == 3) return;
        const bool near = to_hand(stages) < kInHand;
        if (near && zmax[stages] > z0[stages] + kLifted) held = true;
        if (held && !near) {
          held = false;
          drop_step = k + 1;
          drop_fingers = obs[kFingers];
          drop_to_hole = to_hole_xy(stages);
          drop_height = peg(stages)[2] - z0[stages];
          drop_grip_min = 1;
          drop_loosen = 0;
          for (int back = 0; back < 8 && back <= k; ++back) {
            const float g = grip_hist[(k - back) % 8];
            drop_grip_min = std::min(drop_grip_min, g);
            if (g < 0.5f) drop_loosen = back + 1;
          }
        }
      });
      if (stages == 3) {
        ++success;
        std::printf("ep %2d success, stages done at steps %d %d %d\n", e, stage_step[0],
                    stage_step[1], stage_step[2]);
        continue;
      }
      const int p = stages;  // the peg of the first undone stage
      const char* what;
      if (zmax[p] < z0[p] + kLifted) {
        what = "never lifted";
        ++never_lifted;
      } else if (to_hand(p) < kInHand) {
        what = "in the hand";
        ++in_hand;
      } else {
        what = "let go";
        ++let_go;
      }
      std::printf(
          "ep %2d stops at stage %d (previous done at step %d): peg %d %s, xy to hole %.1f mm, "
          "height over start %.1f mm",
          e, p + 1, p > 0 ? stage_step[p - 1] : 0, p + 1, what, 1e3 * to_hole_xy(p),
          1e3 * (peg(p)[2] - z0[p]));
      if (drop_step >= 0) {
        std::printf(
            "; left the hand at step %d, fingers %.1f mm, %.1f mm from the hole, %.1f mm over "
            "start, grip command min %.2f over the last 8 steps, below 0.5 for %d",
            drop_step, 1e3 * drop_fingers, 1e3 * drop_to_hole, 1e3 * drop_height, drop_grip_min,
            drop_loosen);
      }
      std::printf("\n");
    }
    std::printf(
        "%d episodes at h = %d: %d success; first undone peg never lifted %d, in the hand "
        "%d, let go %d\n",
        episodes, h, success, never_lifted, in_hand, let_go);
    return 0;
  }
  const int h = std::atoi(argv[3]);
  const int episodes = argc > 4 ? std::atoi(argv[4]) : 2;
  const int every = argc > 5 ? std::atoi(argv[5]) : 20;
  for (int e = 0; e < episodes; ++e) {
    run_episode(
        e, h, [] {},
        [&](int k, const auto& r, const float* act) {
          if (k % every == 0 || r.done()) {
            std::printf(
                "ep %d t %3d stages %d ee (%.3f %.3f %.3f) fing %.4f peg1 (%.3f %.3f %.3f) "
                "hole1 (%.3f %.3f) act (%.2f %.2f %.2f | %.2f)\n",
                e, k, r.stages_done, obs[0], obs[1], obs[2], obs[kFingers], peg(0)[0], peg(0)[1],
                peg(0)[2], hole(0)[0], hole(0)[1], act[0], act[1], act[2], act[6]);
          }
        });
  }
}

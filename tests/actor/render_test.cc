// Headless rendering of every task: frames are not blank (pixel variance)
// and the scene moves while the expert works (frame difference), with the
// overlay drawn.
#include <cmath>
#include <vector>

#include "actor/env.h"
#include "actor/render/offscreen_renderer.h"
#include "actor/task.h"
#include "common/rng.h"
#include "gtest/gtest.h"

namespace dehp::actor {
namespace {

double Variance(const std::vector<uint8_t>& f) {
  double mean = 0, var = 0;
  for (uint8_t c : f) mean += c;
  mean /= f.size();
  for (uint8_t c : f) var += (c - mean) * (c - mean);
  return var / f.size();
}

double MeanAbsDiff(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d += std::abs(static_cast<int>(a[i]) - b[i]);
  return d / a.size();
}

TEST(OffscreenRendererTest, EveryTaskRendersAndMoves) {
  for (const char* name :
       {"point_insert", "multi_insertion", "bimanual_insertion", "leg_assembly"}) {
    v1::TaskConfig config;
    config.set_name(name);
    absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
    ASSERT_TRUE(task.ok()) << task.status();
    absl::StatusOr<std::unique_ptr<OffscreenRenderer>> r =
        OffscreenRenderer::Create((*task)->model(), 160, 120);
    ASSERT_TRUE(r.ok()) << r.status();
    Env env(task->get(), 0.0);
    std::unique_ptr<Expert> expert = (*task)->NewExpert();
    Rng rng(3);
    const TaskSpec& spec = (*task)->spec();
    std::vector<float> obs(spec.obs_dim), action(spec.action_dim);
    env.Reset(&rng, obs.data());
    expert->Reset(env.task_env(), &rng);
    std::vector<uint8_t> first, later, overlaid;
    (*r)->Render(env.task_env().data(), nullptr, &first);
    ASSERT_EQ(first.size(), 160u * 120u * 3u);
    for (int t = 0; t < 60; ++t) {
      expert->Act(env.task_env(), action.data());
      if (env.Step(action.data(), &rng, obs.data()).done()) break;
    }
    (*r)->Render(env.task_env().data(), nullptr, &later);
    EXPECT_GT(Variance(first), 50.0) << name << ": a blank frame";
    EXPECT_GT(MeanAbsDiff(first, later), 0.3) << name << ": nothing moved in 60 expert steps";
    Overlay o;
    o.left = "step";
    o.right = "60";
    o.bar_fraction = 0.5f;
    o.bar_rgb = {1, 1, 0};
    (*r)->Render(env.task_env().data(), &o, &overlaid);
    EXPECT_GT(MeanAbsDiff(later, overlaid), 0.3) << name << ": no overlay drawn";
    // The bar: the bottom-left pixel is yellow.
    const size_t px = (119u * 160u + 2u) * 3u;
    EXPECT_GT(overlaid[px], 200);
    EXPECT_GT(overlaid[px + 1], 200);
    EXPECT_LT(overlaid[px + 2], 80);
  }
}

TEST(OffscreenRendererTest, RefusesAbsurdSizes) {
  v1::TaskConfig config;
  config.set_name("point_insert");
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  ASSERT_TRUE(task.ok());
  EXPECT_TRUE(absl::IsInvalidArgument(OffscreenRenderer::Create((*task)->model(), 8, 8).status()));
}

}  // namespace
}  // namespace dehp::actor

// What a demo file records for replay: every task names its observation keys
// (summing to obs_dim), and a state saved by GetSimState, set on a fresh
// mjData, reproduces the body poses and the rendered frame of the original.
#include <cmath>
#include <vector>

#include "actor/env.h"
#include "actor/mujoco_util.h"
#include "actor/render/offscreen_renderer.h"
#include "actor/task.h"
#include "common/rng.h"
#include "gtest/gtest.h"

namespace dehp::actor {
namespace {

TEST(SimStateTest, ObservationKeysCoverTheObservation) {
  for (const char* name :
       {"point_insert", "multi_insertion", "bimanual_insertion", "leg_assembly"}) {
    for (bool relative : {false, true}) {
      v1::TaskConfig config;
      config.set_name(name);
      if (relative && std::string(name) != "multi_insertion") continue;
      if (relative) config.mutable_multi_insertion()->set_relative_features(true);
      absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
      ASSERT_TRUE(task.ok()) << task.status();
      int sum = 0;
      for (const auto& [key, size] : (*task)->spec().obs_keys) {
        EXPECT_FALSE(key.empty());
        EXPECT_GT(size, 0) << key;
        sum += size;
      }
      EXPECT_EQ(sum, (*task)->spec().obs_dim) << name << (relative ? " (relative)" : "");
    }
  }
}

TEST(SimStateTest, ASavedStateReplaysThePosesAndTheFrame) {
  for (const char* name :
       {"point_insert", "multi_insertion", "bimanual_insertion", "leg_assembly"}) {
    v1::TaskConfig config;
    config.set_name(name);
    absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
    ASSERT_TRUE(task.ok()) << task.status();
    const mjModel* m = (*task)->model();
    Env env(task->get(), 0.0);
    std::unique_ptr<Expert> expert = (*task)->NewExpert();
    Rng rng(5);
    const TaskSpec& spec = (*task)->spec();
    std::vector<float> obs(spec.obs_dim), action(spec.action_dim);
    env.Reset(&rng, obs.data());
    expert->Reset(env.task_env(), &rng);
    for (int t = 0; t < 40; ++t) {
      expert->Act(env.task_env(), action.data());
      if (env.Step(action.data(), &rng, obs.data()).done()) break;
    }
    // The env's data, with positions recomputed (a task's control step may
    // leave them from before its last integration).
    MjDataPtr original(mj_copyData(nullptr, m, env.task_env().data()));
    mj_forward(m, original.get());
    std::vector<double> state(SimStateSize(m));
    GetSimState(m, env.task_env().data(), state.data());
    MjDataPtr fresh(mj_makeData(m));
    SetSimState(m, fresh.get(), state.data());
    EXPECT_EQ(fresh->time, original->time) << name;
    for (int i = 0; i < 3 * m->nbody; ++i) {
      ASSERT_NEAR(fresh->xpos[i], original->xpos[i], 1e-9) << name << " body " << i / 3;
    }
    // The state moved away from the initial one (the bodies are not all at
    // their defaults), so the comparison above means something.
    MjDataPtr initial(mj_makeData(m));
    mj_forward(m, initial.get());
    double moved = 0;
    for (int i = 0; i < 3 * m->nbody; ++i) moved += std::abs(fresh->xpos[i] - initial->xpos[i]);
    EXPECT_GT(moved, 1e-3) << name;

    absl::StatusOr<std::unique_ptr<OffscreenRenderer>> r = OffscreenRenderer::Create(m, 96, 72);
    ASSERT_TRUE(r.ok()) << r.status();
    std::vector<uint8_t> a, b;
    (*r)->Render(original.get(), nullptr, &a);
    (*r)->Render(fresh.get(), nullptr, &b);
    size_t differ = 0;
    for (size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
    EXPECT_LE(differ, a.size() / 1000) << name << ": the replayed frame differs";
  }
}

}  // namespace
}  // namespace dehp::actor

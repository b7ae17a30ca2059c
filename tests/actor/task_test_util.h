// Helpers shared by the task tests: build a task from config text, and run
// its scripted expert through Env for one episode, keeping every step.
#ifndef DEHP_TESTS_ACTOR_TASK_TEST_UTIL_H_
#define DEHP_TESTS_ACTOR_TASK_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/text_config.h"

namespace dehp::actor::testing {

// The task a config describes; a test failure, and null, if the task refuses
// it.
inline std::unique_ptr<Task> MustMakeTask(const v1::TaskConfig& config) {
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  EXPECT_TRUE(task.ok()) << task.status();
  return task.ok() ? std::move(*task) : nullptr;
}

// The same from TaskConfig text; a test failure, and null, if it does not
// parse.
inline std::unique_ptr<Task> MustMakeTask(const std::string& config_text) {
  v1::TaskConfig config;
  const absl::Status parsed = ParseTextConfig(config_text, "test", &config);
  EXPECT_TRUE(parsed.ok()) << parsed;
  return parsed.ok() ? MustMakeTask(config) : nullptr;
}

struct ExpertEpisode {
  bool success = false;
  bool terminated = false;
  bool truncated = false;
  bool warning = false;
  int steps = 0;
  std::vector<int> stages;              // after each step
  std::vector<float> rewards;           // of each step
  std::vector<std::vector<float>> obs;  // after each step
};

// One episode of the task's expert under action noise `noise`, drawing the
// reset, the expert's plan and the noise from `rng`. It ends when the episode
// does or, if max_steps > 0, after max_steps steps. `edit`, if given, may
// change the expert's action before each step.
inline ExpertEpisode RunExpert(const Task& task, double noise, Rng rng, int max_steps = 0,
                               const std::function<void(const TaskEnv&, float*)>& edit = {}) {
  Env env(&task, noise);
  std::unique_ptr<Expert> expert = task.NewExpert();
  std::vector<float> obs(task.spec().obs_dim), act(task.spec().action_dim);
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  ExpertEpisode e;
  for (;;) {
    expert->Act(env.task_env(), act.data());
    if (edit) edit(env.task_env(), act.data());
    const StepResult r = env.Step(act.data(), &rng, obs.data());
    e.stages.push_back(r.stages_done);
    e.rewards.push_back(r.reward);
    e.obs.push_back(obs);
    if (r.done() || (max_steps > 0 && env.t() >= max_steps)) {
      e.success = r.success;
      e.terminated = r.terminated;
      e.truncated = r.truncated;
      e.warning = r.warning;
      e.steps = env.t();
      return e;
    }
  }
}

}  // namespace dehp::actor::testing

#endif  // DEHP_TESTS_ACTOR_TASK_TEST_UTIL_H_

// The learner knows a task only by its facts (common/dehp/task_setup.h); the
// simulated tasks must agree with them, or actors would be refused.
#include "actor/task.h"
#include "common/dehp/task_setup.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(TaskFactsTest, EveryTaskAgreesWithItsFacts) {
  for (const char* name :
       {"point_insert", "multi_insertion", "bimanual_insertion", "leg_assembly"}) {
    for (int max_steps : {0, 77}) {
      v1::TaskConfig config;
      config.set_name(name);
      config.set_max_steps(max_steps);
      absl::StatusOr<std::unique_ptr<actor::Task>> task = actor::MakeTask(config);
      ASSERT_TRUE(task.ok()) << task.status();
      absl::StatusOr<TaskFacts> facts = TaskFactsFor(config);
      ASSERT_TRUE(facts.ok()) << facts.status();
      const actor::TaskSpec& spec = (*task)->spec();
      EXPECT_EQ(facts->name, spec.name);
      EXPECT_EQ(facts->num_stages, spec.num_stages) << name;
      EXPECT_EQ(facts->max_steps, spec.max_steps) << name << " max_steps " << max_steps;
      EXPECT_EQ(facts->reward_min, spec.reward_min) << name;
      EXPECT_EQ(facts->reward_max, spec.reward_max) << name;
    }
  }
}

TEST(TaskFactsTest, RefusesUnknownTasksAndBadLimits) {
  v1::TaskConfig config;
  config.set_name("pick_place");
  EXPECT_TRUE(absl::IsInvalidArgument(TaskFactsFor(config).status()));
  config.set_name("point_insert");
  config.set_max_steps(-1);
  EXPECT_TRUE(absl::IsInvalidArgument(TaskFactsFor(config).status()));
}

}  // namespace
}  // namespace dehp

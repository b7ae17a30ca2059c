#include "tools/dehp/horizon_trace.h"

#include <string>

#include "gtest/gtest.h"

namespace dehp::cli {
namespace {

ChunkTransition Chunk(int env, int64_t episode, int h, int stages_done_after) {
  ChunkTransition c;
  c.env = env;
  c.episode = episode;
  c.h = h;
  c.executed = h;
  c.stages_done = stages_done_after;
  c.obs.assign(28, 0.0f);
  return c;
}

actor::TaskSpec Spec(const char* name, int horizon) {
  actor::TaskSpec spec;
  spec.name = name;
  spec.num_stages = 3;
  spec.horizon = horizon;
  return spec;
}

// A task without a phase classifier gets its decisions grouped by the stage its
// episode works on: the stages done at the end of the env's previous chunk.
TEST(HorizonTraceTest, TasksWithoutPhasesAreGroupedByTheStageWorkedOn) {
  const actor::TaskSpec spec = Spec("bimanual_insertion", 16);
  HorizonTrace trace(spec, nullptr, nullptr);
  // seed index 1: aggregates only (the per-decision trace is seed 0, env 0).
  trace.Observe(1, Chunk(0, 0, 8, 0));   // stage1
  trace.Observe(1, Chunk(1, 0, 16, 2));  // stage1 (env 1), two stages done during it
  trace.Observe(1, Chunk(0, 0, 8, 1));   // stage1; stage 1 done during it
  trace.Observe(1, Chunk(0, 0, 2, 1));   // stage2
  trace.Observe(1, Chunk(1, 1, 10, 0));  // env 1's next episode starts again at stage1
  trace.Observe(1, Chunk(0, 0, 2, 2));   // stage2
  trace.Observe(1, Chunk(0, 0, 4, 3));   // stage3, and the episode succeeds
  const std::string json = trace.AggregateJson();
  EXPECT_NE(json.find("{\"phase\": \"stage1\", \"decisions\": 4, \"mean_h\": 10.500}"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("{\"phase\": \"stage2\", \"decisions\": 2, \"mean_h\": 2.000}"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("{\"phase\": \"stage3\", \"decisions\": 1, \"mean_h\": 4.000}"),
            std::string::npos)
      << json;
  // no distance bins: the feature has no meaning for this task
  EXPECT_NE(json.find("\"h_vs_target_distance\": []"), std::string::npos) << json;
  const std::string table = trace.Table();
  EXPECT_NE(table.find("by the stage the episode works on"), std::string::npos) << table;
  EXPECT_EQ(table.find("distance"), std::string::npos) << table;
}

// The seeds are kept apart: env 0 of another seed starts at stage1.
TEST(HorizonTraceTest, SeedsDoNotShareAnEnvsStage) {
  const actor::TaskSpec spec = Spec("leg_assembly", 32);
  HorizonTrace trace(spec, nullptr, nullptr);
  trace.Observe(1, Chunk(0, 0, 8, 2));
  trace.Observe(2, Chunk(0, 0, 30, 0));  // seed 2's env 0, episode 0: stage1
  const std::string json = trace.AggregateJson();
  EXPECT_NE(json.find("{\"phase\": \"stage1\", \"decisions\": 2, \"mean_h\": 19.000}"),
            std::string::npos)
      << json;
}

}  // namespace
}  // namespace dehp::cli

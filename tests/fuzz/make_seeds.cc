// Writes the seed corpus of tests/fuzz/corpus/: one valid input per parser,
// small enough that libFuzzer mutates it quickly.
//   fuzz_make_seeds DIR   -> DIR/transitions/*, DIR/files/*
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/checkpoint.h"
#include "common/dataset/demo_file.h"
#include "dehp/v1/service.pb.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

void Put(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  std::printf("wrote %s (%zu bytes)\n", path.c_str(), bytes.size());
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dehp;
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds DIR\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir / "transitions");
  std::filesystem::create_directories(dir / "files");

  // A valid batch: two chunks of one episode, the second ends it.
  v1::TransitionBatch b;
  b.set_actor_id("seed");
  b.set_incarnation_id(1);
  b.set_sequence(1);
  for (int k = 0; k < 2; ++k) {
    v1::ChunkTransitionProto* t = b.add_transitions();
    t->set_env_id(k);
    t->set_chunk_index(k);
    t->set_t_start(4 * k);
    for (int i = 0; i < fuzz::kObsDim; ++i) t->add_obs(0.1f * i);
    for (int i = 0; i < fuzz::kHorizon * fuzz::kActionDim; ++i) t->add_chunk(0.05f * i);
    t->set_h(3);
    t->set_executed(3);
    t->set_logp_old(-1.2f);
    t->set_reward_disc(k == 1 ? 0.9f : 0.0f);
    t->set_terminal(k == 1);
    t->set_stages_done(k);
    for (int i = 0; i < fuzz::kObsDim; ++i) t->add_next_obs(0.2f * i);
    t->set_policy_version(5);
  }
  b.set_iteration_end(true);
  b.set_iteration_version(5);
  b.mutable_summary()->set_episodes(1);
  b.mutable_summary()->set_successes(1);
  b.mutable_summary()->set_stage_fraction_sum(1.0);
  Put(dir / "transitions" / "valid_batch", b.SerializeAsString());

  // A learner checkpoint of the tiny learner: payload (kind 2) and the
  // whole file with its envelope (kind 0).
  std::unique_ptr<DehpLearner> learner = fuzz::TinyLearner();
  v1::LearnerCheckpoint c;
  learner->Save(&c);
  Put(dir / "files" / "learner_payload", std::string(1, '\2') + c.SerializeAsString());
  const std::string tmp = (dir / "tmp.ckpt").string();
  if (!WriteCheckpoint(tmp, c).ok()) return 1;
  Put(dir / "files" / "learner_envelope", std::string(1, '\0') + Slurp(tmp));
  std::filesystem::remove(tmp);

  // Two short demos (kind 3).
  const std::string h5 = (dir / "tmp.h5").string();
  DemoLayout layout;
  layout.obs_dim = fuzz::kObsDim;
  layout.action_dim = fuzz::kActionDim;
  layout.obs_keys = {{"a", 1}, {"b", fuzz::kObsDim - 1}};
  layout.state_dim = 2;
  layout.attrs = {{"task", "point_insert"}};
  layout.int_attrs = {{"seed", 1}};
  auto w = DemoWriter::Create(h5, layout, true);
  if (!w.ok()) return 1;
  for (int k = 0; k < 2; ++k) {
    Demo d;
    d.length = 3;
    d.obs.assign(3 * fuzz::kObsDim, 0.5f * k);
    d.final_obs.assign(fuzz::kObsDim, 0.25f * k);
    d.states.assign(3 * 2, 0.125 * k);
    d.actions.assign(3 * fuzz::kActionDim, 0.25f);
    d.rewards = {0, 0, 1};
    d.dones = {0, 0, 1};
    d.seed = k;
    d.success = true;
    if (!(*w)->Append(d).ok()) return 1;
  }
  if (!(*w)->Finish().ok()) return 1;
  Put(dir / "files" / "demos", std::string(1, '\3') + Slurp(h5));
  std::filesystem::remove(h5);
  return 0;
}

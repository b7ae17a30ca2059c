// Golden traces of the arm tasks' scripted experts (issue 19, item 5): the
// observation bytes, stage counts and episode ends of fixed seeds, hashed in
// windows of 64 control steps and compared against
// tests/actor/golden/arm_experts.txt. The published results (demos, base
// policies, sweeps, DEHP runs) depend on these numerics, so any refactor of
// the arm, the controller or the task layout must leave them unchanged.
//
// The builds are -march=x86-64-v3 (AVX2 + FMA) on every machine, so the
// traces hold across x86-64 CPUs; other builds (-DDEHP_NATIVE=ON, other
// architectures) may round differently and skip the test. When a change of
// the numerics is intended (and the results it invalidates are recorded),
// regenerate the file with
//   DEHP_GOLDEN_WRITE=1 build/tests/actor_golden_trace_test
// and say so in the commit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/env.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/text_config.h"

namespace dehp::actor {
namespace {

constexpr int kWindow = 64;  // control steps per hash
const char kGoldenPath[] = DEHP_SOURCE_DIR "/tests/actor/golden/arm_experts.txt";

struct Case {
  std::string name;    // the key in the golden file
  std::string config;  // TaskConfig text, or a path under DEHP_SOURCE_DIR
  double noise;
  uint64_t seed;
};

// The Table 1 task (its demos and every published multi_insertion_t1 number),
// the default multi_insertion, and the bimanual and leg_assembly tasks, which
// share the arm.
const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = {
      {"multi_insertion_rack_dt4.s0", "configs/multi_insertion_rack_dt4.textproto", 0.0, 11},
      {"multi_insertion_rack_dt4.s0.1", "configs/multi_insertion_rack_dt4.textproto", 0.1, 12},
      {"multi_insertion.s0.05", "name: 'multi_insertion'", 0.05, 13},
      {"bimanual_insertion.s0.05", "name: 'bimanual_insertion'", 0.05, 14},
      // Frozen 2026-12-19, after the controller moved inline (capsule_arm_osc.h)
      // and the expert into its own file; no leg_assembly result predates it.
      {"leg_assembly_low.s0.05", "configs/leg_assembly_low.textproto", 0.05, 15},
  };
  return cases;
}

v1::TaskConfig LoadConfig(const std::string& text_or_path) {
  v1::TaskConfig config;
  std::string text = text_or_path;
  if (text_or_path.rfind("configs/", 0) == 0) {
    std::ifstream in(std::string(DEHP_SOURCE_DIR) + "/" + text_or_path);
    std::stringstream s;
    s << in.rdbuf();
    text = s.str();
  }
  const absl::Status st = ParseTextConfig(text, text_or_path, &config);
  EXPECT_TRUE(st.ok()) << st;
  return config;
}

uint64_t Fnv1a(uint64_t h, const void* data, size_t n) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

// One line per window: "<case> <first step> <hash>", then "<case> end
// <steps> <stages> <success> <warning>".
std::vector<std::string> Trace(const Case& c) {
  auto task = MakeTask(LoadConfig(c.config));
  EXPECT_TRUE(task.ok()) << task.status();
  if (!task.ok()) return {};
  const TaskSpec& spec = (*task)->spec();
  // DEHP_GOLDEN_DUMP=PREFIX: the compiled model (PREFIX<case>.xml, .model.txt)
  // and the first window's state at full precision (.steps.txt), to diff two
  // builds when a trace changes.
  const char* dump_prefix = std::getenv("DEHP_GOLDEN_DUMP");
  std::ofstream dump;
  if (dump_prefix != nullptr) {
    char err[200];
    const std::string base = absl::StrCat(dump_prefix, c.name);
    mj_saveLastXML((base + ".xml").c_str(), (*task)->model(), err, sizeof(err));
    mj_printModel((*task)->model(), (base + ".model.txt").c_str());
    dump.open(base + ".steps.txt");
  }
  Env env(task->get(), c.noise);
  auto expert = (*task)->NewExpert();
  std::vector<float> obs(spec.obs_dim), act(spec.action_dim);
  Rng rng(7, c.seed);
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  std::vector<std::string> lines;
  uint64_t h = Fnv1a(1469598103934665603ull, obs.data(), obs.size() * sizeof(float));
  int start = 0;
  for (;;) {
    expert->Act(env.task_env(), act.data());
    const StepResult r = env.Step(act.data(), &rng, obs.data());
    h = Fnv1a(h, act.data(), act.size() * sizeof(float));
    h = Fnv1a(h, obs.data(), obs.size() * sizeof(float));
    h = Fnv1a(h, &r.stages_done, sizeof(r.stages_done));
    if (dump.is_open() && env.t() <= kWindow) {
      const mjData* d = env.task_env().data();
      const mjModel* m = (*task)->model();
      dump << "t " << env.t() << "\nobs";
      for (float v : obs) dump << absl::StrFormat(" %.9g", v);
      dump << "\naction";
      for (float v : act) dump << absl::StrFormat(" %.9g", v);
      dump << "\nctrl";
      for (int i = 0; i < m->nu; ++i) dump << absl::StrFormat(" %.17g", d->ctrl[i]);
      dump << "\nqpos";
      for (int i = 0; i < m->nq; ++i) dump << absl::StrFormat(" %.17g", d->qpos[i]);
      dump << "\n";
    }
    const bool window_full = env.t() - start == kWindow;
    if (window_full || r.done()) {
      lines.push_back(absl::StrFormat("%s %d %016x", c.name, start, h));
      start = env.t();
      h = 1469598103934665603ull;
    }
    if (r.done()) {
      lines.push_back(absl::StrFormat("%s end %d %d %d %d", c.name, env.t(), r.stages_done,
                                      r.success ? 1 : 0, r.warning ? 1 : 0));
      return lines;
    }
  }
}

std::map<std::string, std::vector<std::string>> ReadGolden() {
  std::map<std::string, std::vector<std::string>> golden;
  std::ifstream in(kGoldenPath);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    golden[line.substr(0, line.find(' '))].push_back(line);
  }
  return golden;
}

TEST(GoldenTraceTest, ArmExpertsReproduceTheirTraces) {
#ifndef DEHP_GOLDEN_TRACES_HOLD
  GTEST_SKIP() << "the traces are for the default -march=x86-64-v3 build; this one may round "
                  "differently";
#endif
  if (std::getenv("DEHP_GOLDEN_WRITE") != nullptr) {
    std::ofstream out(kGoldenPath);
    out << "# Golden expert traces (tests/actor/golden_trace_test.cc): FNV-1a 64 of the\n"
           "# observation, action and stage bytes per 64 control steps, then the episode end.\n";
    for (const Case& c : Cases()) {
      for (const std::string& l : Trace(c)) out << l << "\n";
    }
    ASSERT_TRUE(out.good()) << kGoldenPath;
    GTEST_SKIP() << "wrote " << kGoldenPath;
  }
  const auto golden = ReadGolden();
  ASSERT_FALSE(golden.empty()) << "no golden traces in " << kGoldenPath;
  for (const Case& c : Cases()) {
    SCOPED_TRACE(c.name);
    const auto it = golden.find(c.name);
    ASSERT_NE(it, golden.end()) << "no golden trace for " << c.name;
    const std::vector<std::string> got = Trace(c);
    const std::vector<std::string>& want = it->second;
    for (size_t i = 0; i < std::min(got.size(), want.size()); ++i) {
      // The first window that differs says where the numerics changed.
      ASSERT_EQ(got[i], want[i]) << "first difference in window " << i
                                 << " (control steps from the number shown)";
    }
    EXPECT_EQ(got.size(), want.size());
  }
}

// The hash sees every byte: one float's last bit changes the window.
TEST(GoldenTraceTest, HashSeesOneUlp) {
  float a = 0.25f, b = std::nextafter(a, 1.0f);
  EXPECT_NE(Fnv1a(1469598103934665603ull, &a, 4), Fnv1a(1469598103934665603ull, &b, 4));
}

}  // namespace
}  // namespace dehp::actor

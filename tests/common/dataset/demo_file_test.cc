#include "common/dataset/demo_file.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

constexpr int kObs = 5, kAct = 3, kState = 4;

float ObsValue(int t, int i, int k) { return 0.01f * (t + 1) * (i + 1) + k; }

Demo MakeDemo(int length, int k) {
  Demo d;
  d.length = length;
  for (int t = 0; t < length; ++t) {
    for (int i = 0; i < kObs; ++i) d.obs.push_back(ObsValue(t, i, k));
    for (int i = 0; i < kAct; ++i) d.actions.push_back(0.9f * std::sin(0.1f * t + i + k));
    for (int i = 0; i < kState; ++i) d.states.push_back(0.001 * t + 0.1 * i + k);
    d.rewards.push_back(t == length - 1 ? 1.0f : 0.0f);
    d.dones.push_back(t == length - 1);
  }
  for (int i = 0; i < kObs; ++i) d.final_obs.push_back(ObsValue(length, i, k));
  d.seed = 1000 + k;
  d.success = k % 2 == 0;
  return d;
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

DemoLayout Layout() {
  DemoLayout l;
  l.obs_dim = kObs;
  l.action_dim = kAct;
  l.obs_keys = {{"pos", 2}, {"vel", 3}};
  l.state_dim = kState;
  l.attrs = {{"task", "point_insert"}, {"env_args", "{}"}};
  l.int_attrs = {{"seed", 7}};
  l.float_attrs = {{"action_noise", 0.05}};
  return l;
}

std::string Write(const std::string& name, float marker_action = 0.0f, float marker_obs = 0.0f) {
  const std::string path = TempPath(name);
  std::filesystem::remove(path);
  auto w = DemoWriter::Create(path, Layout(), /*overwrite=*/true);
  EXPECT_TRUE(w.ok()) << w.status();
  for (int k = 0; k < 4; ++k) {
    Demo d = MakeDemo(40 + k, k);
    if (k == 2) {
      d.actions[7] = marker_action;
      d.obs[1] = marker_obs;  // obs[0] only: next_obs starts at obs[1]
    }
    EXPECT_TRUE((*w)->Append(d).ok());
  }
  EXPECT_TRUE((*w)->Finish().ok());
  return path;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Replaces the one occurrence of float `from` in the file by `to`.
void Patch(const std::string& path, float from, float to) {
  std::string bytes = ReadBytes(path);
  const std::string f(reinterpret_cast<const char*>(&from), 4);
  const size_t at = bytes.find(f);
  ASSERT_NE(at, std::string::npos);
  ASSERT_EQ(bytes.find(f, at + 1), std::string::npos) << "marker not unique";
  std::memcpy(&bytes[at], &to, 4);
  WriteBytes(path, bytes);
}

bool SameDemos(const DemoSet& a, const DemoSet& b) {
  if (a.demos.size() != b.demos.size() || a.attrs != b.attrs || a.int_attrs != b.int_attrs ||
      a.float_attrs != b.float_attrs || a.obs_keys != b.obs_keys || a.state_dim != b.state_dim)
    return false;
  for (size_t k = 0; k < a.demos.size(); ++k) {
    const Demo &x = a.demos[k], &y = b.demos[k];
    if (x.length != y.length || x.obs != y.obs || x.actions != y.actions ||
        x.rewards != y.rewards || x.dones != y.dones || x.seed != y.seed ||
        x.success != y.success || x.final_obs != y.final_obs || x.states != y.states)
      return false;
  }
  return true;
}

TEST(DemoFileTest, RoundTripKeepsEveryField) {
  const std::string path = Write("round.h5");
  absl::StatusOr<DemoSet> s = ReadDemos(path);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->demos.size(), 4u);
  EXPECT_EQ(s->demos[3].seed, 1003u);
  EXPECT_TRUE(s->demos[2].success);
  EXPECT_FALSE(s->demos[1].success);
  EXPECT_EQ(s->attrs.at("task"), "point_insert");
  EXPECT_EQ(s->int_attrs.at("seed"), 7);
  EXPECT_EQ(s->float_attrs.at("action_noise"), 0.05);
  EXPECT_EQ(s->attrs.count("obs_keys"), 0u);  // the writer's own, returned as obs_keys
  EXPECT_EQ(s->obs_keys, Layout().obs_keys);
  EXPECT_EQ(s->obs_dim, kObs);
  EXPECT_EQ(s->state_dim, kState);
  // Every array comes back as written, the observation reassembled from its
  // keys in order and the last next_obs row as final_obs.
  for (int k = 0; k < 4; ++k) {
    Demo want = MakeDemo(40 + k, k);
    if (k == 2) {
      want.actions[7] = 0.0f;  // Write()'s markers
      want.obs[1] = 0.0f;
    }
    const Demo& got = s->demos[k];
    EXPECT_EQ(got.obs, want.obs) << k;
    EXPECT_EQ(got.final_obs, want.final_obs) << k;
    EXPECT_EQ(got.states, want.states) << k;
  }
}

TEST(DemoFileTest, TheWriterRefusesABadLayout) {
  DemoLayout l = Layout();
  l.obs_keys = {{"pos", 2}, {"vel", 2}};  // covers 4 of 5
  EXPECT_FALSE(DemoWriter::Create(TempPath("bad_layout.h5"), l, true).ok());
  l.obs_keys = {{"pos", 2}, {"pos", 3}};
  EXPECT_FALSE(DemoWriter::Create(TempPath("bad_layout.h5"), l, true).ok());
  l = Layout();
  l.int_attrs["total"] = 3;  // the writer's own
  EXPECT_FALSE(DemoWriter::Create(TempPath("bad_layout.h5"), l, true).ok());
  auto w = DemoWriter::Create(TempPath("bad_layout.h5"), Layout(), true);
  ASSERT_TRUE(w.ok());
  Demo d = MakeDemo(5, 0);
  d.final_obs.clear();
  EXPECT_FALSE((*w)->Append(d).ok());
  d = MakeDemo(5, 0);
  d.states.pop_back();
  EXPECT_FALSE((*w)->Append(d).ok());
}

TEST(DemoFileTest, AChangedValueFailsTheChecksum) {
  const std::string path = Write("flip.h5", 0.123f, 1234.5f);
  ASSERT_TRUE(ReadDemos(path).ok());
  Patch(path, 1234.5f, 1234.25f);  // plausible, in range: only the checksum sees it
  absl::StatusOr<DemoSet> s = ReadDemos(path);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsDataLoss(s.status())) << s.status();
  EXPECT_NE(s.status().message().find("demo_2"), absl::string_view::npos) << s.status();
}

TEST(DemoFileTest, AnAbsurdActionIsRefusedWithItsPlace) {
  const std::string path = Write("absurd.h5", 0.123f, 1234.5f);
  Patch(path, 0.123f, 3e38f);
  absl::StatusOr<DemoSet> s = ReadDemos(path);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsInvalidArgument(s.status())) << s.status();
  EXPECT_NE(s.status().message().find("actions[2, 1]"), absl::string_view::npos) << s.status();
}

TEST(DemoFileTest, TheWriterRefusesOutOfRangeValues) {
  auto w = DemoWriter::Create(TempPath("bad_writer.h5"), Layout(), true);
  ASSERT_TRUE(w.ok());
  Demo d = MakeDemo(5, 0);
  d.actions[0] = 1.5f;
  EXPECT_FALSE((*w)->Append(d).ok());
}

TEST(DemoFileTest, AFileThatCrashesLibhdf5IsRefusedNotFatal) {
  // Found by tests/fuzz (fuzz_files): one flipped bit in a demo file made
  // libhdf5 1.10 dereference a null pointer inside H5Aexists (under ASan;
  // without it the same file reads as a missing dataset). Refused either way.
  const std::string path = std::string(DEHP_SOURCE_DIR) + "/tests/data/demos_hdf5_crash.h5";
  absl::StatusOr<DemoSet> s = ReadDemos(path);
  EXPECT_FALSE(s.ok());
  // A reader that crashes (forced here) is an error for the caller, which
  // goes on running.
  const std::string good = Write("good_for_crash.h5");
  setenv("DEHP_TEST_DEMO_READER_CRASH", "1", 1);
  s = ReadDemos(good);
  unsetenv("DEHP_TEST_DEMO_READER_CRASH");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsDataLoss(s.status())) << s.status();
  EXPECT_NE(s.status().message().find("HDF5 library crashed"), absl::string_view::npos);
  EXPECT_TRUE(ReadDemos(good).ok());
}

TEST(DemoFileTest, RandomCorruptionsAreRefusedOrChangeNothing) {
  const std::string path = Write("fuzz.h5");
  absl::StatusOr<DemoSet> clean = ReadDemos(path);
  ASSERT_TRUE(clean.ok());
  const std::string bytes = ReadBytes(path);
  std::mt19937_64 rng(7);
  int refused = 0, unchanged = 0;
  const std::string copy = TempPath("fuzz_copy.h5");
  for (int trial = 0; trial < 60; ++trial) {
    std::string b = bytes;
    const size_t at = rng() % (b.size() - 64);
    for (size_t i = 0; i < 64; ++i) b[at + i] = static_cast<char>(rng());
    WriteBytes(copy, b);
    absl::StatusOr<DemoSet> s = ReadDemos(copy);
    if (!s.ok()) {
      ++refused;
      continue;
    }
    // Accepted: then it must be exactly the original data (the corruption
    // hit bytes no demo reads), never a silently different dataset.
    ASSERT_TRUE(SameDemos(*clean, *s))
        << "trial " << trial << ": 64 bytes at " << at << " changed the data without an error";
    ++unchanged;
  }
  EXPECT_GT(refused, 0);
  std::printf("60 random 64-byte corruptions: %d refused, %d without effect\n", refused, unchanged);
}

}  // namespace
}  // namespace dehp

#include "common/npy.h"

#include <unistd.h>

#include "common/file_io.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

std::string TempPath(const std::string& name) {
  return "/tmp/dehp_npy_" + std::to_string(::getpid()) + "_" + name;
}

TEST(NpyTest, RoundTripsFloatAndIntArrays) {
  const std::string p = TempPath("f.npy");
  const float data[6] = {1, 2, 3, 4, 5, -6.5f};
  ASSERT_TRUE(WriteNpy(p, {2, 3}, data).ok());
  absl::StatusOr<NpyArray> a = ReadNpy(p);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->descr, "<f4");
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(*a->AsFloat(), std::vector<float>(data, data + 6));
  const int64_t ints[2] = {-1, 99};
  ASSERT_TRUE(WriteNpy(p, {2}, ints).ok());
  EXPECT_EQ(*ReadNpy(p)->AsInt64(), (std::vector<int64_t>{-1, 99}));
  const float scalar = 3.5f;
  ASSERT_TRUE(WriteNpy(p, {}, &scalar).ok());
  EXPECT_TRUE(ReadNpy(p)->shape.empty());
  ::unlink(p.c_str());
}

TEST(NpyTest, RejectsGarbageAndShortData) {
  const std::string p = TempPath("bad.npy");
  ASSERT_TRUE(WriteFileAtomic(p, "definitely not numpy").ok());
  EXPECT_EQ(ReadNpy(p).status().code(), absl::StatusCode::kInvalidArgument);
  const float data[4] = {1, 2, 3, 4};
  ASSERT_TRUE(WriteNpy(p, {4}, data).ok());
  std::string bytes = *ReadFile(p);
  ASSERT_TRUE(WriteFileAtomic(p, bytes.substr(0, bytes.size() - 4)).ok());
  absl::Status s = ReadNpy(p).status();
  EXPECT_NE(s.message().find("bytes"), absl::string_view::npos) << s;
  ::unlink(p.c_str());
}

}  // namespace
}  // namespace dehp

#include "tools/dehp/progress.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "gtest/gtest.h"

namespace dehp::cli {
namespace {

// A Progress that draws into a temporary file on a clock the test moves.
class ProgressTest : public ::testing::Test {
 protected:
  void SetUp() override {
    file_ = std::tmpfile();
    ASSERT_NE(file_, nullptr);
  }
  void TearDown() override {
    if (file_ != nullptr) std::fclose(file_);
  }

  Progress Make(int64_t total, bool tty) {
    Progress::Sink sink;
    sink.out = file_;
    sink.tty = tty ? 1 : 0;
    sink.now = [this] { return now_; };
    return Progress("work", total, sink);
  }

  std::string Text() {
    std::fflush(file_);
    std::rewind(file_);
    std::string text;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), file_)) > 0) text.append(buf, n);
    return text;
  }

  std::vector<std::string> Lines() { return absl::StrSplit(Text(), '\n', absl::SkipEmpty()); }

  std::FILE* file_ = nullptr;
  absl::Time now_ = absl::FromUnixSeconds(1'000'000);
};

TEST_F(ProgressTest, AFastLoopInALogGetsOneLinePerTenth) {
  Progress p = Make(1000, /*tty=*/false);
  for (int done = 1; done <= 1000; ++done) {
    now_ += absl::Milliseconds(1);
    p.Update(done, "");
  }
  const std::vector<std::string> lines = Lines();
  ASSERT_EQ(lines.size(), 11u) << Text();  // tenths 0 (the first update) to 10
  EXPECT_NE(lines.front().find("work [........................] 1/1000"), std::string::npos)
      << lines.front();
  EXPECT_NE(lines.back().find("1000/1000"), std::string::npos) << lines.back();
}

TEST_F(ProgressTest, ASlowLoopInALogStillGetsALineAMinute) {
  // 100 units, one every 30 s: a tenth takes 5 minutes, so a line only per
  // tenth would leave the log silent for 5 minutes at a time.
  Progress p = Make(100, /*tty=*/false);
  std::vector<absl::Time> drawn;
  for (int done = 0; done < 100; ++done) {
    const size_t before = Lines().size();
    p.Update(done, "loss 0.5");
    if (Lines().size() > before) drawn.push_back(now_);
    now_ += absl::Seconds(30);
  }
  ASSERT_EQ(drawn.size(), 50u) << Text();  // every second update: each minute
  for (size_t i = 1; i < drawn.size(); ++i) {
    EXPECT_EQ(drawn[i] - drawn[i - 1], absl::Minutes(1)) << "line " << i;
  }
  EXPECT_NE(Lines().back().find("loss 0.5"), std::string::npos);
}

TEST_F(ProgressTest, ATenthLineRestartsTheMinute) {
  // One unit every 25 s: a tenth (10 units) is 250 s, out of step with the minute.
  Progress p = Make(100, /*tty=*/false);
  std::vector<int> drawn;
  for (int done = 0; done < 100; ++done) {
    const size_t before = Lines().size();
    p.Update(done, "");
    if (Lines().size() > before) drawn.push_back(done);
    now_ += absl::Seconds(25);
  }
  for (int tenth = 10; tenth < 100; tenth += 10) {
    // the tenth gets its line; the next comes with the first update a minute after it
    auto it = std::find(drawn.begin(), drawn.end(), tenth);
    ASSERT_NE(it, drawn.end()) << "no line at unit " << tenth;
    ASSERT_NE(it + 1, drawn.end());
    EXPECT_EQ(*(it + 1), tenth + 3) << "after the tenth at unit " << tenth;
  }
  for (size_t i = 1; i < drawn.size(); ++i) EXPECT_LE(drawn[i] - drawn[i - 1], 3) << "line " << i;
}

TEST_F(ProgressTest, ATerminalIsRedrawnInPlaceAtMostFiveTimesASecond) {
  Progress p = Make(1000, /*tty=*/true);
  for (int done = 1; done <= 1000; ++done) {
    now_ += absl::Milliseconds(10);  // 10 s in all
    p.Update(done, "");
  }
  const std::string text = Text();
  EXPECT_EQ(text.find('\n'), std::string::npos);  // one line, redrawn
  std::vector<std::string> frames = absl::StrSplit(text, '\r', absl::SkipEmpty());
  EXPECT_EQ(frames.size(), 50u);  // 10 s at one frame per 200 ms
}

TEST_F(ProgressTest, FinishPrintsTheTotalAndTheTime) {
  Progress p = Make(60000, /*tty=*/false);
  now_ += absl::Seconds(90);
  p.Finish("loss 0.08");
  EXPECT_EQ(Text(), "work done: 60000 in 90.0s loss 0.08\n");
}

TEST_F(ProgressTest, AResumedRunCountsOnlyItsOwnWork) {
  // 60000 units were done before; this run does 6000 more in 60 s, 100 a second,
  // so 54000 are left: 540 s. Counting the resumed units would show 1100/s and 49 s.
  Progress p = Make(120000, /*tty=*/false);
  p.ResumeAt(60000);
  now_ += absl::Seconds(60);
  p.Update(66000, "");
  const std::vector<std::string> lines = Lines();
  ASSERT_EQ(lines.size(), 1u) << Text();
  EXPECT_NE(lines[0].find("66000/120000 100/s eta 540s"), std::string::npos) << lines[0];
  now_ += absl::Seconds(540);
  p.Finish("");
  EXPECT_NE(Text().find("work done: 60000 in 600.0s (resumed at 60000)"), std::string::npos)
      << Text();
}

TEST(RemainingTimeTest, MeasuresTheRateFromTheFirstSample) {
  RemainingTime r;
  const absl::Time t0 = absl::FromUnixSeconds(1'000'000);
  // A resumed run: 600 of 1000 iterations were done before this one started.
  EXPECT_FALSE(r.Sample(600, 1000, t0).has_value());
  EXPECT_FALSE(r.Sample(600, 1000, t0 + absl::Seconds(5)).has_value());  // no progress yet
  // 10 iterations in 20 s: 2 s each, 390 left.
  const std::optional<absl::Duration> left = r.Sample(610, 1000, t0 + absl::Seconds(20));
  ASSERT_TRUE(left.has_value());
  EXPECT_EQ(*left, absl::Seconds(780));
  // Past the target (a learner that overshoots) is no time left, not a negative one.
  EXPECT_EQ(r.Sample(1010, 1000, t0 + absl::Seconds(60)), absl::ZeroDuration());
  // A count that goes back (the learner restarted from an older checkpoint) starts over.
  EXPECT_FALSE(r.Sample(500, 1000, t0 + absl::Seconds(70)).has_value());
  EXPECT_EQ(r.Sample(501, 1000, t0 + absl::Seconds(71)), absl::Seconds(499));
}

TEST(ShortDurationTest, ReadsAtAGlance) {
  EXPECT_EQ(ShortDuration(absl::Seconds(45)), "45s");
  EXPECT_EQ(ShortDuration(absl::Seconds(750)), "12m30s");
  EXPECT_EQ(ShortDuration(absl::Seconds(3900)), "1h05m");
  EXPECT_EQ(ShortDuration(-absl::Seconds(3)), "0s");
}

}  // namespace
}  // namespace dehp::cli

#include "learner/service/evaluation_board.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

v1::Evaluation Eval(int64_t version, double success) {
  v1::Evaluation e;
  e.set_version(version);
  e.set_episodes(100);
  e.set_success(success);
  e.set_stage_success(success);
  e.set_mean_h(3.5);
  e.set_calls_per_episode(40);
  e.set_seconds(12);
  e.set_time(1.8e9);
  return e;
}

v1::EvaluationReport Report(const v1::Evaluation& last, const v1::Evaluation& best) {
  v1::EvaluationReport r;
  *r.mutable_last() = last;
  *r.mutable_best() = best;
  return r;
}

TEST(EvaluationBoardTest, KeepsTheReportForStatusAndHandsItOnceToMetrics) {
  EvaluationBoard board(8);
  v1::LearnerStatus st;
  board.FillStatus(&st);
  EXPECT_EQ(st.evaluations(), 0);
  EXPECT_FALSE(st.has_last_evaluation());
  v1::EvaluationReport taken;
  EXPECT_FALSE(board.TakePending(&taken));

  ASSERT_TRUE(board.Record(Report(Eval(20, 0.4), Eval(10, 0.6)), 25).ok());
  st.Clear();
  board.FillStatus(&st);
  EXPECT_EQ(st.evaluations(), 1);
  EXPECT_EQ(st.last_evaluation().version(), 20);
  EXPECT_EQ(st.best_evaluation().version(), 10);
  EXPECT_DOUBLE_EQ(st.best_evaluation().success(), 0.6);
  ASSERT_TRUE(board.TakePending(&taken));
  EXPECT_EQ(taken.last().version(), 20);
  EXPECT_FALSE(board.TakePending(&taken));  // once

  ASSERT_TRUE(board.Record(Report(Eval(30, 0.7), Eval(30, 0.7)), 30).ok());
  ASSERT_TRUE(board.TakePending(&taken));
  EXPECT_EQ(taken.best().version(), 30);
  st.Clear();
  board.FillStatus(&st);
  EXPECT_EQ(st.evaluations(), 2);
}

TEST(EvaluationBoardTest, RefusesReportsThatCannotBeTrueAndStaysUnchanged) {
  EvaluationBoard board(8);
  ASSERT_TRUE(board.Record(Report(Eval(10, 0.5), Eval(10, 0.5)), 10).ok());
  v1::EvaluationReport pending;
  ASSERT_TRUE(board.TakePending(&pending));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* what;
    v1::EvaluationReport report;
  };
  std::vector<Case> cases;
  cases.push_back({"version", Report(Eval(11, 0.5), Eval(10, 0.5))});  // not published yet
  cases.push_back({"version", Report(Eval(-1, 0.5), Eval(10, 0.5))});
  cases.push_back({"success", Report(Eval(10, 1.5), Eval(10, 1.5))});
  cases.push_back({"success", Report(Eval(10, nan), Eval(10, 0.5))});
  cases.push_back({"below last", Report(Eval(10, 0.6), Eval(5, 0.5))});
  v1::Evaluation h0 = Eval(10, 0.5);
  h0.set_mean_h(0.5);
  cases.push_back({"mean_h", Report(h0, Eval(10, 0.5))});
  v1::Evaluation h9 = Eval(10, 0.5);
  h9.set_mean_h(9);  // above H
  cases.push_back({"mean_h", Report(Eval(10, 0.5), h9)});
  v1::Evaluation none = Eval(10, 0.5);
  none.set_episodes(0);
  cases.push_back({"episodes", Report(none, Eval(10, 0.5))});
  v1::EvaluationReport half;
  *half.mutable_last() = Eval(10, 0.5);
  cases.push_back({"both last and best", half});
  for (const Case& c : cases) {
    const absl::Status s = board.Record(c.report, 10);
    EXPECT_TRUE(absl::IsInvalidArgument(s)) << c.what;
    EXPECT_NE(s.message().find(c.what), absl::string_view::npos) << s.message();
  }
  EXPECT_FALSE(board.TakePending(&pending));
  v1::LearnerStatus st;
  board.FillStatus(&st);
  EXPECT_EQ(st.evaluations(), 1);
  EXPECT_DOUBLE_EQ(st.last_evaluation().success(), 0.5);
}

}  // namespace
}  // namespace dehp::service

#include "learner/service/iteration_buffer.h"

#include <atomic>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

v1::TransitionBatch Batch(const std::string& actor, uint64_t incarnation, int n, int64_t version,
                          bool end) {
  v1::TransitionBatch b;
  b.set_actor_id(actor);
  b.set_incarnation_id(incarnation);
  for (int i = 0; i < n; ++i) {
    v1::ChunkTransitionProto* t = b.add_transitions();
    t->set_env_id(i % 2);
    t->set_policy_version(version);
  }
  b.set_iteration_end(end);
  b.set_iteration_version(version);
  b.mutable_summary()->set_episodes(end ? 2 : 0);
  return b;
}

std::vector<ChunkTransition> Decoded(const v1::TransitionBatch& b) {
  std::vector<ChunkTransition> out(b.transitions_size());
  for (int i = 0; i < b.transitions_size(); ++i) out[i].env = b.transitions(i).env_id();
  return out;
}

absl::StatusOr<IterationBuffer::OfferOutcome> Offer(IterationBuffer* buf,
                                                    const v1::TransitionBatch& b) {
  return buf->Offer(b, Decoded(b), nullptr, [] {});
}

TEST(IterationBufferTest, IterationIsReadyOnlyWhenEveryExpectedActorEnded) {
  IterationBuffer buf({/*expected_actors=*/2, 0, 1000, /*envs_per_actor=*/2}, 0);
  buf.Register("b", 1);
  buf.Register("a", 2);
  ASSERT_TRUE(Offer(&buf, Batch("b", 1, 3, 0, true)).ok());
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));
  ASSERT_TRUE(Offer(&buf, Batch("a", 2, 2, 0, true)).ok());
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  // Actors in id order; b's envs are remapped past a's.
  ASSERT_EQ(it.transitions.size(), 5u);
  EXPECT_EQ(it.actors, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(it.transitions[0].env, 0);
  EXPECT_EQ(it.transitions[2].env, 2);
  EXPECT_EQ(it.transitions[3].env, 3);
  EXPECT_EQ(it.summary.episodes(), 4);
}

TEST(IterationBufferTest, OldVersionsAreStaleAndDropped) {
  IterationBuffer buf({1, 0, 1000, 2}, 0);
  buf.Register("a", 1);
  buf.Advance(2);
  absl::StatusOr<IterationBuffer::OfferOutcome> r = Offer(&buf, Batch("a", 1, 4, 1, true));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->stale, 4);
  EXPECT_EQ(r->accepted, 0);
  EXPECT_EQ(buf.stale_chunks(), 4);
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));
}

TEST(IterationBufferTest, UnknownIncarnationIsInvalid) {
  IterationBuffer buf({1, 0, 1000, 2}, 0);
  buf.Register("a", 1);
  EXPECT_TRUE(absl::IsInvalidArgument(Offer(&buf, Batch("a", 9, 1, 0, false)).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(Offer(&buf, Batch("z", 1, 1, 0, false)).status()));
}

TEST(IterationBufferTest, NewIncarnationDropsWhatTheOldOneSent) {
  IterationBuffer buf({1, 0, 1000, 2}, 0);
  buf.Register("a", 1);
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 3, 0, false)).ok());
  buf.Register("a", 2);
  EXPECT_EQ(buf.buffered_chunks(), 0);
  ASSERT_TRUE(Offer(&buf, Batch("a", 2, 1, 0, true)).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 1u);
}

TEST(IterationBufferTest, FullBufferDefersTheBatchUntilSpaceFrees) {
  IterationBuffer buf({/*expected_actors=*/2, 0, /*max_chunks=*/4, 2}, 0);
  buf.Register("a", 1);
  buf.Register("b", 1);
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 3, 0, false)).ok());
  std::atomic<int> woken{0};
  const v1::TransitionBatch big = Batch("b", 1, 2, 0, false);
  absl::StatusOr<IterationBuffer::OfferOutcome> r =
      buf.Offer(big, Decoded(big), &woken, [&woken] { ++woken; });
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->result, IterationBuffer::OfferResult::kFull);
  EXPECT_EQ(buf.buffered_chunks(), 3);
  EXPECT_EQ(woken.load(), 0);
  buf.Close();  // frees every waiter
  EXPECT_EQ(woken.load(), 1);
  EXPECT_TRUE(absl::IsUnavailable(Offer(&buf, big).status()));
}

TEST(IterationBufferTest, CancelledWaiterIsNeverWoken) {
  IterationBuffer buf({2, 0, 1, 2}, 0);
  buf.Register("a", 1);
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 1, 0, false)).ok());
  int woken = 0;
  const v1::TransitionBatch b = Batch("a", 1, 1, 0, false);
  ASSERT_EQ(buf.Offer(b, Decoded(b), &woken, [&woken] { ++woken; })->result,
            IterationBuffer::OfferResult::kFull);
  EXPECT_TRUE(buf.CancelWait(&woken));
  buf.Close();
  EXPECT_EQ(woken, 0);
}

TEST(IterationBufferTest, ChunkCountEndsAnIterationEarly) {
  IterationBuffer buf({2, /*chunks_per_iteration=*/4, 1000, 2}, 0);
  buf.Register("a", 1);
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 5, 0, false)).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 5u);
  // Until the learner advances, late chunks of the taken version are stale.
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 2, 0, true))->stale, 2);
}

}  // namespace
}  // namespace dehp::service

#include "learner/service/iteration_buffer.h"

#include <atomic>

#include "absl/time/clock.h"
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
  for (int i = 0; i < b.transitions_size(); ++i) {
    out[i].env = b.transitions(i).env_id();
    out[i].policy_version = b.transitions(i).policy_version();
  }
  return out;
}

IterationBufferOptions Sync(int expected_actors, int64_t chunks_per_iteration, int64_t max_chunks,
                            int envs_per_actor) {
  IterationBufferOptions o;
  o.expected_actors = expected_actors;
  o.chunks_per_iteration = chunks_per_iteration;
  o.max_chunks = max_chunks;
  o.envs_per_actor = envs_per_actor;
  return o;
}

IterationBufferOptions Async(int max_policy_lag, int64_t chunks_per_iteration) {
  IterationBufferOptions o = Sync(0, chunks_per_iteration, 1000, 2);
  o.async = true;
  o.max_policy_lag = max_policy_lag;
  return o;
}

absl::StatusOr<IterationBuffer::OfferOutcome> Offer(IterationBuffer* buf,
                                                    const v1::TransitionBatch& b) {
  return buf->Offer(b, Decoded(b), nullptr, [] {});
}

TEST(IterationBufferTest, IterationIsReadyOnlyWhenEveryExpectedActorEnded) {
  IterationBuffer buf(Sync(2, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("b", 1).ok());
  ASSERT_TRUE(buf.Register("a", 2).ok());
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
  IterationBuffer buf(Sync(1, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  buf.Advance(2);
  absl::StatusOr<IterationBuffer::OfferOutcome> r = Offer(&buf, Batch("a", 1, 4, 1, true));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->stale, 4);
  EXPECT_EQ(r->accepted, 0);
  EXPECT_EQ(buf.counters().stale_chunks, 4);
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));
}

TEST(IterationBufferTest, UnknownIncarnationIsInvalid) {
  IterationBuffer buf(Sync(1, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  EXPECT_TRUE(absl::IsInvalidArgument(Offer(&buf, Batch("a", 9, 1, 0, false)).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(Offer(&buf, Batch("z", 1, 1, 0, false)).status()));
}

TEST(IterationBufferTest, MaxActorsBoundsNewRegistrationsOnly) {
  IterationBufferOptions o = Sync(1, 0, 1000, 2);
  o.max_actors = 2;
  IterationBuffer buf(o, 0);
  EXPECT_TRUE(buf.CanRegister("a"));
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(buf.Register("b", 1).ok());
  EXPECT_FALSE(buf.CanRegister("c"));  // a third id
  EXPECT_TRUE(buf.CanRegister("a"));   // a known id re-registers (a restart)
}

TEST(IterationBufferTest, NewIncarnationDropsWhatTheOldOneSent) {
  IterationBuffer buf(Sync(1, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 3, 0, false)).ok());
  ASSERT_TRUE(buf.Register("a", 2).ok());
  EXPECT_EQ(buf.buffered_chunks(), 0);
  ASSERT_TRUE(Offer(&buf, Batch("a", 2, 1, 0, true)).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 1u);
}

TEST(IterationBufferTest, FullBufferDefersTheBatchUntilSpaceFrees) {
  IterationBuffer buf(Sync(2, 0, 4, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(buf.Register("b", 1).ok());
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
  IterationBuffer buf(Sync(2, 0, 1, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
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
  IterationBuffer buf(Sync(2, 4, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 5, 0, false)).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 5u);
  // Until the learner advances, late chunks of the taken version are stale.
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 2, 0, true))->stale, 2);
}

TEST(IterationBufferTest, ReSentBatchIsAckedAsDuplicateAndNotCountedTwice) {
  IterationBuffer buf(Sync(1, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  v1::TransitionBatch b = Batch("a", 1, 3, 0, false);
  b.set_sequence(1);
  EXPECT_EQ(Offer(&buf, b)->accepted, 3);
  absl::StatusOr<IterationBuffer::OfferOutcome> again = Offer(&buf, b);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->accepted, 0);
  EXPECT_EQ(again->duplicate, 3);
  EXPECT_EQ(buf.buffered_chunks(), 3);
  EXPECT_EQ(buf.counters().duplicate_chunks, 3);
  v1::TransitionBatch next = Batch("a", 1, 1, 0, true);
  next.set_sequence(2);
  EXPECT_EQ(Offer(&buf, next)->accepted, 1);
  // A new incarnation starts its sequence numbers again.
  ASSERT_TRUE(buf.Register("a", 2).ok());
  v1::TransitionBatch fresh = Batch("a", 2, 2, 0, false);
  fresh.set_sequence(1);
  EXPECT_EQ(Offer(&buf, fresh)->accepted, 2);
}

TEST(IterationBufferTest, RestartedActorsPartialDataIsDroppedAndCounted) {
  IterationBuffer buf(Sync(0, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1, "ipv4:127.0.0.1:5000").ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 3, 0, false)).ok());
  ASSERT_TRUE(buf.Register("a", 2).ok());
  const BufferCounters c = buf.counters();
  EXPECT_EQ(c.dropped_incarnation_chunks, 3);
  ASSERT_EQ(buf.actors().size(), 1u);
  EXPECT_EQ(buf.actors()[0].dropped_chunks, 3);
  EXPECT_EQ(buf.actors()[0].address, "ipv4:127.0.0.1:5000");
}

TEST(IterationBufferTest, SilentActorIsEvictedSoTheIterationCanEnd) {
  IterationBufferOptions o = Sync(0, 0, 1000, 2);
  o.actor_timeout = absl::Milliseconds(50);
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(buf.Register("dead", 1).ok());
  buf.StreamOpened("a");  // both hold open streams
  buf.StreamOpened("dead");
  ASSERT_TRUE(Offer(&buf, Batch("dead", 1, 2, 0, false)).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 3, 0, true)).ok());
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));  // waits for "dead"
  absl::SleepFor(absl::Milliseconds(80));
  // a heartbeats while it waits for weights; "dead" (say SIGSTOPped, its
  // stream still open) sends nothing and is evicted.
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 0, 0, false)).ok());
  EXPECT_EQ(buf.EvictSilent(), 1);
  ASSERT_EQ(buf.actors().size(), 1u);
  EXPECT_EQ(buf.actors()[0].id, "a");
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 3u);
  EXPECT_EQ(buf.counters().evicted_actors, 1);
  EXPECT_EQ(buf.counters().dropped_incarnation_chunks, 2);
  // The evicted actor is told to register again (retryable), not refused.
  EXPECT_TRUE(absl::IsUnavailable(Offer(&buf, Batch("dead", 1, 1, 1, false)).status()));
  ASSERT_TRUE(buf.Register("dead", 1).ok());
  EXPECT_TRUE(Offer(&buf, Batch("dead", 1, 1, 0, false)).ok());
}

TEST(IterationBufferTest, AnEvictedActorsReSendIsStillADuplicate) {
  IterationBufferOptions o = Sync(0, 0, 1000, 2);
  o.actor_timeout = absl::Milliseconds(20);
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 7).ok());
  v1::TransitionBatch b = Batch("a", 7, 2, 0, true);
  b.set_sequence(3);
  ASSERT_EQ(Offer(&buf, b)->accepted, 2);
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));  // learned
  absl::SleepFor(absl::Milliseconds(40));
  ASSERT_EQ(buf.EvictSilent(), 1);
  ASSERT_TRUE(buf.Register("a", 7).ok());  // the same process comes back and re-sends batch 3
  absl::StatusOr<IterationBuffer::OfferOutcome> again = Offer(&buf, b);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->duplicate, 2);
  EXPECT_EQ(again->accepted, 0);
}

TEST(IterationBufferTest, AsyncKeepsChunksWithinTheLagAndDropsOlderOnes) {
  IterationBuffer buf(Async(/*max_policy_lag=*/1, /*chunks_per_iteration=*/4), 3);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  absl::StatusOr<IterationBuffer::OfferOutcome> r = Offer(&buf, Batch("a", 1, 2, 1, false));
  EXPECT_EQ(r->stale, 2);                                           // lag 2 > 1
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 2, 2, false))->accepted, 2);  // lag 1
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 3, 3, false))->accepted, 3);  // lag 0
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.version, 3);
  ASSERT_EQ(it.transitions.size(), 5u);
  for (const ChunkTransition& c : it.transitions) EXPECT_GE(c.policy_version, 2);
  // Chunks keep arriving while version 3 is learned; advancing to 4 drops
  // those that are now two versions old.
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 2, 2, false))->accepted, 2);
  EXPECT_EQ(Offer(&buf, Batch("a", 1, 1, 3, false))->accepted, 1);
  buf.Advance(4);
  EXPECT_EQ(buf.buffered_chunks(), 1);
  EXPECT_EQ(buf.counters().stale_chunks, 4);
}

TEST(IterationBufferTest, PerActorBoundHoldsBackOnlyThatActor) {
  IterationBufferOptions o = Async(2, 1000);
  o.max_chunks_per_actor = 3;
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("fast", 1).ok());
  ASSERT_TRUE(buf.Register("slow", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("fast", 1, 3, 0, false)).ok());
  int woken = 0;
  const v1::TransitionBatch more = Batch("fast", 1, 1, 0, false);
  EXPECT_EQ(buf.Offer(more, Decoded(more), &woken, [&woken] { ++woken; })->result,
            IterationBuffer::OfferResult::kFull);
  EXPECT_EQ(Offer(&buf, Batch("slow", 1, 2, 0, false))->accepted, 2);  // others still get in
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));  // the bound ends the iteration
  EXPECT_EQ(it.transitions.size(), 5u);
  EXPECT_EQ(woken, 1);
}

TEST(IterationBufferTest, AsyncSumsEpisodeSummariesOfEveryBatch) {
  IterationBuffer buf(Async(2, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  v1::TransitionBatch b = Batch("a", 1, 1, 0, false);
  b.mutable_summary()->set_episodes(3);
  b.mutable_summary()->add_stage_episodes(2);
  ASSERT_TRUE(Offer(&buf, b).ok());
  ASSERT_TRUE(Offer(&buf, b).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.summary.episodes(), 6);
  ASSERT_EQ(it.summary.stage_episodes_size(), 1);
  EXPECT_EQ(it.summary.stage_episodes(0), 4);
}

// Async with chunks_per_iteration 0 sizes an iteration as one sync
// iteration: actors x envs x (episode length, or steps_per_env + L/2 when
// episodes are shorter) / mean executed horizon, from what was accepted.
TEST(IterationBufferTest, AsyncDefaultIterationHoldsAboutASyncIterationsChunks) {
  IterationBufferOptions o = Async(2, 0);
  o.expected_actors = 2;
  o.envs_per_actor = 4;
  o.steps_per_env = 64;
  o.max_chunks = 100000;
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  // Nothing measured yet: 2 actors x 4 envs x 64 steps / h 4.
  EXPECT_EQ(buf.AsyncIterationChunks(), 128);
  // 10 chunks over 50 env steps (h = 5), no episode ended: 2 x 4 x 64 / 5.
  v1::TransitionBatch b = Batch("a", 1, 10, 0, false);
  b.mutable_summary()->set_env_steps(50);
  ASSERT_TRUE(Offer(&buf, b).ok());
  EXPECT_EQ(buf.AsyncIterationChunks(), 103);  // ceil(102.4)
  // Episodes of 640 steps (longer than steps_per_env): a sync iteration
  // runs every env to its episode's end, 640 steps each, h still 5.
  v1::TransitionBatch c = Batch("a", 1, 118, 0, false);
  c.mutable_summary()->set_env_steps(590);
  c.mutable_summary()->set_episodes(1);
  ASSERT_TRUE(Offer(&buf, c).ok());
  EXPECT_EQ(buf.AsyncIterationChunks(), 1024);  // 2 x 4 x 640 / 5
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));  // 128 buffered
  // Short episodes (16 steps): steps_per_env + 8 per env.
  v1::TransitionBatch d = Batch("a", 1, 896, 0, false);
  d.mutable_summary()->set_env_steps(4480);
  d.mutable_summary()->set_episodes(319);
  ASSERT_TRUE(Offer(&buf, d).ok());
  EXPECT_EQ(buf.AsyncIterationChunks(), 116);  // ceil(2 x 4 x (64 + 8) / 5)
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 1024u);
  // A set chunks_per_iteration wins, and sync mode has no such size.
  EXPECT_EQ(IterationBuffer(Async(2, 77), 0).AsyncIterationChunks(), 77);
  EXPECT_EQ(IterationBuffer(Sync(1, 0, 1000, 2), 0).AsyncIterationChunks(), 0);
}

TEST(IterationBufferTest, AsyncDefaultIterationNeverExceedsTheBuffer) {
  IterationBufferOptions o = Async(2, 0);
  o.max_chunks = 50;
  o.envs_per_actor = 4;
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  // One episode over 40 chunks: 1 streaming actor x 4 envs x L / h = 4 x 40
  // = 160 chunks per iteration, over the buffer's 50: capped at 50.
  v1::TransitionBatch b = Batch("a", 1, 40, 0, false);
  b.mutable_summary()->set_env_steps(40 * 640);
  b.mutable_summary()->set_episodes(1);
  ASSERT_TRUE(Offer(&buf, b).ok());
  EXPECT_EQ(buf.AsyncIterationChunks(), 50);
}

TEST(IterationBufferTest, AsyncLearnsWhenABatchCannotFitBelowTheIterationSize) {
  // 45 chunks buffered of an iteration of 50, in a buffer of 50: a batch of
  // 10 cannot get in, and the iteration would never fill. The waiting
  // actor makes it ready.
  IterationBufferOptions o = Async(2, 50);
  o.max_chunks = 50;
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 45, 0, false)).ok());
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(10), &it));
  int woken = 0;
  const v1::TransitionBatch more = Batch("a", 1, 10, 0, false);
  EXPECT_EQ(buf.Offer(more, Decoded(more), &woken, [&woken] { ++woken; })->result,
            IterationBuffer::OfferResult::kFull);
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.transitions.size(), 45u);
  EXPECT_EQ(woken, 1);  // told to offer again
}

TEST(IterationBufferTest, AsyncDefaultIgnoresCountsNoChunkCouldHold) {
  // 8 actors x 2 envs. A batch of 100 chunks (h = 128) claiming a million
  // ended episodes counts as 102 (one per chunk and env in flight): L =
  // 12800 / 102 = 125.5, so 16 x 125.5 / 128 -> 16 chunks, not the 9 that
  // an unbounded count (L ~ 0, steps = steps_per_env 64) would give.
  IterationBufferOptions o = Async(2, 0);
  o.expected_actors = 8;
  o.max_chunks = 100000;
  {
    IterationBuffer buf(o, 0);
    ASSERT_TRUE(buf.Register("a", 1).ok());
    v1::TransitionBatch b = Batch("a", 1, 100, 0, false);
    b.mutable_summary()->set_env_steps(100 * 128);
    b.mutable_summary()->set_episodes(1000000);
    ASSERT_TRUE(Offer(&buf, b).ok());
    EXPECT_EQ(buf.AsyncIterationChunks(), 16);
  }
  // Env steps count at most 256 per chunk (and env in flight): 2^60 over 10
  // chunks counts as 3072, h = 307.2, so 16 x 64 / 307.2 -> 4 chunks, not 1.
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  v1::TransitionBatch c = Batch("a", 1, 10, 0, false);
  c.mutable_summary()->set_env_steps(int64_t{1} << 60);
  ASSERT_TRUE(Offer(&buf, c).ok());
  EXPECT_EQ(buf.AsyncIterationChunks(), 4);
}

TEST(IterationBufferTest, ALiveActorsIdIsNotTakenOver) {
  IterationBuffer buf(Sync(0, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  buf.StreamOpened("a");
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 2, 0, false)).ok());
  // Another client (or a second process started with the same --actor_id).
  const absl::Status s = buf.Register("a", 2);
  EXPECT_TRUE(absl::IsAlreadyExists(s)) << s;
  EXPECT_EQ(buf.counters().refused_takeovers, 1);
  EXPECT_EQ(buf.buffered_chunks(), 2);  // the real actor's data is kept
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 1, 0, true)).ok());
  // The real actor crashes (its stream closes): its restart takes over.
  buf.StreamClosed("a");
  ASSERT_TRUE(buf.Register("a", 2).ok());
  EXPECT_EQ(buf.buffered_chunks(), 0);
  // A late batch of the old incarnation is told to register again.
  const absl::Status old = Offer(&buf, Batch("a", 1, 1, 0, false)).status();
  EXPECT_TRUE(absl::IsUnavailable(old)) << old;
  EXPECT_NE(old.message().find("superseded"), absl::string_view::npos) << old;
}

TEST(IterationBufferTest, OnlyTheSameIdentityWithAHigherIncarnationTakesOverALiveId) {
  IterationBuffer buf(Sync(0, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("a", 5, "", "actor-a.example").ok());
  buf.StreamOpened("a");
  ASSERT_TRUE(Offer(&buf, Batch("a", 5, 1, 0, false)).ok());
  EXPECT_TRUE(absl::IsAlreadyExists(buf.Register("a", 4, "", "actor-a.example")));
  EXPECT_TRUE(absl::IsAlreadyExists(buf.Register("a", 6, "", "intruder.example")));
  EXPECT_TRUE(absl::IsAlreadyExists(buf.Register("a", 6)));  // token only: no identity
  ASSERT_TRUE(buf.Register("a", 6, "", "actor-a.example").ok());
  EXPECT_TRUE(absl::IsUnavailable(Offer(&buf, Batch("a", 5, 1, 0, false)).status()));
  ASSERT_TRUE(Offer(&buf, Batch("a", 6, 1, 0, false)).ok());
}

TEST(IterationBufferTest, AWeightsOnlySubscriberDoesNotGateTheIteration) {
  IterationBuffer buf(Sync(0, 0, 1000, 2), 0);
  ASSERT_TRUE(buf.Register("real", 1).ok());
  ASSERT_TRUE(buf.Register("fake", 1).ok());  // registers, then only holds StreamWeights
  ASSERT_TRUE(Offer(&buf, Batch("real", 1, 3, 0, true)).ok());
  Iteration it;
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_EQ(it.actors, (std::vector<std::string>{"real"}));
}

TEST(IterationBufferTest, TheDeadlineLearnsFromTheActorsThatDelivered) {
  IterationBufferOptions o = Sync(2, 0, 1000, 2);
  o.iteration_timeout = absl::Milliseconds(60);
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(buf.Register("slow", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 2, 0, true)).ok());
  ASSERT_TRUE(Offer(&buf, Batch("slow", 1, 3, 0, false)).ok());
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(5), &it));
  const absl::Time t0 = absl::Now();
  ASSERT_TRUE(buf.TakeIteration(absl::Seconds(5), &it));  // wakes at the deadline
  EXPECT_LT(absl::Now() - t0, absl::Seconds(4));
  EXPECT_EQ(it.transitions.size(), 2u);
  EXPECT_EQ(it.actors, (std::vector<std::string>{"a"}));
  EXPECT_EQ(it.late_actors, (std::vector<std::string>{"slow"}));
  EXPECT_EQ(buf.counters().late_chunks, 3);
  EXPECT_EQ(buf.counters().deadline_iterations, 1);
  // The late actor's end of that version, arriving now, is stale.
  buf.Advance(1);
  absl::StatusOr<IterationBuffer::OfferOutcome> r = Offer(&buf, Batch("slow", 1, 1, 0, true));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->stale, 1);
  // Both deliver version 1 in time: no deadline involved.
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 1, 1, true)).ok());
  ASSERT_TRUE(Offer(&buf, Batch("slow", 1, 1, 1, true)).ok());
  ASSERT_TRUE(buf.TakeIteration(absl::Milliseconds(10), &it));
  EXPECT_TRUE(it.late_actors.empty());
  EXPECT_EQ(buf.counters().deadline_iterations, 1);
}

TEST(IterationBufferTest, TheDeadlineNeedsOneActorThatDelivered) {
  IterationBufferOptions o = Sync(2, 0, 1000, 2);
  o.iteration_timeout = absl::Milliseconds(10);
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 2, 0, false)).ok());
  Iteration it;
  EXPECT_FALSE(buf.TakeIteration(absl::Milliseconds(50), &it));
}

TEST(IterationBufferTest, AnActorWaitingForBufferSpaceIsNotSilent) {
  IterationBufferOptions o = Sync(2, 0, 4, 2);
  o.actor_timeout = absl::Milliseconds(30);
  IterationBuffer buf(o, 0);
  ASSERT_TRUE(buf.Register("a", 1).ok());
  ASSERT_TRUE(buf.Register("b", 1).ok());
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 4, 0, false)).ok());
  int woken = 0;
  v1::TransitionBatch big = Batch("b", 1, 2, 0, false);
  ASSERT_EQ(buf.Offer(big, Decoded(big), &woken, [&woken] { ++woken; })->result,
            IterationBuffer::OfferResult::kFull);
  absl::SleepFor(absl::Milliseconds(50));
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 0, 0, false)).ok());  // a heartbeat
  EXPECT_EQ(buf.EvictSilent(), 0);
  EXPECT_TRUE(buf.CancelWait(&woken));
  absl::SleepFor(absl::Milliseconds(50));
  ASSERT_TRUE(Offer(&buf, Batch("a", 1, 0, 0, false)).ok());
  EXPECT_EQ(buf.EvictSilent(), 1);  // b, no longer waiting and silent
}

}  // namespace
}  // namespace dehp::service

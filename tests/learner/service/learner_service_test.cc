// LearnerService, WeightsPublisher and TrainingLoop against an in-process
// gRPC server (grpc::Server::InProcessChannel): no ports, no spawned
// processes. The actor's side is its real client code (actor/client/learner_client.h), so a
// change to either half of the protocol shows here. The shell tests under
// tests/tools stay as end-to-end checks of the processes.
#include "learner/service/learner_service.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "actor/client/learner_client.h"
#include "common/dehp/train_config.h"
#include "common/rng.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"
#include "learner/dehp_learner.h"
#include "learner/service/checkpoint_dir.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/training_loop.h"
#include "learner/service/weights_publisher.h"
#include "tests/learner/service/in_process_learner.h"

namespace dehp::service {
namespace {

constexpr int kObs = 5, kAct = 2, kH = 4, kEnvs = 3;

// The toy run's learner: task "toy", the shapes above, the default config.
InProcessLearnerConfig Toy(IterationBufferOptions bo = {}, LearnerServiceOptions so = {}) {
  InProcessLearnerConfig c;
  c.buffer = bo;
  so.task = "toy";
  so.shape.obs_dim = kObs;
  so.shape.action_dim = kAct;
  so.shape.horizon = kH;
  so.shape.envs = kEnvs;
  v1::TrainConfig tc;
  tc.set_mode(bo.async ? v1::TrainConfig::ASYNC : v1::TrainConfig::SYNC);
  so.train_config = ResolveTrainConfig(tc);
  so.gamma = 0.99;
  so.base_policy_crc32c = 0x1234;
  c.service = so;
  return c;
}

v1::RegisterRequest Req(const std::string& id, uint64_t incarnation = 1) {
  v1::RegisterRequest r;
  r.set_actor_id(id);
  r.set_incarnation_id(incarnation);
  r.set_task("toy");
  *r.mutable_shape() = ToProto(ChunkShape{kObs, kAct, kH});
  r.set_base_policy_crc32c(0x1234);
  return r;
}

v1::TransitionBatch Batch(const std::string& id, uint64_t incarnation, uint64_t sequence, int n,
                          int64_t version = 0) {
  v1::TransitionBatch b;
  b.set_actor_id(id);
  b.set_incarnation_id(incarnation);
  b.set_sequence(sequence);
  Rng rng(5, sequence);
  for (int k = 0; k < n; ++k) {
    v1::ChunkTransitionProto* t = b.add_transitions();
    t->set_env_id(k % kEnvs);
    t->set_episode_id(0);
    t->set_chunk_index(k);
    t->set_t_start(2 * k);
    for (int j = 0; j < kObs; ++j) t->add_obs(static_cast<float>(rng.Uniform()));
    for (int j = 0; j < kH * kAct; ++j) t->add_chunk(static_cast<float>(rng.Uniform() - 0.5));
    t->set_h(2);
    t->set_executed(2);
    t->set_logp_old(-1.0);
    for (int j = 0; j < kObs; ++j) t->add_next_obs(static_cast<float>(rng.Uniform()));
    t->set_policy_version(version);
  }
  return b;
}

absl::StatusCode Code(const absl::Status& s) { return s.code(); }

TEST(LearnerServiceTest, RegisterAcceptsTheRunsShapesAndRefusesOthersWithTheirCode) {
  IterationBufferOptions bo;
  bo.max_actors = 2;
  InProcessLearner learner(Toy(bo));
  auto stub = learner.Stub();
  const absl::Duration t = absl::Seconds(5);

  absl::StatusOr<v1::RegisterResponse> ok = actor::Register(stub.get(), Req("a"), t);
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->version(), 0);
  EXPECT_EQ(ok->mode(), "sync");
  EXPECT_DOUBLE_EQ(ok->gamma(), 0.99);
  EXPECT_TRUE(ok->has_train_config());

  v1::RegisterRequest r = Req("b");
  r.set_task("other");
  EXPECT_EQ(Code(actor::Register(stub.get(), r, t).status()),
            absl::StatusCode::kFailedPrecondition);
  r = Req("b");
  r.mutable_shape()->set_obs_dim(kObs + 1);
  EXPECT_EQ(Code(actor::Register(stub.get(), r, t).status()),
            absl::StatusCode::kFailedPrecondition);
  r = Req("b");
  r.set_base_policy_crc32c(0x9999);
  EXPECT_EQ(Code(actor::Register(stub.get(), r, t).status()),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(Code(actor::Register(stub.get(), Req(""), t).status()),
            absl::StatusCode::kInvalidArgument);
  // An oversized id is refused without being echoed back.
  const absl::Status long_id = actor::Register(stub.get(), Req(std::string(300, 'x')), t).status();
  EXPECT_EQ(Code(long_id), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(long_id.message().find("xxxxxxxx"), absl::string_view::npos) << long_id;
  // The second registered actor fills --max_actors; a third is refused.
  EXPECT_TRUE(actor::Register(stub.get(), Req("b"), t).ok());
  EXPECT_EQ(Code(actor::Register(stub.get(), Req("c"), t).status()),
            absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(learner.buffer()->actors().size(), 2u);
}

// Actors built before ChunkShape send obs_dim, action_dim and horizon as
// top-level fields; the learner reads them.
TEST(LearnerServiceTest, AnActorThatSendsTheLegacyShapeFieldsStillRegisters) {
  IterationBufferOptions bo;
  InProcessLearner learner(Toy(bo));
  auto stub = learner.Stub();
  const absl::Duration t = absl::Seconds(5);
  auto legacy = [](const std::string& id, int obs_dim) {
    v1::RegisterRequest r = Req(id);
    r.clear_shape();
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
    r.set_obs_dim(obs_dim);
    r.set_action_dim(kAct);
    r.set_horizon(kH);
#pragma GCC diagnostic pop
    return r;
  };
  EXPECT_TRUE(actor::Register(stub.get(), legacy("old", kObs), t).ok());
  const absl::Status wrong = actor::Register(stub.get(), legacy("older", kObs + 1), t).status();
  EXPECT_EQ(Code(wrong), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(wrong.message().find(ChunkShape{kObs + 1, kAct, kH}.ToString()),
            absl::string_view::npos)
      << wrong;
}

TEST(LearnerServiceTest, BatchesAreAckedAndAResentBatchIsADuplicate) {
  InProcessLearner learner(Toy());
  auto stub = learner.Stub();
  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), absl::Seconds(5)).ok());
  actor::TransitionStream stream(stub.get());
  absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(Batch("a", 1, 1, 4));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->sequence(), 1u);
  EXPECT_EQ(ack->accepted(), 4);
  EXPECT_EQ(ack->duplicate(), 0);
  ack = stream.SendBatch(Batch("a", 1, 1, 4));  // the same sequence again
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->accepted(), 0);
  EXPECT_EQ(ack->duplicate(), 4);
  ack = stream.SendBatch(Batch("a", 1, 2, 3));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->accepted(), 3);
  EXPECT_EQ(learner.buffer()->buffered_chunks(), 7);
  EXPECT_EQ(learner.buffer()->counters().duplicate_chunks, 4);

  absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(5));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->duplicate_chunks(), 4);
  EXPECT_EQ(st->buffered_chunks(), 7);
  ASSERT_EQ(st->actors_size(), 1);
  EXPECT_EQ(st->actors(0).actor_id(), "a");
  EXPECT_EQ(st->actors(0).chunks(), 7);
}

TEST(LearnerServiceTest, BadBatchesEndTheStreamWithInvalidArgumentAndReachNothing) {
  InProcessLearner learner(Toy());
  auto stub = learner.Stub();
  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), absl::Seconds(5)).ok());
  struct Case {
    const char* what;
    v1::TransitionBatch batch;
  };
  std::vector<Case> cases;
  cases.push_back({"never registered", Batch("stranger", 1, 1, 2)});
  cases.push_back({"wrong incarnation", Batch("a", 7, 1, 2)});
  v1::TransitionBatch b = Batch("a", 1, 1, 2);
  b.mutable_transitions(1)->add_obs(0.5f);
  cases.push_back({"obs one too long", b});
  b = Batch("a", 1, 1, 2);
  b.mutable_transitions(0)->set_obs(0, std::numeric_limits<float>::quiet_NaN());
  cases.push_back({"NaN obs", b});
  b = Batch("a", 1, 1, 2);
  b.mutable_transitions(0)->set_h(kH + 1);
  cases.push_back({"h above H", b});
  b = Batch("a", 1, 1, 2);
  b.mutable_transitions(0)->set_env_id(kEnvs);
  cases.push_back({"env id out of range", b});
  b = Batch("a", 1, 1, 2, /*version=*/3);
  cases.push_back({"a version the learner never had", b});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    actor::TransitionStream stream(stub.get());
    const absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(c.batch);
    EXPECT_EQ(Code(ack.status()), absl::StatusCode::kInvalidArgument) << ack.status();
  }
  EXPECT_EQ(learner.buffer()->buffered_chunks(), 0);
  absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(5));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->rejected_batches(), static_cast<int64_t>(cases.size()));
  // A good batch still goes through after all that.
  actor::TransitionStream stream(stub.get());
  const absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(Batch("a", 1, 1, 2));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->accepted(), 2);
}

TEST(LearnerServiceTest, BytesThatAreNoMessageGetInvalidArgumentOnEveryMethod) {
  InProcessLearner learner(Toy());
  grpc::GenericStub generic(learner.channel());
  const char garbage[] = "\xff\xff\xff\xff\x0f not a protobuf";
  grpc::Slice slice(garbage, sizeof(garbage) - 1);
  const grpc::ByteBuffer bytes(&slice, 1);
  int calls = 0;
  for (const char* method :
       {"/dehp.v1.Learner/Register", "/dehp.v1.Learner/GetStatus", "/dehp.v1.Learner/Shutdown",
        "/dehp.v1.Learner/ReportEvaluation", "/dehp.v1.Learner/StreamWeights"}) {
    SCOPED_TRACE(method);
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    grpc::ByteBuffer reply;
    absl::Notification done;
    grpc::Status status;
    // StreamWeights is server-streaming; a unary call reads its first
    // message or its status, which is enough here.
    generic.UnaryCall(&ctx, method, grpc::StubOptions(), &bytes, &reply, [&](grpc::Status s) {
      status = s;
      done.Notify();
    });
    done.WaitForNotification();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    ++calls;
  }
  auto stub = learner.Stub();
  absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(5));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->rejected_requests(), calls);
}

TEST(LearnerServiceTest, ANewIncarnationReplacesAGoneOneAndDropsWhatItBuffered) {
  IterationBufferOptions bo;
  bo.actor_timeout = absl::Milliseconds(200);
  InProcessLearner learner(Toy(bo));
  auto stub = learner.Stub();
  const absl::Duration t = absl::Seconds(5);
  ASSERT_TRUE(actor::Register(stub.get(), Req("a", 1), t).ok());
  {
    actor::TransitionStream stream(stub.get());
    ASSERT_TRUE(stream.SendBatch(Batch("a", 1, 1, 3)).ok());
    // While incarnation 1 holds its stream, nobody takes its id over.
    EXPECT_EQ(Code(actor::Register(stub.get(), Req("a", 2), t).status()),
              absl::StatusCode::kAlreadyExists);
  }
  // Stream closed and silent past the timeout: incarnation 2 takes over.
  absl::SleepFor(absl::Milliseconds(400));
  ASSERT_TRUE(actor::Register(stub.get(), Req("a", 2), t).ok());
  EXPECT_EQ(learner.buffer()->buffered_chunks(), 0);
  EXPECT_EQ(learner.buffer()->counters().dropped_incarnation_chunks, 3);
  EXPECT_EQ(learner.buffer()->counters().refused_takeovers, 1);
  // The old incarnation is told to register again (UNAVAILABLE), not that
  // it is malformed.
  actor::TransitionStream old_stream(stub.get());
  EXPECT_EQ(Code(old_stream.SendBatch(Batch("a", 1, 2, 1)).status()),
            absl::StatusCode::kUnavailable);
  actor::TransitionStream new_stream(stub.get());
  const absl::StatusOr<v1::TransitionAck> ack = new_stream.SendBatch(Batch("a", 2, 1, 2));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->accepted(), 2);
}

TEST(LearnerServiceTest, ASilentActorIsEvictedAndMustRegisterAgain) {
  IterationBufferOptions bo;
  bo.actor_timeout = absl::Milliseconds(100);
  InProcessLearner learner(Toy(bo));
  auto stub = learner.Stub();
  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), absl::Seconds(5)).ok());
  {
    actor::TransitionStream stream(stub.get());
    ASSERT_TRUE(stream.SendBatch(Batch("a", 1, 1, 2)).ok());
  }
  absl::SleepFor(absl::Milliseconds(300));
  EXPECT_EQ(learner.buffer()->EvictSilent(), 1);
  EXPECT_EQ(learner.buffer()->counters().evicted_actors, 1);
  EXPECT_EQ(learner.buffer()->buffered_chunks(), 0);
  actor::TransitionStream stream(stub.get());
  EXPECT_EQ(Code(stream.SendBatch(Batch("a", 1, 2, 2)).status()), absl::StatusCode::kUnavailable);
  // Registering again restores it; its last sequence is remembered, so the
  // batch it had already sent is a re-send.
  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), absl::Seconds(5)).ok());
  actor::TransitionStream again(stub.get());
  absl::StatusOr<v1::TransitionAck> ack = again.SendBatch(Batch("a", 1, 1, 2));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->duplicate(), 2);
  ack = again.SendBatch(Batch("a", 1, 2, 2));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->accepted(), 2);
}

TEST(LearnerServiceTest, SyncIterationIsReadyWhenEveryActorEndedItsIteration) {
  InProcessLearner learner(Toy());
  auto stub = learner.Stub();
  for (const char* id : {"b", "a"}) {
    ASSERT_TRUE(actor::Register(stub.get(), Req(id), absl::Seconds(5)).ok());
  }
  Iteration it;
  auto send_end = [&](const std::string& id, uint64_t sequence, int n) {
    actor::TransitionStream stream(stub.get());
    v1::TransitionBatch b = Batch(id, 1, sequence, n);
    b.set_iteration_end(true);
    b.set_iteration_version(0);
    b.mutable_summary()->set_episodes(1);
    b.mutable_summary()->set_env_steps(2 * n);
    const absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(b);
    ASSERT_TRUE(ack.ok()) << ack.status();
  };
  // a streams (so it gates the iteration) but has not ended yet.
  {
    actor::TransitionStream stream(stub.get());
    ASSERT_TRUE(stream.SendBatch(Batch("a", 1, 1, 1)).ok());
  }
  send_end("b", 1, 2);
  EXPECT_FALSE(learner.buffer()->TakeIteration(absl::Milliseconds(50), &it)) << "only b ended";
  send_end("a", 2, 2);
  ASSERT_TRUE(learner.buffer()->TakeIteration(absl::Seconds(2), &it));
  EXPECT_EQ(it.version, 0);
  EXPECT_EQ(it.actors, (std::vector<std::string>{"a", "b"}));  // sorted by id
  ASSERT_EQ(it.transitions.size(), 5u);                        // a's 1 + 2, then b's 2
  EXPECT_EQ(it.summary.episodes(), 2);
  EXPECT_EQ(it.summary.env_steps(), 8);
  // Strictly on-policy: after the iteration is taken, more version-0 chunks
  // are stale.
  actor::TransitionStream stream(stub.get());
  const absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(Batch("a", 1, 3, 2));
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->stale(), 2);
  EXPECT_EQ(ack->accepted(), 0);
}

std::shared_ptr<v1::HeadWeights> Weights(int64_t version, float value) {
  auto w = std::make_shared<v1::HeadWeights>();
  w->set_version(version);
  v1::Tensor* t = w->add_head();
  t->set_name("w");
  t->add_shape(3);
  for (int i = 0; i < 3; ++i) t->add_data(value + i);
  return w;
}

TEST(WeightsPublisherTest, EverySubscriberGetsTheNewestVersion) {
  InProcessLearner learner(Toy());
  auto stub = learner.Stub();
  learner.publisher()->Publish(Weights(0, 1.0f));
  actor::WeightsSubscription a(stub.get(), "a"), b(stub.get(), "b");
  for (actor::WeightsSubscription* s : {&a, &b}) {
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = s->Await(0, absl::Seconds(5));
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_EQ((*w)->version(), 0);
  }
  // Versions published faster than they are written are skipped: a
  // subscriber always ends at the newest, never behind it.
  for (int v = 1; v <= 20; ++v) learner.publisher()->Publish(Weights(v, 10.0f * v));
  for (actor::WeightsSubscription* s : {&a, &b}) {
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = s->Await(20, absl::Seconds(5));
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_EQ((*w)->version(), 20);
    ASSERT_EQ((*w)->head_size(), 1);
    EXPECT_EQ((*w)->head(0).data(2), 202.0f);
  }
  // A late subscriber starts at the newest version.
  actor::WeightsSubscription late(stub.get(), "late");
  absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = late.Await(0, absl::Seconds(5));
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ((*w)->version(), 20);
  // Close ends every call with UNAVAILABLE once it holds the newest version.
  learner.publisher()->Close();
  EXPECT_TRUE(learner.publisher()->AwaitAllFinished(absl::Seconds(5)));
  EXPECT_EQ(Code(a.Await(21, absl::Seconds(5)).status()), absl::StatusCode::kUnavailable);
}

TEST(LearnerServiceTest, WithATokenEveryMethodRefusesCallsWithoutIt) {
  LearnerServiceOptions so;
  so.token = "s3cret-token";
  so.client_auth = true;
  InProcessLearner learner(Toy({}, so));
  auto stub = learner.Stub();
  const absl::Duration t = absl::Seconds(5);
  EXPECT_EQ(Code(actor::Register(stub.get(), Req("a"), t).status()),
            absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(Code(actor::Register(stub.get(), Req("a"), t, "wrong").status()),
            absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(Code(actor::GetStatus(stub.get(), t).status()), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(Code(actor::Shutdown(stub.get(), "stop", t)), absl::StatusCode::kUnauthenticated);
  {
    actor::TransitionStream stream(stub.get());
    EXPECT_EQ(Code(stream.SendBatch(Batch("a", 1, 1, 1)).status()),
              absl::StatusCode::kUnauthenticated);
  }
  learner.publisher()->Publish(Weights(0, 1.0f));
  {
    actor::WeightsSubscription sub(stub.get(), "a");
    EXPECT_EQ(Code(sub.Await(0, t).status()), absl::StatusCode::kUnauthenticated);
  }
  EXPECT_TRUE(learner.drain_reason().empty());
  // With the token: registered, streamed, and an authenticated Shutdown
  // asks the learner to drain.
  const std::string token = "s3cret-token";
  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), t, token).ok());
  actor::TransitionStream stream(stub.get(), token);
  EXPECT_TRUE(stream.SendBatch(Batch("a", 1, 1, 1)).ok());
  EXPECT_TRUE(actor::Shutdown(stub.get(), "done for today", t, token).ok());
  EXPECT_NE(learner.drain_reason().find("done for today"), std::string::npos)
      << learner.drain_reason();
}

// The whole learner in one process: service, buffer, training loop and
// publisher. Two sync iterations from one actor: each is learned, the next
// version published (with new weights), a metrics row and a checkpoint
// written; after the last, the weights say training_done.
TEST(TrainingLoopTest, LearnsEachIterationPublishesTheNextVersionAndCheckpoints) {
  const std::string out = absl::StrCat(::testing::TempDir(), "/training_loop_inprocess_", getpid());
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  // A directory where checkpoint 1 goes: its write (on the loop's I/O worker)
  // fails, is counted, and checkpoint 2 clears the error.
  std::filesystem::create_directories(out + "/ckpt-000001.ckpt");
  v1::TrainConfig tc;
  tc.set_iterations(2);
  tc.set_checkpoint_every(1);
  tc.mutable_head()->add_hidden_dims(16);
  tc.mutable_critic()->add_hidden_dims(16);
  tc.mutable_ppo()->set_minibatch_size(8);
  tc.mutable_ppo()->set_epochs(1);
  tc = ResolveTrainConfig(tc);
  auto norm = diffusion::MinMaxNormalizer::Create(std::vector<float>(kObs, 0.0f),
                                                  std::vector<float>(kObs, 1.0f));
  ASSERT_TRUE(norm.ok()) << norm.status();
  auto dehp = DehpLearner::Create(LearnerSpecFor(ChunkShape{kObs, kAct, kH}, tc), *norm);
  ASSERT_TRUE(dehp.ok()) << dehp.status();

  InProcessLearnerConfig c = Toy();
  c.service.train_config = tc;
  c.learner = dehp->get();
  c.loop.train_config = tc;
  c.loop.out_dir = out;
  c.loop.task = "toy";
  absl::Notification on_finished;
  c.loop.on_finished = [&] { on_finished.Notify(); };
  InProcessLearner learner(c);
  auto stub = learner.Stub();

  ASSERT_TRUE(actor::Register(stub.get(), Req("a"), absl::Seconds(5)).ok());
  actor::WeightsSubscription sub(stub.get(), "a");
  absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w0 = sub.Await(0, absl::Seconds(5));
  ASSERT_TRUE(w0.ok()) << w0.status();
  ASSERT_GT((*w0)->head_size(), 0);
  actor::TransitionStream stream(stub.get());
  std::shared_ptr<const v1::HeadWeights> previous = *w0;
  for (int64_t v = 0; v < 2; ++v) {
    SCOPED_TRACE(absl::StrCat("version ", v));
    v1::TransitionBatch b = Batch("a", 1, v + 1, 24, v);
    for (auto& t : *b.mutable_transitions()) t.set_reward_disc(t.env_id() == 0 ? 1.0 : 0.0);
    b.set_iteration_end(true);
    b.set_iteration_version(v);
    b.mutable_summary()->set_episodes(3);
    b.mutable_summary()->set_successes(1);
    b.mutable_summary()->set_env_steps(48);
    const absl::StatusOr<v1::TransitionAck> ack = stream.SendBatch(b);
    ASSERT_TRUE(ack.ok()) << ack.status();
    ASSERT_EQ(ack->accepted(), 24);
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = sub.Await(v + 1, absl::Seconds(30));
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_EQ((*w)->version(), v + 1);
    EXPECT_EQ((*w)->training_done(), v + 1 == 2);
    // Learning moved the head.
    bool changed = false;
    for (int i = 0; i < (*w)->head_size(); ++i) {
      for (int j = 0; j < (*w)->head(i).data_size(); ++j) {
        changed |= (*w)->head(i).data(j) != previous->head(i).data(j);
      }
    }
    EXPECT_TRUE(changed);
    previous = *w;
  }
  ASSERT_TRUE(on_finished.WaitForNotificationWithTimeout(absl::Seconds(10)));
  learner.loop()->Join();
  absl::StatusOr<v1::LearnerStatus> st = actor::GetStatus(stub.get(), absl::Seconds(5));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->iteration(), 2);
  EXPECT_EQ(st->version(), 2);
  EXPECT_EQ(st->chunks(), 48);
  EXPECT_EQ(st->env_steps(), 96);
  EXPECT_TRUE(st->training_done());
  EXPECT_EQ(st->checkpoint_failures(), 1);
  EXPECT_EQ(st->checkpoint_error(), "");
  // One metrics row per iteration, and a checkpoint of the last.
  std::ifstream metrics(out + "/metrics.jsonl");
  int rows = 0;
  for (std::string line; std::getline(metrics, line);) rows += !line.empty();
  EXPECT_EQ(rows, 2);
  EXPECT_TRUE(std::filesystem::exists(out + "/ckpt-000002.ckpt"));
  EXPECT_TRUE(std::filesystem::exists(out + "/head.ckpt"));
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace dehp::service

// A hand-made dehp.v1.Learner client for the two-process test: it does what
// a correct actor never does and checks the learner's answer.
//
//   service_probe ADDR POLICY bad_crc          registration with a wrong CRC
//                                              or wrong dims
//   service_probe ADDR POLICY bad_transitions  wrong obs width, h = 0, NaN,
//                                              unknown actor, a message over
//                                              the learner's 1 MiB limit
//   service_probe ADDR POLICY resend           the same batch twice: the
//                                              second is acked as duplicate
//   service_probe ADDR POLICY auth TOKEN       no token / wrong token are
//                                              UNAUTHENTICATED, TOKEN works
//   service_probe ADDR POLICY shutdown [TOKEN] the Shutdown RPC
//   service_probe ADDR POLICY takeover ID      registers as the live actor ID:
//                                              refused with ALREADY_EXISTS
//   service_probe ADDR POLICY hold_weights ID  registers as ID, then only holds
//                                              a StreamWeights call for 20 s
//
// Exits 0 when every answer carried the expected status code.
#include <cmath>
#include <cstdio>
#include <string>

#include "absl/time/time.h"
#include "actor/client/learner_client.h"
#include "common/crc32c.h"
#include "common/dehp/transition_codec.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"

namespace dehp {
namespace {

bool Expect(const absl::Status& s, absl::StatusCode want, const char* what) {
  std::printf("%s: %s\n", what, s.ToString().c_str());
  std::fflush(stdout);
  if (s.code() != want) {
    std::fprintf(stderr, "%s: expected %s\n", what, absl::StatusCodeToString(want).c_str());
    return false;
  }
  return true;
}

int Main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr,
                 "usage: service_probe ADDR POLICY bad_crc|bad_transitions|resend|auth|shutdown "
                 "[TOKEN]\n"
                 "       service_probe ADDR POLICY takeover|hold_weights ACTOR_ID\n");
    return 2;
  }
  const std::string mode = argv[3];
  const bool id_arg = mode == "takeover" || mode == "hold_weights";
  const std::string token = argc == 5 && !id_arg ? argv[4] : "";
  absl::StatusOr<std::string> bytes = ReadFile(argv[2]);
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
      diffusion::LoadPolicy(argv[2]);
  if (!bytes.ok() || !policy.ok()) {
    std::fprintf(stderr, "cannot load %s\n", argv[2]);
    return 2;
  }
  const int od = (*policy)->obs_dim(), ad = (*policy)->action_dim(), H = (*policy)->horizon();
  std::unique_ptr<v1::Learner::Stub> stub =
      v1::Learner::NewStub(actor::MakeLearnerChannel(argv[1], 64));
  v1::RegisterRequest req;
  req.set_actor_id("probe");
  req.set_incarnation_id(42);
  req.set_task("point_insert");
  *req.mutable_shape() = ToProto(ChunkShape{od, ad, H});
  req.set_base_policy_crc32c(Crc32c(*bytes));
  if (mode == "bad_crc") {
    v1::RegisterRequest bad = req;
    bad.set_base_policy_crc32c(Crc32c(*bytes) ^ 1u);
    bool ok = Expect(actor::Register(stub.get(), bad, absl::Seconds(5)).status(),
                     absl::StatusCode::kFailedPrecondition, "register with a wrong CRC");
    bad = req;
    bad.mutable_shape()->set_obs_dim(od + 1);
    ok &= Expect(actor::Register(stub.get(), bad, absl::Seconds(5)).status(),
                 absl::StatusCode::kFailedPrecondition, "register with a wrong obs_dim");
    bad = req;
    bad.set_actor_id("");
    ok &= Expect(actor::Register(stub.get(), bad, absl::Seconds(5)).status(),
                 absl::StatusCode::kInvalidArgument, "register without an actor id");
    bad = req;
    bad.set_actor_id(std::string(200000, 'x'));  // 200 kB: refused without being echoed
    const absl::Status huge = actor::Register(stub.get(), bad, absl::Seconds(5)).status();
    ok &= Expect(huge, absl::StatusCode::kInvalidArgument, "register with a 200 kB actor id");
    if (huge.message().size() > 200) {
      std::printf("FAIL: the refusal of a 200 kB id is %zu bytes long\n", huge.message().size());
      ok = false;
    }
    return ok ? 0 : 1;
  }
  if (mode == "auth") {
    bool ok = Expect(actor::GetStatus(stub.get(), absl::Seconds(5)).status(),
                     absl::StatusCode::kUnauthenticated, "status without a token");
    ok &= Expect(actor::Register(stub.get(), req, absl::Seconds(5), token + "x").status(),
                 absl::StatusCode::kUnauthenticated, "register with a wrong token");
    ok &= Expect(actor::Register(stub.get(), req, absl::Seconds(5), "").status(),
                 absl::StatusCode::kUnauthenticated, "register without a token");
    ok &= Expect(actor::GetStatus(stub.get(), absl::Seconds(5), token).status(),
                 absl::StatusCode::kOk, "status with the token");
    // The streaming calls check the token too.
    {
      actor::TransitionStream stream(stub.get(), "");
      v1::TransitionBatch b;
      b.set_actor_id("probe");
      b.set_incarnation_id(42);
      b.set_sequence(1);
      ok &= Expect(stream.SendBatch(b).status(), absl::StatusCode::kUnauthenticated,
                   "transitions without a token");
    }
    {
      actor::WeightsSubscription weights(stub.get(), "probe", "wrong");
      ok &= Expect(weights.Await(0, absl::Seconds(5)).status(), absl::StatusCode::kUnauthenticated,
                   "weights with a wrong token");
    }
    return ok ? 0 : 1;
  }
  if (id_arg) {
    if (argc != 5) return 2;
    req.set_actor_id(argv[4]);
    req.set_incarnation_id(~0ull);  // higher than any real incarnation
    if (mode == "takeover") {
      return Expect(actor::Register(stub.get(), req, absl::Seconds(5)).status(),
                    absl::StatusCode::kAlreadyExists, "register with a live actor's id")
                 ? 0
                 : 1;
    }
    if (!Expect(actor::Register(stub.get(), req, absl::Seconds(5)).status(), absl::StatusCode::kOk,
                "register")) {
      return 1;
    }
    actor::WeightsSubscription weights(stub.get(), argv[4], "");
    absl::SleepFor(absl::Seconds(20));
    return 0;
  }
  if (mode == "shutdown") {
    return Expect(actor::Shutdown(stub.get(), "service_probe", absl::Seconds(5), token),
                  absl::StatusCode::kOk, "Shutdown")
               ? 0
               : 1;
  }
  if (mode != "bad_transitions" && mode != "resend") return 2;
  absl::StatusOr<v1::RegisterResponse> reg =
      actor::Register(stub.get(), req, absl::Seconds(5), token);
  if (!Expect(reg.status(), absl::StatusCode::kOk, "register")) return 1;

  ChunkTransition good;
  good.obs.assign(od, 0.1f);
  good.next_obs.assign(od, 0.1f);
  good.chunk_n.assign(H * ad, 0.0f);
  good.h = 1;
  good.executed = 1;
  good.logp = -1.0;
  bool ok = true;
  uint64_t sequence = 0;
  auto send = [&](ChunkTransition c, const char* what,
                  absl::StatusCode want = absl::StatusCode::kInvalidArgument,
                  const char* actor = "probe", int copies = 1) {
    v1::TransitionBatch batch;
    batch.set_actor_id(actor);
    batch.set_incarnation_id(42);
    batch.set_sequence(++sequence);
    c.policy_version = reg->version();
    for (int k = 0; k < copies; ++k) *batch.add_transitions() = EncodeTransition(c);
    actor::TransitionStream stream(stub.get(), token);
    ok &= Expect(stream.SendBatch(batch).status(), want, what);
  };
  if (mode == "resend") {
    // A batch of an older version than the learner's would be stale, and
    // the learner may advance meanwhile: accepted + stale must be 3 the
    // first time and duplicate must be 3 the second.
    v1::TransitionBatch batch;
    batch.set_actor_id("probe");
    batch.set_incarnation_id(42);
    batch.set_sequence(7);
    good.policy_version = reg->version();
    for (int k = 0; k < 3; ++k) *batch.add_transitions() = EncodeTransition(good);
    actor::TransitionStream stream(stub.get(), token);
    absl::StatusOr<v1::TransitionAck> a1 = stream.SendBatch(batch);
    absl::StatusOr<v1::TransitionAck> a2 = stream.SendBatch(batch);
    if (!a1.ok() || !a2.ok()) {
      std::fprintf(stderr, "resend: %s / %s\n", a1.status().ToString().c_str(),
                   a2.status().ToString().c_str());
      return 1;
    }
    std::printf("first: accepted %d stale %d duplicate %d; second: accepted %d duplicate %d\n",
                a1->accepted(), a1->stale(), a1->duplicate(), a2->accepted(), a2->duplicate());
    return a1->accepted() + a1->stale() == 3 && a1->duplicate() == 0 && a2->accepted() == 0 &&
                   a2->duplicate() == 3
               ? 0
               : 1;
  }
  ChunkTransition c = good;
  c.obs.pop_back();
  send(c, "obs one float short");
  c = good;
  c.h = 0;
  send(c, "h = 0");
  c = good;
  c.next_obs[2] = std::nanf("");
  send(c, "NaN in next_obs");
  send(good, "a batch from an actor that never registered", absl::StatusCode::kInvalidArgument,
       "stranger");
  // About 2 MiB of transitions; the test's learner runs with --max_message_mb=1.
  const int copies = (2 << 20) / (4 * (2 * od + H * ad)) + 1;
  send(good, "a message over the learner's size limit", absl::StatusCode::kResourceExhausted,
       "probe", copies);
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace dehp

int main(int argc, char** argv) { return dehp::Main(argc, argv); }

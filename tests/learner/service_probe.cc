// A hand-made dehp.v1.Learner client for the two-process test: it does what
// a correct actor never does and checks the learner's answer.
//
//   service_probe ADDR POLICY bad_crc          registration with a wrong CRC
//   service_probe ADDR POLICY bad_transitions  wrong obs width, h = 0, NaN
//
// Exits 0 when every answer carried the expected status code.
#include <cmath>
#include <cstdio>
#include <string>

#include "absl/time/time.h"
#include "actor/client/learner_client.h"
#include "common/crc32c.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"

namespace dehp {
namespace {

bool Expect(const absl::Status& s, absl::StatusCode want, const char* what) {
  std::printf("%s: %s\n", what, s.ToString().c_str());
  if (s.code() != want) {
    std::fprintf(stderr, "%s: expected %s\n", what, absl::StatusCodeToString(want).c_str());
    return false;
  }
  return true;
}

int Main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: service_probe ADDR POLICY bad_crc|bad_transitions\n");
    return 2;
  }
  const std::string mode = argv[3];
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
  req.set_obs_dim(od);
  req.set_action_dim(ad);
  req.set_horizon(H);
  req.set_base_policy_crc32c(Crc32c(*bytes));
  if (mode == "bad_crc") {
    req.set_base_policy_crc32c(Crc32c(*bytes) ^ 1u);
    return Expect(actor::Register(stub.get(), req, absl::Seconds(5)).status(),
                  absl::StatusCode::kFailedPrecondition, "register with a wrong CRC")
               ? 0
               : 1;
  }
  if (mode != "bad_transitions") return 2;
  absl::StatusOr<v1::RegisterResponse> reg = actor::Register(stub.get(), req, absl::Seconds(5));
  if (!Expect(reg.status(), absl::StatusCode::kOk, "register")) return 1;

  ChunkTransition good;
  good.obs.assign(od, 0.1f);
  good.next_obs.assign(od, 0.1f);
  good.chunk_n.assign(H * ad, 0.0f);
  good.h = 1;
  good.executed = 1;
  good.logp = -1.0;
  bool ok = true;
  auto send = [&](ChunkTransition c, const char* what) {
    v1::TransitionBatch batch;
    batch.set_actor_id("probe");
    batch.set_incarnation_id(42);
    *batch.add_transitions() = actor::ToProto(c, reg->version());
    actor::TransitionStream stream(stub.get(), "probe", 42);
    ok &= Expect(stream.SendBatch(batch).status(), absl::StatusCode::kInvalidArgument, what);
  };
  ChunkTransition c = good;
  c.obs.pop_back();
  send(c, "obs one float short");
  c = good;
  c.h = 0;
  send(c, "h = 0");
  c = good;
  c.next_obs[2] = std::nanf("");
  send(c, "NaN in next_obs");
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace dehp

int main(int argc, char** argv) { return dehp::Main(argc, argv); }

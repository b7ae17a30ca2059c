// Fuzzes the files a user may hand the system broken: the first input byte
// picks the parser, the rest is the content.
//   0: the checkpoint envelope (common/checkpoint.h) from a file
//   1: a PolicyCheckpoint payload -> PolicyFromCheckpoint (past the CRC)
//   2: a LearnerCheckpoint payload -> DehpLearner::Restore (past the CRC)
//   3: a demo HDF5 file -> ReadDemos (libhdf5 runs in a child process)
// Each must refuse or load something consistent, never crash; a restored
// learner holds only finite weights, loaded demos only bounded values.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "common/checkpoint.h"
#include "common/dataset/demo_file.h"
#include "common/diffusion/policy_checkpoint.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

std::string WriteTemp(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/dehp-fuzz-files-" + std::to_string(getpid());
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dehp;
  if (size < 1) return 0;
  const uint8_t kind = data[0] % 4;
  ++data;
  --size;
  switch (kind) {
    case 0: {
      v1::LearnerCheckpoint c;
      ReadCheckpoint(WriteTemp(data, size), &c).IgnoreError();
      break;
    }
    case 1: {
      v1::PolicyCheckpoint c;
      if (!c.ParseFromArray(data, static_cast<int>(size))) return 0;
      absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> p =
          diffusion::PolicyFromCheckpoint(c, "fuzz");
      if (p.ok()) fuzz::Require((*p)->obs_dim() > 0 && (*p)->horizon() > 0, "policy shape");
      break;
    }
    case 2: {
      v1::LearnerCheckpoint c;
      if (!c.ParseFromArray(data, static_cast<int>(size))) return 0;
      std::unique_ptr<DehpLearner> learner = fuzz::TinyLearner();
      if (learner->Restore(c, "fuzz").ok()) {
        fuzz::Require(fuzz::AllFinite(learner->head().parameters()), "restored head finite");
        fuzz::Require(fuzz::AllFinite(learner->critic().parameters()), "restored critic finite");
      }
      break;
    }
    case 3: {
      absl::StatusOr<DemoSet> set = ReadDemos(WriteTemp(data, size));
      if (!set.ok()) return 0;
      for (const Demo& d : set->demos) {
        fuzz::Require(d.length > 0, "demo length");
        fuzz::Require(static_cast<int64_t>(d.obs.size()) == int64_t{d.length} * set->obs_dim,
                      "obs size");
        fuzz::Require(static_cast<int64_t>(d.actions.size()) == int64_t{d.length} * set->action_dim,
                      "action size");
        for (float a : d.actions) fuzz::Require(std::fabs(a) <= 1.0001f, "action bounded");
        for (float o : d.obs) fuzz::Require(std::fabs(o) <= 1e6f, "obs bounded");
      }
      break;
    }
  }
  return 0;
}

#include "learner/service/checkpoint_dir.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/checkpoint.h"
#include "common/dehp/head_checkpoint.h"
#include "common/log.h"

namespace dehp::service {
namespace {

namespace fs = std::filesystem;

// Numbered checkpoint names in dir, oldest first (zero padding sorts them).
std::vector<std::string> NumberedCheckpoints(const std::string& dir) {
  static const std::regex kName("ckpt-[0-9]{6}\\.ckpt");
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (std::regex_match(n, kName)) names.push_back(n);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// The first tensor of the list holding a NaN or Inf, or nullptr.
const v1::Tensor* FirstNonFinite(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors) {
  for (const v1::Tensor& t : tensors) {
    for (float x : t.data()) {
      if (!std::isfinite(x)) return &t;
    }
  }
  return nullptr;
}

}  // namespace

absl::Status CheckpointDir::Write(const v1::LearnerCheckpoint& ckpt) const {
  // A non-finite weight or Adam moment never reaches a checkpoint: the run's
  // last good checkpoints stay the newest.
  for (const auto* list : {&ckpt.head(), &ckpt.critic(), &ckpt.head_adam_m(), &ckpt.head_adam_v(),
                           &ckpt.critic_adam_m(), &ckpt.critic_adam_v()}) {
    if (const v1::Tensor* t = FirstNonFinite(*list)) {
      return absl::DataLossError(absl::StrCat("refusing to checkpoint iteration ", ckpt.iteration(),
                                              ": tensor '", t->name(), "' holds NaN or Inf"));
    }
  }
  const std::string name = absl::StrFormat("ckpt-%06d.ckpt", static_cast<int>(ckpt.iteration()));
  absl::Status s = WriteCheckpoint((fs::path(dir_) / name).string(), ckpt);
  if (!s.ok()) return s;
  // head.ckpt is what `dehp eval --head` reads.
  s = WriteHeadCheckpoint((fs::path(dir_) / "head.ckpt").string(), ckpt);
  if (!s.ok()) return s;
  // Rotation counts readable checkpoints only: a corrupt or foreign file with
  // a checkpoint's name is neither kept in place of a valid one nor deleted.
  std::vector<std::string> valid;
  for (const std::string& n : NumberedCheckpoints(dir_)) {
    v1::LearnerCheckpoint c;  // the file just written is known to be readable
    if (n == name || ReadCheckpoint((fs::path(dir_) / n).string(), &c).ok()) valid.push_back(n);
  }
  std::error_code ec;
  for (size_t k = 0; k + keep_ < valid.size(); ++k) fs::remove(fs::path(dir_) / valid[k], ec);
  return absl::OkStatus();
}

std::vector<std::string> CheckpointDir::Files() const {
  std::vector<std::string> out;
  for (const std::string& n : NumberedCheckpoints(dir_))
    out.push_back((fs::path(dir_) / n).string());
  return out;
}

absl::StatusOr<v1::LearnerCheckpoint> CheckpointDir::Newest(std::string* path) const {
  std::vector<std::string> names = NumberedCheckpoints(dir_);
  std::reverse(names.begin(), names.end());
  for (const std::string& n : names) {
    const std::string p = (fs::path(dir_) / n).string();
    v1::LearnerCheckpoint c;
    const absl::Status s = ReadCheckpoint(p, &c);
    if (s.ok()) {
      *path = p;
      return c;
    }
    Log(LogLevel::kWarning, "dehp: warning: skipping %s: %s\n", p.c_str(),
        std::string(s.message()).c_str());
  }
  if (names.empty()) return absl::NotFoundError(absl::StrCat("no checkpoint in '", dir_, "'"));
  return absl::DataLossError(absl::StrCat("'", dir_, "' holds ", names.size(),
                                          " checkpoint file(s) and none is readable (", names[0],
                                          " is the newest)"));
}

}  // namespace dehp::service

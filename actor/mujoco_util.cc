#include "actor/mujoco_util.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace dehp::actor {

namespace {
std::atomic<int> warnings_printed{0};
void PrintWarning(const char* message) {
  constexpr int kMaxPrinted = 10;
  const int n = warnings_printed.fetch_add(1);
  if (n < kMaxPrinted) {
    std::fprintf(stderr, "dehp: MuJoCo warning: %s%s\n", message,
                 n + 1 == kMaxPrinted ? " (further warnings are only counted)" : "");
  }
}
}  // namespace

void InstallMujocoWarningHandler() {
  static const bool installed = [] {
    mju_user_warning = PrintWarning;
    return true;
  }();
  (void)installed;
}

absl::StatusOr<MjModelPtr> LoadModelFromXml(const std::string& task, const std::string& xml) {
  InstallMujocoWarningHandler();
  // mjVFS holds fixed-size name tables (about 2 MB): keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string name = task + ".xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(xml.size())) != 0) {
    return absl::InternalError(absl::StrCat(task, ": could not create the in-memory model file"));
  }
  const int index = mj_findFileVFS(vfs.get(), name.c_str());
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = {0};
  mjModel* model = mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (model == nullptr) {
    return absl::InternalError(absl::StrCat(task, ": MuJoCo could not compile the model: ", error));
  }
  return MjModelPtr(model);
}

int FatalWarningCount(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
         d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADCTRL].number +
         d->warning[mjWARN_CONTACTFULL].number + d->warning[mjWARN_CNSTRFULL].number;
}

int RequireId(const mjModel* m, int type, const char* name) {
  const int id = mj_name2id(m, type, name);
  if (id < 0) {
    std::fprintf(stderr, "dehp: generated model lacks object '%s'\n", name);
    std::abort();
  }
  return id;
}

}  // namespace dehp::actor

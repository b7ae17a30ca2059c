#include "actor/mujoco_util.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace dehp::actor {

absl::StatusOr<MjModelPtr> LoadModelFromXml(const std::string& task, const std::string& xml) {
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
         d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_CONTACTFULL].number +
         d->warning[mjWARN_CNSTRFULL].number;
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

#include "actor/mujoco_util.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "common/log.h"

namespace dehp::actor {

namespace {
std::atomic<int> warnings_printed{0};
void PrintWarning(const char* message) {
  constexpr int kMaxPrinted = 10;
  const int n = warnings_printed.fetch_add(1);
  if (n < kMaxPrinted) {
    Log(LogLevel::kWarning, "dehp: MuJoCo warning: %s%s\n", message,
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

absl::StatusOr<int> ApplyPhysicsConfig(const std::string& task, const v1::PhysicsConfig& physics,
                                       double control_dt, mjModel* m) {
  auto bad = [&task](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(task, ": physics.", what));
  };
  if (physics.has_timestep_ms()) {
    const double dt = physics.timestep_ms() * 1e-3;
    if (!(dt >= 1e-4 && dt <= control_dt)) {
      return bad(absl::StrCat("timestep_ms must be in [0.1, ", control_dt * 1e3, "], got ",
                              physics.timestep_ms()));
    }
    const double n = control_dt / dt;
    if (std::abs(n - std::round(n)) > 1e-9 * n) {
      return bad(absl::StrCat("timestep_ms ", physics.timestep_ms(), " does not divide the ",
                              control_dt * 1e3, " ms control period into whole substeps"));
    }
    m->opt.timestep = control_dt / std::round(n);
  }
  if (physics.has_iterations()) {
    if (physics.iterations() < 1 || physics.iterations() > 1000) {
      return bad(absl::StrCat("iterations must be in [1, 1000], got ", physics.iterations()));
    }
    m->opt.iterations = physics.iterations();
  }
  if (physics.has_tolerance()) {
    if (!(physics.tolerance() >= 0.0 && physics.tolerance() <= 1e-2)) {
      return bad(absl::StrCat("tolerance must be in [0, 1e-2], got ", physics.tolerance()));
    }
    m->opt.tolerance = physics.tolerance();
  }
  // A named choice of an mjOption enum field: one table per option.
  struct Choice {
    const char* name;
    int value;
  };
  auto pick = [&bad](const std::string& field, const std::string& v,
                     std::initializer_list<Choice> choices, int* out) -> absl::Status {
    std::string names;
    for (const Choice& c : choices) {
      if (v == c.name) {
        *out = c.value;
        return absl::OkStatus();
      }
      absl::StrAppend(&names, names.empty() ? "" : ", ", c.name);
    }
    return bad(absl::StrCat(field, " must be one of ", names, ", got '", v, "'"));
  };
  if (physics.has_solver()) {
    absl::Status s =
        pick("solver", physics.solver(),
             {{"newton", mjSOL_NEWTON}, {"cg", mjSOL_CG}, {"pgs", mjSOL_PGS}}, &m->opt.solver);
    if (!s.ok()) return s;
  }
  if (physics.has_cone()) {
    absl::Status s =
        pick("cone", physics.cone(),
             {{"pyramidal", mjCONE_PYRAMIDAL}, {"elliptic", mjCONE_ELLIPTIC}}, &m->opt.cone);
    if (!s.ok()) return s;
  }
  return static_cast<int>(std::lround(control_dt / m->opt.timestep));
}

int FatalWarningCount(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
         d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADCTRL].number +
         d->warning[mjWARN_CONTACTFULL].number + d->warning[mjWARN_CNSTRFULL].number;
}

int RequireId(const mjModel* m, int type, const char* name) {
  const int id = mj_name2id(m, type, name);
  if (id < 0) {
    Log(LogLevel::kWarning, "dehp: generated model lacks object '%s'\n", name);
    std::abort();
  }
  return id;
}

int SimStateSize(const mjModel* m) { return 1 + m->nq + m->nv + m->na + 7 * m->nmocap; }

void GetSimState(const mjModel* m, const mjData* d, double* state) {
  *state++ = d->time;
  state = std::copy_n(d->qpos, m->nq, state);
  state = std::copy_n(d->qvel, m->nv, state);
  state = std::copy_n(d->act, m->na, state);
  state = std::copy_n(d->mocap_pos, 3 * m->nmocap, state);
  std::copy_n(d->mocap_quat, 4 * m->nmocap, state);
}

void SetSimState(const mjModel* m, mjData* d, const double* state) {
  d->time = *state++;
  std::copy_n(state, m->nq, d->qpos);
  state += m->nq;
  std::copy_n(state, m->nv, d->qvel);
  state += m->nv;
  std::copy_n(state, m->na, d->act);
  state += m->na;
  std::copy_n(state, 3 * m->nmocap, d->mocap_pos);
  state += 3 * m->nmocap;
  std::copy_n(state, 4 * m->nmocap, d->mocap_quat);
  mj_forward(m, d);
}

}  // namespace dehp::actor

#include "common/dataset/demo_file.h"

#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "common/crc32c.h"

namespace dehp {
namespace {

// Values a demo may hold: actions are normalised to [-1, 1] (a little
// slack for rounding); observations and rewards of any task are far below
// kMaxMagnitude, so a larger value is corruption, not data.
constexpr float kMaxAbsAction = 1.0001f;
constexpr float kMaxMagnitude = 1e6f;

template <typename T>
void AppendBytes(const T& v, std::string* out) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(v));
}

// The content checksum of one demo: its shape, seed, success flag and every
// array, as stored.
uint32_t DemoCrc(const Demo& d, int obs_dim, int action_dim) {
  std::string bytes;
  bytes.reserve(32 + 4 * (d.obs.size() + d.actions.size() + d.rewards.size()) + d.dones.size());
  AppendBytes(static_cast<int64_t>(d.length), &bytes);
  AppendBytes(static_cast<int64_t>(obs_dim), &bytes);
  AppendBytes(static_cast<int64_t>(action_dim), &bytes);
  AppendBytes(static_cast<uint64_t>(d.seed), &bytes);
  AppendBytes(static_cast<uint8_t>(d.success ? 1 : 0), &bytes);
  bytes.append(reinterpret_cast<const char*>(d.obs.data()), 4 * d.obs.size());
  bytes.append(reinterpret_cast<const char*>(d.actions.data()), 4 * d.actions.size());
  bytes.append(reinterpret_cast<const char*>(d.rewards.data()), 4 * d.rewards.size());
  bytes.append(reinterpret_cast<const char*>(d.dones.data()), d.dones.size());
  return Crc32c(bytes);
}

// The whole file's checksum: the demo count, every demo's checksum in order
// and the string attributes of /data (task, env_args, ...).
uint32_t FileCrc(const std::vector<uint32_t>& demo_crcs,
                 const std::map<std::string, std::string>& attrs) {
  std::string bytes;
  AppendBytes(static_cast<int64_t>(demo_crcs.size()), &bytes);
  for (uint32_t c : demo_crcs) AppendBytes(c, &bytes);
  for (const auto& [k, v] : attrs) {
    AppendBytes(static_cast<int64_t>(k.size()), &bytes);
    bytes += k;
    AppendBytes(static_cast<int64_t>(v.size()), &bytes);
    bytes += v;
  }
  return Crc32c(bytes);
}

// The first value outside [-bound, bound] (NaN included), or -1.
int64_t FirstOutside(const std::vector<float>& v, float bound) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!(std::fabs(v[i]) <= bound)) return static_cast<int64_t>(i);
  }
  return -1;
}

// 1 and *value if obj has an integer attribute `name`, 0 if it has none, -1
// if it has one that cannot be read as an integer.
int ReadInt64Attr(hid_t obj, const char* name, int64_t* value) {
  if (H5Aexists(obj, name) <= 0) return 0;
  const hid_t attr = H5Aopen(obj, name, H5P_DEFAULT);
  if (attr < 0) return -1;
  const hid_t type = H5Aget_type(attr);
  int r = -1;
  if (H5Tget_class(type) == H5T_INTEGER && H5Aread(attr, H5T_NATIVE_INT64, value) >= 0) r = 1;
  H5Tclose(type);
  H5Aclose(attr);
  return r;
}

// HDF5 prints its error stack to stderr by default; we report our own.
void SilenceHdf5() {
  static const bool once = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)once;
}

bool WriteStringAttr(hid_t obj, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<size_t>(value.size(), 1));
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  const bool ok = attr >= 0 && H5Awrite(attr, type, padded.data()) >= 0;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  return ok;
}

bool WriteInt64Attr(hid_t obj, const std::string& name, int64_t value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  const bool ok = attr >= 0 && H5Awrite(attr, H5T_NATIVE_INT64, &value) >= 0;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  return ok;
}

bool WriteDataset(hid_t group, const char* name, hid_t file_type, hid_t mem_type, int rank,
                  const hsize_t* dims, const void* data) {
  const hid_t space = H5Screate_simple(rank, dims, nullptr);
  const hid_t ds = H5Dcreate2(group, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const bool ok = ds >= 0 && H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
  if (ds >= 0) H5Dclose(ds);
  H5Sclose(space);
  return ok;
}

// Iteration callback collecting the names of string attributes.
herr_t CollectAttr(hid_t obj, const char* name, const H5A_info_t*, void* out) {
  auto* attrs = static_cast<std::map<std::string, std::string>*>(out);
  const hid_t attr = H5Aopen(obj, name, H5P_DEFAULT);
  if (attr < 0) return 0;
  const hid_t type = H5Aget_type(attr);
  if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    std::string value(H5Tget_size(type), '\0');
    const hid_t mem = H5Tcopy(type);
    if (H5Aread(attr, mem, value.data()) >= 0) {
      value.resize(std::strlen(value.c_str()));
      (*attrs)[name] = value;
    }
    H5Tclose(mem);
  }
  H5Tclose(type);
  H5Aclose(attr);
  return 0;
}

}  // namespace

int64_t DemoSet::total_samples() const {
  int64_t n = 0;
  for (const Demo& d : demos) n += d.length;
  return n;
}

absl::StatusOr<std::unique_ptr<DemoWriter>> DemoWriter::Create(
    const std::string& path, int obs_dim, int action_dim,
    const std::map<std::string, std::string>& attrs, bool overwrite) {
  SilenceHdf5();
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(path, ec)) {
    return absl::AlreadyExistsError(
        absl::StrCat("'", path, "' already exists; pass --force to overwrite it"));
  }
  std::unique_ptr<DemoWriter> w(new DemoWriter());
  w->path_ = path;
  w->tmp_path_ = absl::StrCat(path, ".partial-", getpid());
  w->obs_dim_ = obs_dim;
  w->action_dim_ = action_dim;
  w->file_ = H5Fcreate(w->tmp_path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (w->file_ < 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", w->tmp_path_, "' (is the directory writable?)"));
  }
  w->data_ = H5Gcreate2(w->file_, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  bool ok = w->data_ >= 0;
  for (const auto& [k, v] : attrs) ok = ok && WriteStringAttr(w->data_, k, v);
  w->attrs_ = attrs;
  if (!ok) return absl::InternalError(absl::StrCat("'", w->tmp_path_, "': HDF5 write failed"));
  return w;
}

DemoWriter::~DemoWriter() {
  if (data_ >= 0) H5Gclose(data_);
  if (file_ >= 0) H5Fclose(file_);
  if (!finished_ && !tmp_path_.empty()) std::remove(tmp_path_.c_str());
}

absl::Status DemoWriter::Append(const Demo& demo) {
  const hsize_t T = demo.length;
  if (demo.length <= 0 || demo.obs.size() != T * obs_dim_ ||
      demo.actions.size() != T * action_dim_ || demo.rewards.size() != T ||
      demo.dones.size() != T) {
    return absl::InvalidArgumentError("DemoWriter::Append: demo arrays disagree with its length");
  }
  if (FirstOutside(demo.actions, kMaxAbsAction) >= 0 ||
      FirstOutside(demo.obs, kMaxMagnitude) >= 0 ||
      FirstOutside(demo.rewards, kMaxMagnitude) >= 0) {
    return absl::InvalidArgumentError(
        "DemoWriter::Append: a value is non-finite or out of range (actions must lie in [-1, 1])");
  }
  const uint32_t crc = DemoCrc(demo, obs_dim_, action_dim_);
  const std::string name = absl::StrCat("demo_", num_demos_);
  const hid_t g = H5Gcreate2(data_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return absl::InternalError(absl::StrCat("'", tmp_path_, "': cannot create ", name));
  const hsize_t od[2] = {T, static_cast<hsize_t>(obs_dim_)};
  const hsize_t ad[2] = {T, static_cast<hsize_t>(action_dim_)};
  bool ok =
      WriteDataset(g, "obs", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 2, od, demo.obs.data()) &&
      WriteDataset(g, "actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 2, ad, demo.actions.data()) &&
      WriteDataset(g, "rewards", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 1, &T, demo.rewards.data()) &&
      WriteDataset(g, "dones", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, &T, demo.dones.data()) &&
      WriteInt64Attr(g, "num_samples", demo.length) &&
      WriteInt64Attr(g, "seed", static_cast<int64_t>(demo.seed)) &&
      WriteInt64Attr(g, "success", demo.success ? 1 : 0) && WriteInt64Attr(g, "crc32c", crc);
  H5Gclose(g);
  if (!ok) return absl::InternalError(absl::StrCat("'", tmp_path_, "': writing ", name, " failed"));
  demo_crcs_.push_back(crc);
  ++num_demos_;
  total_ += demo.length;
  return absl::OkStatus();
}

absl::Status DemoWriter::Finish() {
  bool ok = WriteInt64Attr(data_, "total", total_) &&
            WriteInt64Attr(data_, "num_demos", num_demos_) &&
            WriteInt64Attr(data_, "demos_crc32c", FileCrc(demo_crcs_, attrs_));
  ok = H5Gclose(data_) >= 0 && ok;
  data_ = -1;
  ok = H5Fclose(file_) >= 0 && ok;
  file_ = -1;
  if (!ok) return absl::InternalError(absl::StrCat("'", tmp_path_, "': closing failed"));
  std::error_code ec;
  std::filesystem::rename(tmp_path_, path_, ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot rename '", tmp_path_, "' to '", path_, "': ", ec.message()));
  }
  finished_ = true;
  return absl::OkStatus();
}

namespace {

// Reads a float or uint8 dataset of the expected rank; dims out.
absl::Status ReadArray(hid_t group, const std::string& where, const char* name, int rank,
                       hid_t mem_type, size_t elem_size, std::vector<hsize_t>* dims,
                       std::vector<char>* out) {
  if (H5Lexists(group, name, H5P_DEFAULT) <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": missing dataset '", name, "'"));
  }
  const hid_t ds = H5Dopen2(group, name, H5P_DEFAULT);
  if (ds < 0) return absl::InvalidArgumentError(absl::StrCat(where, "/", name, ": not a dataset"));
  const hid_t space = H5Dget_space(ds);
  const int r = H5Sget_simple_extent_ndims(space);
  absl::Status status;
  if (r != rank) {
    status = absl::InvalidArgumentError(
        absl::StrCat(where, "/", name, ": rank ", r, ", expected ", rank));
  } else {
    dims->assign(rank, 0);
    H5Sget_simple_extent_dims(space, dims->data(), nullptr);
    size_t n = 1;
    for (hsize_t d : *dims) n *= d;
    out->assign(n * elem_size, 0);
    if (n > 0 && H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) < 0) {
      status = absl::InvalidArgumentError(
          absl::StrCat(where, "/", name, ": cannot be read as the expected type"));
    }
  }
  H5Sclose(space);
  H5Dclose(ds);
  return status;
}

}  // namespace

absl::StatusOr<DemoSet> ReadDemosInProcess(const std::string& path) {
  SilenceHdf5();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return absl::NotFoundError(absl::StrCat("dataset '", path, "' does not exist"));
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("dataset '", path, "' is not an HDF5 file"));
  }
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("dataset '", path, "' cannot be opened (truncated or corrupted?)"));
  }
  DemoSet set;
  absl::Status status;
  hid_t data = -1;
  if (H5Lexists(file, "data", H5P_DEFAULT) <= 0 ||
      (data = H5Gopen2(file, "data", H5P_DEFAULT)) < 0) {
    status = absl::InvalidArgumentError(
        absl::StrCat("dataset '", path, "': no /data group (robomimic layout expected)"));
  }
  if (status.ok()) {
    hsize_t idx = 0;
    H5Aiterate2(data, H5_INDEX_NAME, H5_ITER_INC, &idx, CollectAttr, &set.attrs);
    // Files written by DemoWriter carry checksums; files from elsewhere
    // (robomimic's own) have none and are read unchecked.
    int64_t file_crc = 0;
    const int has_file_crc = ReadInt64Attr(data, "demos_crc32c", &file_crc);
    if (has_file_crc < 0) {
      status = absl::DataLossError(
          absl::StrCat("dataset '", path, "': /data's checksum attribute is unreadable"));
    }
    std::vector<uint32_t> demo_crcs;
    bool any_demo_crc = false;
    H5G_info_t info;
    H5Gget_info(data, &info);
    for (hsize_t i = 0; status.ok(); ++i) {
      const std::string name = absl::StrCat("demo_", i);
      if (H5Lexists(data, name.c_str(), H5P_DEFAULT) <= 0) break;
      const std::string where = absl::StrCat("dataset '", path, "' /data/", name);
      const hid_t g = H5Gopen2(data, name.c_str(), H5P_DEFAULT);
      if (g < 0) {
        status = absl::InvalidArgumentError(absl::StrCat(where, ": not a group"));
        break;
      }
      std::vector<hsize_t> od, ad, rd, dd;
      std::vector<char> ob, ab, rb, db;
      status = ReadArray(g, where, "obs", 2, H5T_NATIVE_FLOAT, 4, &od, &ob);
      if (status.ok()) status = ReadArray(g, where, "actions", 2, H5T_NATIVE_FLOAT, 4, &ad, &ab);
      if (status.ok()) status = ReadArray(g, where, "rewards", 1, H5T_NATIVE_FLOAT, 4, &rd, &rb);
      if (status.ok()) status = ReadArray(g, where, "dones", 1, H5T_NATIVE_UINT8, 1, &dd, &db);
      if (status.ok()) {
        const hsize_t T = od[0];
        if (T == 0) {
          status = absl::InvalidArgumentError(absl::StrCat(where, ": empty demo"));
        } else if (ad[0] != T || rd[0] != T || dd[0] != T) {
          status = absl::InvalidArgumentError(absl::StrCat(where, ": lengths disagree (obs ", T,
                                                           ", actions ", ad[0], ", rewards ", rd[0],
                                                           ", dones ", dd[0], ")"));
        } else if (set.demos.empty()) {
          set.obs_dim = static_cast<int>(od[1]);
          set.action_dim = static_cast<int>(ad[1]);
        } else if (od[1] != static_cast<hsize_t>(set.obs_dim) ||
                   ad[1] != static_cast<hsize_t>(set.action_dim)) {
          status = absl::InvalidArgumentError(absl::StrCat(where, ": obs/action widths ", od[1],
                                                           "/", ad[1], " differ from demo_0's ",
                                                           set.obs_dim, "/", set.action_dim));
        }
        if (status.ok()) {
          Demo d;
          d.length = static_cast<int>(T);
          d.obs.resize(ob.size() / 4);
          std::memcpy(d.obs.data(), ob.data(), ob.size());
          d.actions.resize(ab.size() / 4);
          std::memcpy(d.actions.data(), ab.data(), ab.size());
          d.rewards.resize(T);
          std::memcpy(d.rewards.data(), rb.data(), rb.size());
          d.dones.assign(db.begin(), db.end());
          int64_t v = 0;
          if (ReadInt64Attr(g, "seed", &v) == 1) d.seed = static_cast<uint64_t>(v);
          if (ReadInt64Attr(g, "success", &v) == 1) d.success = v != 0;
          auto outside = [&](const char* what, const std::vector<float>& a, float bound,
                             int width) {
            const int64_t i = FirstOutside(a, bound);
            if (i < 0) return false;
            status = absl::InvalidArgumentError(absl::StrCat(
                where, "/", what, "[", i / width, ", ", i % width, "] = ", a[i],
                std::isfinite(a[i]) ? absl::StrCat(" is outside [-", bound, ", ", bound, "]")
                                    : std::string(" is not finite"),
                std::string(what) == "actions" ? " (actions are normalised to [-1, 1])" : ""));
            return true;
          };
          if (outside("actions", d.actions, kMaxAbsAction, set.action_dim) ||
              outside("obs", d.obs, kMaxMagnitude, set.obs_dim) ||
              outside("rewards", d.rewards, kMaxMagnitude, 1)) {
            // status says which value
          } else {
            const uint32_t crc = DemoCrc(d, set.obs_dim, set.action_dim);
            int64_t stored = 0;
            const int has = ReadInt64Attr(g, "crc32c", &stored);
            if (has < 0 || (has == 0 && has_file_crc == 1)) {
              status = absl::DataLossError(absl::StrCat(where, ": checksum missing or unreadable"));
            } else if (has == 1 && static_cast<uint32_t>(stored) != crc) {
              status = absl::DataLossError(absl::StrCat(
                  where, ": content checksum mismatch (the file is corrupted; collect it again)"));
            } else {
              any_demo_crc = any_demo_crc || has == 1;
              demo_crcs.push_back(crc);
              set.demos.push_back(std::move(d));
            }
          }
        }
      }
      H5Gclose(g);
    }
    if (status.ok() && set.demos.empty()) {
      status = absl::InvalidArgumentError(absl::StrCat(
          "dataset '", path, "': no demos (expected /data/demo_0, /data/demo_1, ...)"));
    }
    if (status.ok() && any_demo_crc && has_file_crc != 1) {
      status = absl::DataLossError(
          absl::StrCat("dataset '", path, "': the demos carry checksums but /data's is missing"));
    }
    if (status.ok() && has_file_crc == 1 &&
        static_cast<uint32_t>(file_crc) != FileCrc(demo_crcs, set.attrs)) {
      status = absl::DataLossError(absl::StrCat("dataset '", path,
                                                "': file checksum mismatch (a demo missing or "
                                                "reordered, or /data's attributes changed)"));
    }
    H5Gclose(data);
  }
  H5Fclose(file);
  if (!status.ok()) return status;
  return set;
}

namespace {

// The child's answer over the pipe: a status, then the data.
template <typename T>
void Put(const T& v, std::string* out) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(v));
}
void PutString(const std::string& v, std::string* out) {
  Put<uint64_t>(v.size(), out);
  out->append(v);
}
template <typename T>
void PutVector(const std::vector<T>& v, std::string* out) {
  Put<uint64_t>(v.size(), out);
  out->append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

std::string Encode(const absl::StatusOr<DemoSet>& r) {
  std::string out;
  Put<int32_t>(static_cast<int32_t>(r.status().code()), &out);
  if (!r.ok()) {
    PutString(std::string(r.status().message()), &out);
    return out;
  }
  Put<int32_t>(r->obs_dim, &out);
  Put<int32_t>(r->action_dim, &out);
  Put<uint64_t>(r->attrs.size(), &out);
  for (const auto& [k, v] : r->attrs) {
    PutString(k, &out);
    PutString(v, &out);
  }
  Put<uint64_t>(r->demos.size(), &out);
  for (const Demo& d : r->demos) {
    Put<int32_t>(d.length, &out);
    Put<uint64_t>(d.seed, &out);
    Put<uint8_t>(d.success ? 1 : 0, &out);
    PutVector(d.obs, &out);
    PutVector(d.actions, &out);
    PutVector(d.rewards, &out);
    PutVector(d.dones, &out);
  }
  return out;
}

class Reader {
 public:
  explicit Reader(const std::string& s) : s_(s) {}
  template <typename T>
  bool Get(T* v) {
    if (s_.size() - pos_ < sizeof(T)) return false;
    std::memcpy(v, s_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetString(std::string* v) {
    uint64_t n = 0;
    if (!Get(&n) || s_.size() - pos_ < n) return false;
    v->assign(s_, pos_, n);
    pos_ += n;
    return true;
  }
  template <typename T>
  bool GetVector(std::vector<T>* v) {
    uint64_t n = 0;
    if (!Get(&n) || (s_.size() - pos_) / sizeof(T) < n) return false;
    v->resize(n);
    std::memcpy(v->data(), s_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  bool done() const { return pos_ == s_.size(); }

 private:
  const std::string& s_;
  size_t pos_ = 0;
};

absl::StatusOr<DemoSet> Decode(const std::string& bytes, const std::string& path) {
  Reader in(bytes);
  int32_t code = 0;
  const absl::Status broken =
      absl::InternalError(absl::StrCat("dataset '", path, "': the reader process's answer is cut"));
  if (!in.Get(&code)) return broken;
  if (code != 0) {
    std::string message;
    if (!in.GetString(&message)) return broken;
    return absl::Status(static_cast<absl::StatusCode>(code), message);
  }
  DemoSet set;
  uint64_t n = 0;
  if (!in.Get(&set.obs_dim) || !in.Get(&set.action_dim) || !in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    std::string k, v;
    if (!in.GetString(&k) || !in.GetString(&v)) return broken;
    set.attrs[k] = v;
  }
  if (!in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    Demo d;
    uint8_t success = 0;
    if (!in.Get(&d.length) || !in.Get(&d.seed) || !in.Get(&success) || !in.GetVector(&d.obs) ||
        !in.GetVector(&d.actions) || !in.GetVector(&d.rewards) || !in.GetVector(&d.dones)) {
      return broken;
    }
    d.success = success != 0;
    set.demos.push_back(std::move(d));
  }
  if (!in.done()) return broken;
  return set;
}

}  // namespace

// libhdf5 is not hardened against hostile files: a corrupted one can crash
// it (a fuzzer found a SEGV inside H5Aexists within seconds). So the file is
// read in a child process, which sends back what ReadDemosInProcess
// returned; a child killed by a signal means the file is corrupt, and the
// caller gets an error instead of a crash.
absl::StatusOr<DemoSet> ReadDemos(const std::string& path) {
  int fds[2];
  if (pipe(fds) != 0) return ReadDemosInProcess(path);  // no sandbox without a pipe
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return ReadDemosInProcess(path);
  }
  if (pid == 0) {
    close(fds[0]);
    // Lets a test check that a crashing reader becomes an error.
    if (std::getenv("DEHP_TEST_DEMO_READER_CRASH") != nullptr) raise(SIGSEGV);
    const std::string bytes = Encode(ReadDemosInProcess(path));
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t w = write(fds[1], bytes.data() + done, bytes.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) _exit(2);
      done += static_cast<size_t>(w);
    }
    _exit(0);
  }
  close(fds[1]);
  std::string bytes;
  char buf[1 << 16];
  while (true) {
    const ssize_t r = read(fds[0], buf, sizeof(buf));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    bytes.append(buf, static_cast<size_t>(r));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    return absl::DataLossError(absl::StrCat("dataset '", path,
                                            "' is corrupted: the HDF5 library crashed reading it (",
                                            strsignal(WTERMSIG(status)), ")"));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return absl::InternalError(absl::StrCat("dataset '", path, "': the reader process failed"));
  }
  return Decode(bytes, path);
}

}  // namespace dehp

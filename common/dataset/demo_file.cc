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
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/crc32c.h"

namespace dehp {
namespace {

// Values a demo may hold: actions are normalised to [-1, 1] (a little
// slack for rounding); observations and rewards of any task are far below
// kMaxMagnitude, so a larger value is corruption, not data.
constexpr float kMaxAbsAction = 1.0001f;
constexpr float kMaxMagnitude = 1e6f;
constexpr double kMaxState = 1e9;  // positions, velocities, quaternions, time
// Attributes of /data the writer owns.
const char* const kReservedAttrs[] = {"total", "num_demos", "demos_crc32c", "obs_keys"};
// Every kValidEvery-th demo goes to mask/valid (robomimic's 90/10 split).
constexpr int kValidEvery = 10;

bool Reserved(const std::string& name) {
  for (const char* r : kReservedAttrs) {
    if (name == r) return true;
  }
  return false;
}

template <typename T>
void AppendBytes(const T& v, std::string* out) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(v));
}

template <typename T>
void AppendArray(const std::vector<T>& v, std::string* out) {
  out->append(reinterpret_cast<const char*>(v.data()), sizeof(T) * v.size());
}

// The content checksum of one demo: its shape, seed, success flag and every
// array, as stored. final_obs and states enter only when present, so files
// of the older layout keep their checksums.
uint32_t DemoCrc(const Demo& d, int obs_dim, int action_dim) {
  std::string bytes;
  bytes.reserve(32 + 4 * (d.obs.size() + d.actions.size() + d.rewards.size()) + d.dones.size() +
                4 * d.final_obs.size() + 8 * d.states.size());
  AppendBytes(static_cast<int64_t>(d.length), &bytes);
  AppendBytes(static_cast<int64_t>(obs_dim), &bytes);
  AppendBytes(static_cast<int64_t>(action_dim), &bytes);
  AppendBytes(static_cast<uint64_t>(d.seed), &bytes);
  AppendBytes(static_cast<uint8_t>(d.success ? 1 : 0), &bytes);
  AppendArray(d.obs, &bytes);
  AppendArray(d.actions, &bytes);
  AppendArray(d.rewards, &bytes);
  AppendArray(d.dones, &bytes);
  AppendArray(d.final_obs, &bytes);
  AppendArray(d.states, &bytes);
  return Crc32c(bytes);
}

// The whole file's checksum: the demo count, every demo's checksum in order
// and the attributes of /data (task, env_args, ...; the numeric ones and the
// key order only when present, as for DemoCrc).
uint32_t FileCrc(const std::vector<uint32_t>& demo_crcs, const DemoLayout& layout) {
  std::string bytes;
  AppendBytes(static_cast<int64_t>(demo_crcs.size()), &bytes);
  for (uint32_t c : demo_crcs) AppendBytes(c, &bytes);
  auto put = [&](const std::string& s) {
    AppendBytes(static_cast<int64_t>(s.size()), &bytes);
    bytes += s;
  };
  for (const auto& [k, v] : layout.attrs) {
    put(k);
    put(v);
  }
  for (const auto& [k, v] : layout.int_attrs) {
    put(k);
    AppendBytes(v, &bytes);
  }
  for (const auto& [k, v] : layout.float_attrs) {
    put(k);
    AppendBytes(v, &bytes);
  }
  for (const ObsKey& key : layout.obs_keys) {
    put(key.name);
    AppendBytes(static_cast<int64_t>(key.size), &bytes);
  }
  if (!layout.obs_keys.empty()) AppendBytes(static_cast<int64_t>(layout.state_dim), &bytes);
  return Crc32c(bytes);
}

// The first value outside [-bound, bound] (NaN included), or -1.
template <typename T>
int64_t FirstOutside(const std::vector<T>& v, T bound) {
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
  const hid_t space = H5Aget_space(attr);
  int r = -1;
  if (H5Tget_class(type) == H5T_INTEGER && H5Sget_simple_extent_npoints(space) == 1 &&
      H5Aread(attr, H5T_NATIVE_INT64, value) >= 0) {
    r = 1;
  }
  H5Sclose(space);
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

bool WriteScalarAttr(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
                     const void* value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT);
  const bool ok = attr >= 0 && H5Awrite(attr, mem_type, value) >= 0;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  return ok;
}

bool WriteInt64Attr(hid_t obj, const std::string& name, int64_t value) {
  return WriteScalarAttr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

bool WriteDoubleAttr(hid_t obj, const std::string& name, double value) {
  return WriteScalarAttr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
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

// A 1-D dataset of fixed-length strings (h5py reads it as bytes, the way
// robomimic's masks are stored).
bool WriteStringList(hid_t group, const char* name, const std::vector<std::string>& values) {
  size_t width = 1;
  for (const std::string& v : values) width = std::max(width, v.size());
  std::string packed(width * values.size(), '\0');
  for (size_t i = 0; i < values.size(); ++i) packed.replace(i * width, values[i].size(), values[i]);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, width);
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  const hsize_t n = values.size();
  const bool ok = WriteDataset(group, name, type, type, 1, &n, packed.data());
  H5Tclose(type);
  return ok;
}

// Writes a (T, sum of key sizes) row-major array as one (T, size) dataset
// per key under a new group `name`.
bool WriteKeyed(hid_t parent, const char* name, const std::vector<ObsKey>& keys, hsize_t T,
                int width, const float* rows) {
  const hid_t g = H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return false;
  bool ok = true;
  std::vector<float> slice;
  int offset = 0;
  for (const ObsKey& key : keys) {
    slice.resize(T * key.size);
    for (hsize_t t = 0; t < T; ++t) {
      std::memcpy(&slice[t * key.size], rows + t * width + offset, 4 * key.size);
    }
    const hsize_t dims[2] = {T, static_cast<hsize_t>(key.size)};
    ok = ok &&
         WriteDataset(g, key.name.c_str(), H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 2, dims, slice.data());
    offset += key.size;
  }
  H5Gclose(g);
  return ok;
}

// Iteration callback collecting the attributes of /data by kind.
herr_t CollectAttr(hid_t obj, const char* name, const H5A_info_t*, void* out) {
  auto* layout = static_cast<DemoLayout*>(out);
  const hid_t attr = H5Aopen(obj, name, H5P_DEFAULT);
  if (attr < 0) return 0;
  const hid_t type = H5Aget_type(attr);
  const hid_t space = H5Aget_space(attr);
  const bool scalar = H5Sget_simple_extent_npoints(space) == 1;
  const H5T_class_t cls = H5Tget_class(type);
  if (cls == H5T_STRING && !H5Tis_variable_str(type) && scalar) {
    std::string value(H5Tget_size(type), '\0');
    const hid_t mem = H5Tcopy(type);
    if (H5Aread(attr, mem, value.data()) >= 0) {
      value.resize(std::strlen(value.c_str()));
      layout->attrs[name] = value;
    }
    H5Tclose(mem);
  } else if (cls == H5T_INTEGER && scalar && !Reserved(name)) {
    int64_t v = 0;
    if (H5Aread(attr, H5T_NATIVE_INT64, &v) >= 0) layout->int_attrs[name] = v;
  } else if (cls == H5T_FLOAT && scalar) {
    double v = 0;
    if (H5Aread(attr, H5T_NATIVE_DOUBLE, &v) >= 0) layout->float_attrs[name] = v;
  }
  H5Sclose(space);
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

absl::StatusOr<std::unique_ptr<DemoWriter>> DemoWriter::Create(const std::string& path,
                                                               const DemoLayout& layout,
                                                               bool overwrite) {
  SilenceHdf5();
  DemoLayout l = layout;
  if (l.obs_dim <= 0 || l.action_dim <= 0 || l.state_dim < 0) {
    return absl::InvalidArgumentError("DemoWriter: obs_dim and action_dim must be positive");
  }
  if (l.obs_keys.empty()) l.obs_keys = {{"state", l.obs_dim}};
  int sum = 0;
  std::set<std::string> names;
  for (const ObsKey& k : l.obs_keys) {
    if (k.size <= 0 || k.name.empty() || k.name.find_first_of(",/") != std::string::npos ||
        !names.insert(k.name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("DemoWriter: observation key '", k.name, "' (size ", k.size,
                       ") is empty, repeated, contains ',' or '/', or has no width"));
    }
    sum += k.size;
  }
  if (sum != l.obs_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("DemoWriter: observation keys cover ", sum, " of ", l.obs_dim, " values"));
  }
  std::vector<std::string> attr_names;
  for (const auto& [k, v] : l.attrs) attr_names.push_back(k);
  for (const auto& [k, v] : l.int_attrs) attr_names.push_back(k);
  for (const auto& [k, v] : l.float_attrs) attr_names.push_back(k);
  for (const std::string& k : attr_names) {
    if (Reserved(k)) {
      return absl::InvalidArgumentError(absl::StrCat("DemoWriter: '", k, "' is reserved"));
    }
  }
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(path, ec)) {
    return absl::AlreadyExistsError(
        absl::StrCat("'", path, "' already exists; pass --force to overwrite it"));
  }
  std::unique_ptr<DemoWriter> w(new DemoWriter());
  w->path_ = path;
  w->tmp_path_ = absl::StrCat(path, ".partial-", getpid());
  w->layout_ = l;
  w->file_ = H5Fcreate(w->tmp_path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (w->file_ < 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", w->tmp_path_, "' (is the directory writable?)"));
  }
  w->data_ = H5Gcreate2(w->file_, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  bool ok = w->data_ >= 0;
  for (const auto& [k, v] : l.attrs) ok = ok && WriteStringAttr(w->data_, k, v);
  for (const auto& [k, v] : l.int_attrs) ok = ok && WriteInt64Attr(w->data_, k, v);
  for (const auto& [k, v] : l.float_attrs) ok = ok && WriteDoubleAttr(w->data_, k, v);
  std::vector<std::string> key_names;
  for (const ObsKey& k : l.obs_keys) key_names.push_back(k.name);
  ok = ok && WriteStringAttr(w->data_, "obs_keys", absl::StrJoin(key_names, ","));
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
  const int obs_dim = layout_.obs_dim, action_dim = layout_.action_dim;
  const int state_dim = layout_.state_dim;
  if (demo.length <= 0 || demo.obs.size() != T * obs_dim || demo.actions.size() != T * action_dim ||
      demo.rewards.size() != T || demo.dones.size() != T ||
      demo.final_obs.size() != static_cast<size_t>(obs_dim) ||
      demo.states.size() != T * state_dim) {
    return absl::InvalidArgumentError(
        "DemoWriter::Append: demo arrays disagree with its length or the layout (final_obs is "
        "required, states exactly when the layout has state_dim > 0)");
  }
  if (FirstOutside(demo.actions, kMaxAbsAction) >= 0 ||
      FirstOutside(demo.obs, kMaxMagnitude) >= 0 ||
      FirstOutside(demo.final_obs, kMaxMagnitude) >= 0 ||
      FirstOutside(demo.rewards, kMaxMagnitude) >= 0 || FirstOutside(demo.states, kMaxState) >= 0) {
    return absl::InvalidArgumentError(
        "DemoWriter::Append: a value is non-finite or out of range (actions must lie in [-1, 1])");
  }
  const uint32_t crc = DemoCrc(demo, obs_dim, action_dim);
  const std::string name = absl::StrCat("demo_", num_demos_);
  const hid_t g = H5Gcreate2(data_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return absl::InternalError(absl::StrCat("'", tmp_path_, "': cannot create ", name));
  std::vector<float> next(demo.obs.begin() + obs_dim, demo.obs.end());
  next.insert(next.end(), demo.final_obs.begin(), demo.final_obs.end());
  const hsize_t ad[2] = {T, static_cast<hsize_t>(action_dim)};
  const hsize_t sd[2] = {T, static_cast<hsize_t>(state_dim)};
  bool ok =
      WriteKeyed(g, "obs", layout_.obs_keys, T, obs_dim, demo.obs.data()) &&
      WriteKeyed(g, "next_obs", layout_.obs_keys, T, obs_dim, next.data()) &&
      WriteDataset(g, "actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 2, ad, demo.actions.data()) &&
      WriteDataset(g, "rewards", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 1, &T, demo.rewards.data()) &&
      WriteDataset(g, "dones", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, &T, demo.dones.data()) &&
      (state_dim == 0 ||
       WriteDataset(g, "states", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, sd, demo.states.data())) &&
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
  std::vector<std::string> train, valid;
  for (int i = 0; i < num_demos_; ++i) {
    (i % kValidEvery == kValidEvery - 1 ? valid : train).push_back(absl::StrCat("demo_", i));
  }
  bool ok = WriteInt64Attr(data_, "total", total_) &&
            WriteInt64Attr(data_, "num_demos", num_demos_) &&
            WriteInt64Attr(data_, "demos_crc32c", FileCrc(demo_crcs_, layout_));
  ok = H5Gclose(data_) >= 0 && ok;
  data_ = -1;
  const hid_t mask = H5Gcreate2(file_, "mask", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ok = ok && mask >= 0 && WriteStringList(mask, "train", train) &&
       WriteStringList(mask, "valid", valid);
  if (mask >= 0) H5Gclose(mask);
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

// Reads a dataset of the expected rank as mem_type; dims out.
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
        absl::StrCat(where, "/", name, ": rank ", r, ", expected ", rank,
                     rank == 2 && r > 2 ? " (image observations are not supported)" : ""));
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

template <typename T>
std::vector<T> As(const std::vector<char>& bytes) {
  std::vector<T> v(bytes.size() / sizeof(T));
  std::memcpy(v.data(), bytes.data(), bytes.size());
  return v;
}

// One demo's observation-like array `name` as (T, width) rows: either a group
// of (T, n) float datasets, one per key, read in `order` (by name when order
// is empty), or, in the older layout of this project, one (T, width) dataset
// (keys then come back empty).
absl::Status ReadKeyed(hid_t g, const std::string& where, const char* name,
                       const std::vector<std::string>& order, hsize_t* T, std::vector<ObsKey>* keys,
                       std::vector<float>* rows) {
  keys->clear();
  rows->clear();
  if (H5Lexists(g, name, H5P_DEFAULT) <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": missing '", name, "'"));
  }
  H5O_info_t info;
  if (H5Oget_info_by_name(g, name, &info, H5P_DEFAULT) < 0) {
    return absl::InvalidArgumentError(absl::StrCat(where, "/", name, ": unreadable"));
  }
  std::vector<hsize_t> dims;
  std::vector<char> bytes;
  if (info.type == H5O_TYPE_DATASET) {
    absl::Status s = ReadArray(g, where, name, 2, H5T_NATIVE_FLOAT, 4, &dims, &bytes);
    if (!s.ok()) return s;
    *T = dims[0];
    *rows = As<float>(bytes);
    keys->push_back({"", static_cast<int>(dims[1])});  // the flat layout: one unnamed key
    return absl::OkStatus();
  }
  if (info.type != H5O_TYPE_GROUP) {
    return absl::InvalidArgumentError(absl::StrCat(where, "/", name, ": not a group or dataset"));
  }
  const std::string inner = absl::StrCat(where, "/", name);
  const hid_t og = H5Gopen2(g, name, H5P_DEFAULT);
  if (og < 0) return absl::InvalidArgumentError(absl::StrCat(inner, ": cannot be opened"));
  std::vector<std::string> names = order;
  absl::Status status;
  if (names.empty()) {
    H5G_info_t ginfo;
    if (H5Gget_info(og, &ginfo) < 0 || ginfo.nlinks > 4096) {
      status = absl::InvalidArgumentError(absl::StrCat(inner, ": unreadable or too many keys"));
    }
    for (hsize_t i = 0; status.ok() && i < ginfo.nlinks; ++i) {
      char buf[256] = {};
      const ssize_t n =
          H5Lget_name_by_idx(og, ".", H5_INDEX_NAME, H5_ITER_INC, i, buf, sizeof(buf), H5P_DEFAULT);
      if (n <= 0 || n >= static_cast<ssize_t>(sizeof(buf))) {
        status = absl::InvalidArgumentError(absl::StrCat(inner, ": a key name is unreadable"));
      } else {
        names.emplace_back(buf, static_cast<size_t>(n));
      }
    }
    if (status.ok() && names.empty()) {
      status = absl::InvalidArgumentError(absl::StrCat(inner, ": no observation keys"));
    }
  }
  std::vector<std::vector<float>> parts;
  int width = 0;
  for (const std::string& key : names) {
    if (!status.ok()) break;
    status = ReadArray(og, inner, key.c_str(), 2, H5T_NATIVE_FLOAT, 4, &dims, &bytes);
    if (!status.ok()) break;
    if (!parts.empty() && dims[0] != *T) {
      status = absl::InvalidArgumentError(
          absl::StrCat(inner, "/", key, ": ", dims[0], " rows, but ", names[0], " has ", *T));
      break;
    }
    if (dims[1] == 0 || dims[1] > 1 << 16) {
      status = absl::InvalidArgumentError(absl::StrCat(inner, "/", key, ": width ", dims[1]));
      break;
    }
    *T = dims[0];
    keys->push_back({key, static_cast<int>(dims[1])});
    width += static_cast<int>(dims[1]);
    parts.push_back(As<float>(bytes));
  }
  H5Gclose(og);
  if (!status.ok()) return status;
  rows->resize(*T * width);
  int offset = 0;
  for (size_t k = 0; k < parts.size(); ++k) {
    const int n = (*keys)[k].size;
    for (hsize_t t = 0; t < *T; ++t) {
      std::memcpy(&(*rows)[t * width + offset], &parts[k][t * n], 4 * n);
    }
    offset += n;
  }
  return absl::OkStatus();
}

int Width(const std::vector<ObsKey>& keys) {
  int w = 0;
  for (const ObsKey& k : keys) w += k.size;
  return w;
}

// Reads demo group g into *d and checks it against the file's layout so far
// (*set's, set from demo_0).
absl::Status ReadDemo(hid_t g, const std::string& where, const std::vector<std::string>& order,
                      bool first, DemoSet* set, Demo* d) {
  hsize_t T = 0;
  std::vector<ObsKey> keys;
  absl::Status status = ReadKeyed(g, where, "obs", order, &T, &keys, &d->obs);
  std::vector<hsize_t> ad, rd, dd, sd;
  std::vector<char> ab, rb, db, sb;
  if (status.ok()) status = ReadArray(g, where, "actions", 2, H5T_NATIVE_FLOAT, 4, &ad, &ab);
  if (status.ok()) status = ReadArray(g, where, "rewards", 1, H5T_NATIVE_FLOAT, 4, &rd, &rb);
  if (status.ok()) status = ReadArray(g, where, "dones", 1, H5T_NATIVE_UINT8, 1, &dd, &db);
  const bool has_states = status.ok() && H5Lexists(g, "states", H5P_DEFAULT) > 0;
  if (has_states) status = ReadArray(g, where, "states", 2, H5T_NATIVE_DOUBLE, 8, &sd, &sb);
  if (!status.ok()) return status;
  if (T == 0) return absl::InvalidArgumentError(absl::StrCat(where, ": empty demo"));
  if (ad[0] != T || rd[0] != T || dd[0] != T || (has_states && sd[0] != T)) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": lengths disagree (obs ", T, ", actions ", ad[0], ", rewards ", rd[0],
                     ", dones ", dd[0], has_states ? absl::StrCat(", states ", sd[0]) : "", ")"));
  }
  const bool flat = keys.size() == 1 && keys[0].name.empty();
  const int obs_dim = Width(keys);
  const int state_dim = has_states ? static_cast<int>(sd[1]) : 0;
  if (first) {
    set->obs_dim = obs_dim;
    set->action_dim = static_cast<int>(ad[1]);
    set->obs_keys = flat ? std::vector<ObsKey>{} : keys;
    set->state_dim = state_dim;
  } else if (obs_dim != set->obs_dim || static_cast<int>(ad[1]) != set->action_dim ||
             (flat ? !set->obs_keys.empty() : keys != set->obs_keys) ||
             state_dim != set->state_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": obs/action/state widths ", obs_dim, "/", ad[1], "/", state_dim,
                     " or observation keys differ from demo_0's (", set->obs_dim, "/",
                     set->action_dim, "/", set->state_dim, ")"));
  }
  d->length = static_cast<int>(T);
  d->actions = As<float>(ab);
  d->rewards = As<float>(rb);
  d->dones.assign(db.begin(), db.end());
  if (has_states) d->states = As<double>(sb);
  if (!flat && H5Lexists(g, "next_obs", H5P_DEFAULT) > 0) {
    std::vector<std::string> names;
    for (const ObsKey& k : keys) names.push_back(k.name);
    hsize_t Tn = 0;
    std::vector<ObsKey> next_keys;
    std::vector<float> next;
    status = ReadKeyed(g, where, "next_obs", names, &Tn, &next_keys, &next);
    if (!status.ok()) return status;
    if (Tn != T || next_keys != keys) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, "/next_obs: shape differs from obs (", Tn, " rows)"));
    }
    const size_t w = obs_dim;
    if (!std::equal(next.begin(), next.end() - w, d->obs.begin() + w)) {
      for (hsize_t t = 0; t + 1 < T; ++t) {
        if (!std::equal(next.begin() + t * w, next.begin() + (t + 1) * w,
                        d->obs.begin() + (t + 1) * w)) {
          return absl::InvalidArgumentError(
              absl::StrCat(where, "/next_obs[", t, "] is not obs[", t + 1, "]"));
        }
      }
    }
    d->final_obs.assign(next.end() - w, next.end());
  }
  int64_t v = 0;
  if (ReadInt64Attr(g, "seed", &v) == 1) d->seed = static_cast<uint64_t>(v);
  if (ReadInt64Attr(g, "success", &v) == 1) d->success = v != 0;
  struct Check {
    const char* what;
    int64_t at;
    double value, bound;
    int width;
  };
  auto check = [&](const char* what, const auto& a, double bound, int width) -> Check {
    const int64_t i =
        FirstOutside(a, static_cast<typename std::decay_t<decltype(a)>::value_type>(bound));
    return {what, i, i < 0 ? 0.0 : static_cast<double>(a[i]), bound, width};
  };
  for (const Check& c : {check("actions", d->actions, kMaxAbsAction, set->action_dim),
                         check("obs", d->obs, kMaxMagnitude, set->obs_dim),
                         check("next_obs", d->final_obs, kMaxMagnitude, set->obs_dim),
                         check("rewards", d->rewards, kMaxMagnitude, 1),
                         check("states", d->states, kMaxState, std::max(1, set->state_dim))}) {
    if (c.at < 0) continue;
    const bool last = std::string(c.what) == "next_obs";
    return absl::InvalidArgumentError(absl::StrCat(
        where, "/", c.what, "[", last ? static_cast<int64_t>(T - 1) : c.at / c.width, ", ",
        c.at % c.width, "] = ", c.value,
        std::isfinite(c.value) ? absl::StrCat(" is outside [-", c.bound, ", ", c.bound, "]")
                               : std::string(" is not finite"),
        std::string(c.what) == "actions" ? " (actions are normalised to [-1, 1])" : ""));
  }
  return absl::OkStatus();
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
    H5Aiterate2(data, H5_INDEX_NAME, H5_ITER_INC, &idx, CollectAttr, &set);
    std::vector<std::string> order;
    if (auto it = set.attrs.find("obs_keys"); it != set.attrs.end()) {
      order = absl::StrSplit(it->second, ',', absl::SkipEmpty());
      set.attrs.erase(it);
    }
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
    for (hsize_t i = 0; status.ok(); ++i) {
      const std::string name = absl::StrCat("demo_", i);
      if (H5Lexists(data, name.c_str(), H5P_DEFAULT) <= 0) break;
      const std::string where = absl::StrCat("dataset '", path, "' /data/", name);
      const hid_t g = H5Gopen2(data, name.c_str(), H5P_DEFAULT);
      if (g < 0) {
        status = absl::InvalidArgumentError(absl::StrCat(where, ": not a group"));
        break;
      }
      Demo d;
      status = ReadDemo(g, where, order, set.demos.empty(), &set, &d);
      if (status.ok() && !set.demos.empty() &&
          d.final_obs.empty() != set.demos[0].final_obs.empty()) {
        status = absl::InvalidArgumentError(
            absl::StrCat(where, ": next_obs present in some demos and not in others"));
      }
      if (status.ok()) {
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
        static_cast<uint32_t>(file_crc) != FileCrc(demo_crcs, set)) {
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
  Put<int32_t>(r->state_dim, &out);
  Put<uint64_t>(r->obs_keys.size(), &out);
  for (const ObsKey& k : r->obs_keys) {
    PutString(k.name, &out);
    Put<int32_t>(k.size, &out);
  }
  Put<uint64_t>(r->attrs.size(), &out);
  for (const auto& [k, v] : r->attrs) {
    PutString(k, &out);
    PutString(v, &out);
  }
  Put<uint64_t>(r->int_attrs.size(), &out);
  for (const auto& [k, v] : r->int_attrs) {
    PutString(k, &out);
    Put(v, &out);
  }
  Put<uint64_t>(r->float_attrs.size(), &out);
  for (const auto& [k, v] : r->float_attrs) {
    PutString(k, &out);
    Put(v, &out);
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
    PutVector(d.final_obs, &out);
    PutVector(d.states, &out);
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
  if (!in.Get(&set.obs_dim) || !in.Get(&set.action_dim) || !in.Get(&set.state_dim) || !in.Get(&n)) {
    return broken;
  }
  for (uint64_t i = 0; i < n; ++i) {
    ObsKey k;
    if (!in.GetString(&k.name) || !in.Get(&k.size)) return broken;
    set.obs_keys.push_back(k);
  }
  if (!in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    std::string k, v;
    if (!in.GetString(&k) || !in.GetString(&v)) return broken;
    set.attrs[k] = v;
  }
  if (!in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    std::string k;
    int64_t v = 0;
    if (!in.GetString(&k) || !in.Get(&v)) return broken;
    set.int_attrs[k] = v;
  }
  if (!in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    std::string k;
    double v = 0;
    if (!in.GetString(&k) || !in.Get(&v)) return broken;
    set.float_attrs[k] = v;
  }
  if (!in.Get(&n)) return broken;
  for (uint64_t i = 0; i < n; ++i) {
    Demo d;
    uint8_t success = 0;
    if (!in.Get(&d.length) || !in.Get(&d.seed) || !in.Get(&success) || !in.GetVector(&d.obs) ||
        !in.GetVector(&d.actions) || !in.GetVector(&d.rewards) || !in.GetVector(&d.dones) ||
        !in.GetVector(&d.final_obs) || !in.GetVector(&d.states)) {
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

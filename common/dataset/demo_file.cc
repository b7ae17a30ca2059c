#include "common/dataset/demo_file.h"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"

namespace dehp {
namespace {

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
      WriteInt64Attr(g, "success", demo.success ? 1 : 0);
  H5Gclose(g);
  if (!ok) return absl::InternalError(absl::StrCat("'", tmp_path_, "': writing ", name, " failed"));
  ++num_demos_;
  total_ += demo.length;
  return absl::OkStatus();
}

absl::Status DemoWriter::Finish() {
  bool ok =
      WriteInt64Attr(data_, "total", total_) && WriteInt64Attr(data_, "num_demos", num_demos_);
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

absl::StatusOr<DemoSet> ReadDemos(const std::string& path) {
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
          auto finite = [](const std::vector<float>& v) {
            return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
          };
          if (!finite(d.obs) || !finite(d.actions) || !finite(d.rewards)) {
            status =
                absl::InvalidArgumentError(absl::StrCat(where, ": holds NaN or infinite values"));
          } else {
            set.demos.push_back(std::move(d));
          }
        }
      }
      H5Gclose(g);
    }
    if (status.ok() && set.demos.empty()) {
      status = absl::InvalidArgumentError(absl::StrCat(
          "dataset '", path, "': no demos (expected /data/demo_0, /data/demo_1, ...)"));
    }
    H5Gclose(data);
  }
  H5Fclose(file);
  if (!status.ok()) return status;
  return set;
}

}  // namespace dehp

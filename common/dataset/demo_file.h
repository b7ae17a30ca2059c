// Demonstration datasets in robomimic's HDF5 layout:
//
//   /data                      attrs: task, env_args (text config), total, + caller's attrs
//   /data/demo_<i>/obs         float32 (T, obs_dim)
//   /data/demo_<i>/actions     float32 (T, action_dim), normalised to [-1, 1]
//   /data/demo_<i>/rewards     float32 (T)
//   /data/demo_<i>/dones       uint8 (T)
//   /data/demo_<i>             attrs: num_samples, seed, success, crc32c
//   /data                      attrs: demos_crc32c (demo count, demo checksums, string attrs)
//
// crc32c is a CRC32C of a demo's shape, seed, success and arrays; a reader
// refuses a file whose checksums do not match, and values outside their
// bounds (actions beyond [-1, 1], observations or rewards beyond 1e6)
// whether the file has checksums or not (robomimic's own files do not).
//
// obs[t] is the observation the action actions[t] was chosen from. The writer
// builds the file under a temporary name and renames it into place only in
// Finish(), so an interrupted run never leaves a file that looks complete.
#ifndef DEHP_COMMON_DATASET_DEMO_FILE_H_
#define DEHP_COMMON_DATASET_DEMO_FILE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace dehp {

struct Demo {
  int length = 0;
  std::vector<float> obs;      // length x obs_dim
  std::vector<float> actions;  // length x action_dim
  std::vector<float> rewards;  // length
  std::vector<uint8_t> dones;  // length
  uint64_t seed = 0;
  bool success = false;
};

struct DemoSet {
  int obs_dim = 0;
  int action_dim = 0;
  std::map<std::string, std::string> attrs;  // string attributes of /data
  std::vector<Demo> demos;                   // in demo_<i> order
  int64_t total_samples() const;
};

class DemoWriter {
 public:
  // Fails if path exists and overwrite is false (the message says how to
  // allow it), or if the directory is not writable.
  static absl::StatusOr<std::unique_ptr<DemoWriter>> Create(
      const std::string& path, int obs_dim, int action_dim,
      const std::map<std::string, std::string>& attrs, bool overwrite);
  ~DemoWriter();  // without Finish(): removes the temporary file

  absl::Status Append(const Demo& demo);
  // Writes the totals, closes and renames the file into place.
  absl::Status Finish();
  int num_demos() const { return num_demos_; }

 private:
  DemoWriter() = default;
  std::string path_, tmp_path_;
  int64_t file_ = -1, data_ = -1;  // hid_t, kept out of this header
  int obs_dim_ = 0, action_dim_ = 0;
  int num_demos_ = 0;
  int64_t total_ = 0;
  bool finished_ = false;
  std::map<std::string, std::string> attrs_;
  std::vector<uint32_t> demo_crcs_;
};

// Reads and validates a whole dataset: missing groups or datasets, wrong
// ranks or shapes, lengths that disagree, non-finite or out-of-bound values
// and an empty file all give INVALID_ARGUMENT (or NOT_FOUND), a checksum
// mismatch DATA_LOSS, naming the file and demo.
// The file is parsed in a child process: libhdf5 can crash on a hostile
// file, and that crash becomes DATA_LOSS here.
absl::StatusOr<DemoSet> ReadDemos(const std::string& path);

// The same, in this process (for the fuzz target and the child).
absl::StatusOr<DemoSet> ReadDemosInProcess(const std::string& path);

}  // namespace dehp

#endif  // DEHP_COMMON_DATASET_DEMO_FILE_H_

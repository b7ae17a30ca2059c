// Demonstration datasets in robomimic's HDF5 layout:
//
//   /data                   attrs: total, num_demos, demos_crc32c, obs_keys ("a,b,...": the
//                           order of obs/<key> in a flat observation), + the caller's string
//                           and numeric attrs (dehp collect: task, env_args as JSON with
//                           env_name, type and env_kwargs, task_config as text, seed, ...)
//   /data/demo_<i>/obs/<key>       float32 (T, size of key)
//   /data/demo_<i>/next_obs/<key>  float32 (T, size of key): obs[t + 1], and at t = T - 1
//                                  the observation after the last action
//   /data/demo_<i>/actions         float32 (T, action_dim), normalised to [-1, 1]
//   /data/demo_<i>/rewards         float32 (T)
//   /data/demo_<i>/dones           uint8 (T)
//   /data/demo_<i>/states          float64 (T, state_dim): the MuJoCo state obs[t] was read
//                                  from (actor/mujoco_util.h SimState), for replay
//   /data/demo_<i>              attrs: num_samples, seed, success, crc32c
//   /mask/train, /mask/valid    demo names (fixed-length strings): every 10th demo
//                               (demo_9, demo_19, ...) is a validation demo
//
// crc32c is a CRC32C of a demo's shape, seed, success and arrays; a reader
// refuses a file whose checksums do not match, and values outside their
// bounds (actions beyond [-1, 1], observations or rewards beyond 1e6, states
// not finite) whether the file has checksums or not (robomimic's own files
// do not).
//
// The reader also takes the older layout of this project (obs one (T,
// obs_dim) dataset, no next_obs or states) and robomimic files from elsewhere
// (obs keys read in name order unless /data has obs_keys; every key must be
// a (T, n) array: image observations are refused).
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
  std::vector<float> obs;        // length x obs_dim
  std::vector<float> actions;    // length x action_dim
  std::vector<float> rewards;    // length
  std::vector<uint8_t> dones;    // length
  std::vector<float> final_obs;  // obs_dim: after the last action (empty: the file has none)
  std::vector<double> states;    // length x state_dim (empty: the file has none)
  uint64_t seed = 0;
  bool success = false;
};

// A named slice of the flat observation (robomimic's obs/<name>).
struct ObsKey {
  std::string name;
  int size = 0;
  bool operator==(const ObsKey& o) const { return name == o.name && size == o.size; }
};

// What all demos of a file share.
struct DemoLayout {
  int obs_dim = 0;
  int action_dim = 0;
  // In observation order, sizes summing to obs_dim. Empty when writing: one
  // key "state"; empty when read: a file of the older flat layout.
  std::vector<ObsKey> obs_keys;
  int state_dim = 0;                          // 0: no states
  std::map<std::string, std::string> attrs;   // string attributes of /data
  std::map<std::string, int64_t> int_attrs;   // integer attributes (not total, num_demos)
  std::map<std::string, double> float_attrs;  // floating-point attributes
};

struct DemoSet : DemoLayout {
  std::vector<Demo> demos;  // in demo_<i> order
  int64_t total_samples() const;
};

class DemoWriter {
 public:
  // Fails if path exists and overwrite is false (the message says how to
  // allow it), if the directory is not writable, or if the layout is
  // inconsistent (keys not summing to obs_dim, a reserved attribute name).
  static absl::StatusOr<std::unique_ptr<DemoWriter>> Create(const std::string& path,
                                                            const DemoLayout& layout,
                                                            bool overwrite);
  ~DemoWriter();  // without Finish(): removes the temporary file

  // Refuses arrays that disagree with the layout (final_obs is required;
  // states exactly when the layout has them) and out-of-range values.
  absl::Status Append(const Demo& demo);
  // Writes the totals and the train/valid masks, closes and renames the file
  // into place.
  absl::Status Finish();
  int num_demos() const { return num_demos_; }

 private:
  DemoWriter() = default;
  std::string path_, tmp_path_;
  int64_t file_ = -1, data_ = -1;  // hid_t, kept out of this header
  DemoLayout layout_;
  int num_demos_ = 0;
  int64_t total_ = 0;
  bool finished_ = false;
  std::vector<uint32_t> demo_crcs_;
};

// Reads and validates a whole dataset: missing groups or datasets, wrong
// ranks or shapes, lengths that disagree, next_obs that is not obs shifted,
// non-finite or out-of-bound values and an empty file all give
// INVALID_ARGUMENT (or NOT_FOUND), a checksum mismatch DATA_LOSS, naming the
// file and demo.
// The file is parsed in a child process: libhdf5 can crash on a hostile
// file, and that crash becomes DATA_LOSS here.
absl::StatusOr<DemoSet> ReadDemos(const std::string& path);

// The same, in this process (for the fuzz target and the child).
absl::StatusOr<DemoSet> ReadDemosInProcess(const std::string& path);

}  // namespace dehp

#endif  // DEHP_COMMON_DATASET_DEMO_FILE_H_

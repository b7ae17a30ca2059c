#include "tools/dehp/weights_dir.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/npy.h"
#include "common/text_config.h"
#include "dehp/v1/checkpoint.pb.h"

namespace dehp::cli {

absl::Status MakeDirs(const std::string& path) {
  std::string cur;
  for (absl::string_view part : absl::StrSplit(path, '/')) {
    cur += std::string(part);
    if (!cur.empty() && ::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) {
      return absl::InternalError(absl::StrCat("cannot create '", cur, "': ", std::strerror(errno)));
    }
    cur += "/";
  }
  return absl::OkStatus();
}

absl::Status WriteMatrixNpy(const std::string& path, const nn::MatrixF& m,
                            const std::vector<int64_t>& shape) {
  return WriteNpy(path, shape, m.data());
}

namespace {

std::string JsonList(const google::protobuf::RepeatedField<int32_t>& v) {
  return absl::StrCat("[", absl::StrJoin(v, ", "), "]");
}

absl::Status WriteVector(const std::string& path, const std::vector<float>& v) {
  return WriteNpy(path, {static_cast<int64_t>(v.size())}, v.data());
}

absl::StatusOr<std::vector<float>> ReadVector(const std::string& path) {
  absl::StatusOr<NpyArray> a = ReadNpy(path);
  if (!a.ok()) return a.status();
  if (a->shape.size() != 1) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' must be 1-D"));
  }
  return a->AsFloat();
}

}  // namespace

absl::Status WriteWeightsDir(const std::string& dir, const diffusion::DiffusionPolicy& policy,
                             int batch_hint) {
  for (const char* sub : {"", "/weights", "/norm"}) {
    absl::Status s = MakeDirs(dir + sub);
    if (!s.ok()) return s;
  }
  const v1::DiffusionMlpConfig& m = policy.model().config();
  const v1::SamplerConfig& sc = policy.sampler_config();
  v1::PolicySpec spec;
  *spec.mutable_model() = m;
  *spec.mutable_sampler() = sc;
  absl::Status s = WriteFileAtomic(dir + "/policy.textproto", ToTextConfig(spec));
  if (!s.ok()) return s;
  const ChunkShape shape = ChunkShapeOf(m);
  const std::string json = absl::StrCat(
      "{\n  \"obs_dim\": ", shape.obs_dim, ",\n  \"action_dim\": ", shape.action_dim,
      ",\n  \"horizon\": ", shape.horizon, ",\n  \"time_dim\": ", m.time_dim(),
      ",\n  \"mlp_dims\": ", JsonList(m.mlp_dims()), ",\n  \"cond_mlp_dims\": ",
      m.cond_mlp_dims_size() > 0 ? JsonList(m.cond_mlp_dims()) : std::string("null"),
      ",\n  \"use_layernorm\": ", m.use_layernorm() ? "true" : "false",
      ",\n  \"denoising_steps\": ", m.denoising_steps(), ",\n  \"ddim_steps\": ", sc.ddim_steps(),
      ",\n  \"eta\": ", sc.eta(), ",\n  \"denoised_clip\": ", sc.denoised_clip(),
      ",\n  \"randn_clip\": ", sc.randn_clip(),
      ",\n  \"batch\": ", batch_hint > 0 ? absl::StrCat(batch_hint) : std::string("null"), "\n}\n");
  s = WriteFileAtomic(dir + "/config.json", json);
  if (!s.ok()) return s;
  for (const nn::Parameter<float>* p : policy.model().parameters()) {
    s = WriteNpy(absl::StrCat(dir, "/weights/", p->name, ".npy"), p->shape, p->value.data());
    if (!s.ok()) return s;
  }
  const auto& on = policy.obs_normalizer();
  const auto& an = policy.action_normalizer();
  for (const auto& [name, v] :
       {std::pair<const char*, const std::vector<float>*>{"obs_min", &on.min()},
        {"obs_max", &on.max()},
        {"action_min", &an.min()},
        {"action_max", &an.max()}}) {
    s = WriteVector(absl::StrCat(dir, "/norm/", name, ".npy"), *v);
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> ReadWeightsDir(const std::string& dir) {
  v1::PolicySpec spec;
  absl::Status s = LoadTextConfig(dir + "/policy.textproto", &spec);
  if (!s.ok()) return s;
  v1::NormStats norm;
  for (const auto& [name, field] : {std::pair<const char*, google::protobuf::RepeatedField<float>*>{
                                        "obs_min", norm.mutable_obs_min()},
                                    {"obs_max", norm.mutable_obs_max()},
                                    {"action_min", norm.mutable_action_min()},
                                    {"action_max", norm.mutable_action_max()}}) {
    absl::StatusOr<std::vector<float>> v = ReadVector(absl::StrCat(dir, "/norm/", name, ".npy"));
    if (!v.ok()) return v.status();
    field->Add(v->begin(), v->end());
  }
  // Read the weights into a checkpoint message so that the same validation
  // (every key present, exact shapes, finite values) applies as for files.
  v1::PolicyCheckpoint ckpt;
  *ckpt.mutable_model() = spec.model();
  *ckpt.mutable_sampler() = spec.sampler();
  *ckpt.mutable_norm() = norm;
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> shape_source =
      diffusion::DiffusionPolicy::Create(spec.model(), spec.sampler(), norm);
  if (!shape_source.ok()) return shape_source.status();
  for (const nn::Parameter<float>* p : (*shape_source)->model().parameters()) {
    const std::string path = absl::StrCat(dir, "/weights/", p->name, ".npy");
    absl::StatusOr<NpyArray> a = ReadNpy(path);
    if (!a.ok()) return a.status();
    absl::StatusOr<std::vector<float>> data = a->AsFloat();
    if (!data.ok())
      return absl::InvalidArgumentError(absl::StrCat(path, ": ", data.status().message()));
    v1::Tensor* t = ckpt.add_weights();
    t->set_name(p->name);
    for (int64_t d : a->shape) t->add_shape(d);
    t->mutable_data()->Add(data->begin(), data->end());
  }
  return diffusion::PolicyFromCheckpoint(ckpt, absl::StrCat("weights directory '", dir, "'"));
}

}  // namespace dehp::cli

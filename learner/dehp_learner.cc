#include "learner/dehp_learner.h"

#include <map>

#include "absl/strings/str_cat.h"
#include "common/diffusion/policy_checkpoint.h"
#include "learner/step_discounted_gae.h"

namespace dehp {
namespace {

absl::Status ImportMoments(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const nn::ParameterList<float>& params, const std::string& what,
                           std::vector<nn::MatrixF>* out) {
  if (tensors.size() != static_cast<int>(params.size())) {
    return absl::DataLossError(absl::StrCat(what, ": optimiser state has ", tensors.size(),
                                            " tensors, expected ", params.size()));
  }
  out->resize(params.size());
  for (size_t i = 0; i < params.size(); ++i) {
    const v1::Tensor& t = tensors[static_cast<int>(i)];
    const nn::MatrixF& v = params[i]->value;
    if (t.name() != params[i]->name || t.data_size() != v.size()) {
      return absl::DataLossError(absl::StrCat(what, ": optimiser tensor '", t.name(),
                                              "' does not match '", params[i]->name, "'"));
    }
    (*out)[i] = Eigen::Map<const nn::MatrixF>(t.data().data(), v.rows(), v.cols());
  }
  return absl::OkStatus();
}

}  // namespace

LearnerSpec LearnerSpecFor(const ChunkShape& shape, const v1::TrainConfig& tc) {
  LearnerSpec ls;
  static_cast<ChunkShape&>(ls) = shape;
  ls.head = tc.head();
  ls.critic = tc.critic();
  ls.ppo = tc.ppo();
  ls.seed = tc.seed();
  return ls;
}

absl::StatusOr<std::unique_ptr<DehpLearner>> DehpLearner::Create(
    const LearnerSpec& spec, const diffusion::MinMaxNormalizer& obs_norm) {
  if (obs_norm.dim() != spec.obs_dim) {
    return absl::InvalidArgumentError("learner: obs normaliser width differs from obs_dim");
  }
  std::unique_ptr<DehpLearner> l(new DehpLearner(spec, obs_norm));
  auto head = ExecutionHorizonHead<float>::Create(spec, spec.head);
  if (!head.ok()) return head.status();
  auto critic = DistributionalCritic<float>::Create(spec.obs_dim, spec.critic);
  if (!critic.ok()) return critic.status();
  l->head_ = std::move(*head);
  l->critic_ = std::move(*critic);
  Rng init(spec.seed, 11);
  l->head_->Initialize(&init);
  l->critic_->Initialize(&init);
  auto updater = PpoUpdater::Create(l->head_.get(), l->critic_.get(), spec.ppo, spec.threads);
  if (!updater.ok()) return updater.status();
  l->updater_ = std::move(*updater);
  return l;
}

DehpLearner::DehpLearner(const LearnerSpec& spec, const diffusion::MinMaxNormalizer& obs_norm)
    : spec_(spec), obs_norm_(obs_norm), rng_(spec.seed, 12) {}

UpdateStats DehpLearner::Learn(const std::vector<ChunkTransition>& transitions) {
  const int n = static_cast<int>(transitions.size());
  const int od = spec_.obs_dim, cd = spec_.chunk_size();
  nn::MatrixF obs(n, od), next(n, od), chunk(n, cd);
  for (int k = 0; k < n; ++k) {
    const ChunkTransition& c = transitions[k];
    obs.row(k) = Eigen::Map<const Eigen::RowVectorXf>(c.obs.data(), od);
    next.row(k) = Eigen::Map<const Eigen::RowVectorXf>(c.next_obs.data(), od);
    chunk.row(k) = Eigen::Map<const Eigen::RowVectorXf>(c.chunk_n.data(), cd);
  }
  ChunkBatch batch;
  obs_norm_.Normalize(obs, &batch.critic_obs);
  nn::MatrixF next_n, logits;
  obs_norm_.Normalize(next, &next_n);
  critic_->Forward(batch.critic_obs, &logits, nullptr);
  const std::vector<double> v = critic_->Values(logits);
  critic_->Forward(next_n, &logits, nullptr);
  const std::vector<double> v_next = critic_->Values(logits);
  head_->MakeInput(batch.critic_obs, chunk, &batch.head_input);

  batch.horizons.resize(n);
  batch.logp_old.resize(n);
  batch.advantages.assign(n, 0.0);
  batch.returns.assign(n, 0.0);
  batch.values_old = v;
  // Per env, in order: cut segments at episode ends and at the env's last
  // chunk of the batch.
  std::map<int, std::vector<int>> by_env;
  for (int k = 0; k < n; ++k) by_env[transitions[k].env].push_back(k);
  const double gamma = updater_->config().gamma(), lambda = updater_->config().gae_lambda();
  for (const auto& [env, rows] : by_env) {
    size_t begin = 0;
    for (size_t j = 0; j < rows.size(); ++j) {
      const ChunkTransition& c = transitions[rows[j]];
      if (!c.episode_end() && j + 1 < rows.size()) continue;
      ChunkSegment seg;
      for (size_t q = begin; q <= j; ++q) {
        const ChunkTransition& t = transitions[rows[q]];
        seg.chunk_rewards.push_back(t.reward);
        seg.horizons.push_back(std::max(1, t.executed));
        seg.values.push_back(v[rows[q]]);
      }
      seg.terminated = c.terminated;
      seg.bootstrap_value = v_next[rows[j]];
      const GaeResult g = StepDiscountedGae(seg, gamma, lambda);
      for (size_t q = begin; q <= j; ++q) {
        batch.advantages[rows[q]] = g.advantages[q - begin];
        batch.returns[rows[q]] = g.returns[q - begin];
      }
      begin = j + 1;
    }
  }
  for (int k = 0; k < n; ++k) {
    batch.horizons[k] = transitions[k].h;
    batch.logp_old[k] = transitions[k].logp;
  }
  const UpdateStats st = updater_->Update(batch, static_cast<int>(iteration_), &rng_);
  ++iteration_;
  return st;
}

void DehpLearner::Save(v1::LearnerCheckpoint* c) const {
  *c->mutable_shape() = ToProto(spec_);
  *c->mutable_head_config() = spec_.head;
  *c->mutable_critic_config() = spec_.critic;
  *c->mutable_ppo() = updater_->config();
  diffusion::ExportTensors(head_->parameters(), c->mutable_head());
  diffusion::ExportTensors(critic_->parameters(), c->mutable_critic());
  diffusion::ExportMatrices(head_->parameters(), updater_->head_optimizer().first_moments(),
                            c->mutable_head_adam_m());
  diffusion::ExportMatrices(head_->parameters(), updater_->head_optimizer().second_moments(),
                            c->mutable_head_adam_v());
  c->set_head_adam_step(updater_->head_optimizer().step_count());
  diffusion::ExportMatrices(critic_->parameters(), updater_->critic_optimizer().first_moments(),
                            c->mutable_critic_adam_m());
  diffusion::ExportMatrices(critic_->parameters(), updater_->critic_optimizer().second_moments(),
                            c->mutable_critic_adam_v());
  c->set_critic_adam_step(updater_->critic_optimizer().step_count());
  c->set_iteration(iteration_);
  c->clear_learner_rng();
  for (uint64_t w : rng_.State()) c->add_learner_rng(w);
}

absl::Status DehpLearner::Restore(const v1::LearnerCheckpoint& c, const std::string& what) {
  absl::Status same = CheckSameChunkShape(ChunkShapeOf(c), absl::StrCat(what, ": the checkpoint"),
                                          spec_, "this run");
  if (!same.ok()) return absl::FailedPreconditionError(same.message());
  if (c.learner_rng_size() != 6) return absl::DataLossError(absl::StrCat(what, ": bad RNG state"));
  // Stage everything in scratch objects first: a bad file changes nothing.
  auto head = ExecutionHorizonHead<float>::Create(spec_, spec_.head);
  auto critic = DistributionalCritic<float>::Create(spec_.obs_dim, spec_.critic);
  if (!head.ok()) return head.status();
  if (!critic.ok()) return critic.status();
  absl::Status s = diffusion::ImportTensors(c.head(), (*head)->parameters(), what + " (head)");
  if (s.ok()) s = diffusion::ImportTensors(c.critic(), (*critic)->parameters(), what + " (critic)");
  std::vector<nn::MatrixF> hm, hv, cm, cv;
  if (s.ok()) s = ImportMoments(c.head_adam_m(), head_->parameters(), what, &hm);
  if (s.ok()) s = ImportMoments(c.head_adam_v(), head_->parameters(), what, &hv);
  if (s.ok()) s = ImportMoments(c.critic_adam_m(), critic_->parameters(), what, &cm);
  if (s.ok()) s = ImportMoments(c.critic_adam_v(), critic_->parameters(), what, &cv);
  if (!s.ok()) return s;
  for (size_t i = 0; i < head_->parameters().size(); ++i) {
    head_->parameters()[i]->value = (*head)->parameters()[i]->value;
  }
  for (size_t i = 0; i < critic_->parameters().size(); ++i) {
    critic_->parameters()[i]->value = (*critic)->parameters()[i]->value;
  }
  updater_->head_optimizer().first_moments() = hm;
  updater_->head_optimizer().second_moments() = hv;
  updater_->head_optimizer().set_step_count(c.head_adam_step());
  updater_->critic_optimizer().first_moments() = cm;
  updater_->critic_optimizer().second_moments() = cv;
  updater_->critic_optimizer().set_step_count(c.critic_adam_step());
  iteration_ = c.iteration();
  const auto& r = c.learner_rng();
  rng_.SetState({r[0], r[1], r[2], r[3], r[4], r[5]});
  return absl::OkStatus();
}

}  // namespace dehp

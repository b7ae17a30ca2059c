#include "common/dehp/transition_codec.h"

namespace dehp {

v1::ChunkTransitionProto EncodeTransition(const ChunkTransition& c) {
  v1::ChunkTransitionProto p;
  p.set_env_id(c.env);
  p.set_episode_id(c.episode);
  p.set_chunk_index(c.chunk_index);
  p.set_t_start(c.t_start);
  p.mutable_obs()->Add(c.obs.begin(), c.obs.end());
  p.mutable_chunk()->Add(c.chunk_n.begin(), c.chunk_n.end());
  p.set_h(c.h);
  p.set_executed(c.executed);
  p.set_logp_old(c.logp);
  p.set_reward_disc(c.reward);
  p.set_terminal(c.terminated);
  p.set_truncated(c.truncated);
  p.set_stages_done(c.stages_done);
  p.mutable_next_obs()->Add(c.next_obs.begin(), c.next_obs.end());
  p.set_policy_version(c.policy_version);
  return p;
}

ChunkTransition DecodeTransition(const v1::ChunkTransitionProto& p) {
  ChunkTransition c;
  c.env = p.env_id();
  c.episode = p.episode_id();
  c.chunk_index = p.chunk_index();
  c.t_start = p.t_start();
  c.obs.assign(p.obs().begin(), p.obs().end());
  c.chunk_n.assign(p.chunk().begin(), p.chunk().end());
  c.h = p.h();
  c.executed = p.executed();
  c.logp = p.logp_old();
  c.reward = p.reward_disc();
  c.terminated = p.terminal();
  c.truncated = p.truncated();
  c.stages_done = p.stages_done();
  c.next_obs.assign(p.next_obs().begin(), p.next_obs().end());
  c.policy_version = p.policy_version();
  return c;
}

}  // namespace dehp

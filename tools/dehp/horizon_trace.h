// What a trained head chose, for `dehp eval --head` (issue 13, item 5): the
// head's distribution pi_len(.|s, a) at every decision of one episode (the
// paper's heatmap) and, over all evaluation episodes, the mean chosen h per
// task phase and against the distance to the current target.
#ifndef DEHP_TOOLS_DEHP_HORIZON_TRACE_H_
#define DEHP_TOOLS_DEHP_HORIZON_TRACE_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "actor/rollout.h"
#include "actor/task.h"
#include "common/dehp/chunk_transition.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/policy.h"

namespace dehp::cli {

// Task phase of a decision from the privileged state in its observation.
// multi_insertion: the current peg is the first one not yet in its hole;
// approach (hand > 30 mm from it), grasp (hand at it, not holding it),
// transport (held, > 20 mm from its hole in xy), align (held, within 20 mm,
// bottom not yet 2 mm below the fixture top), insert (held, bottom in the
// hole). point_insert: approach (> 20 mm from the hole), align (within 20 mm,
// not in the hole), insert. Other tasks: "all" (HorizonTrace then groups the
// decisions by the stage the episode is working on instead).
struct DecisionContext {
  std::string phase;
  double target_distance = 0.0;  // m: current peg (point_insert: peg) to its hole, xy
  bool done = false;             // every stage already complete
};
DecisionContext ClassifyDecision(const std::string& task, const std::vector<float>& obs);

// The two-phase oracle of issue 13 item 4: h_near while the current target
// (ClassifyDecision's target_distance) is within radius of the current peg's
// hole, h_far elsewhere; it reads the privileged state in the observation,
// which a deployable head does not get. What a horizon alone can give on a
// frozen policy.
class OracleHorizon : public actor::HorizonPolicy {
 public:
  OracleHorizon(const std::string& task, const diffusion::DiffusionPolicy* policy, int h_near,
                int h_far, double radius_m)
      : task_(task), policy_(policy), h_near_(h_near), h_far_(h_far), radius_(radius_m) {}
  void Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n, const std::vector<Rng*>& rngs,
              std::vector<int>* h, std::vector<double>* logp) override;

 private:
  std::string task_;
  const diffusion::DiffusionPolicy* policy_;
  int h_near_, h_far_;
  double radius_;
  nn::MatrixF raw_;
};

class HorizonTrace {
 public:
  // head and policy are borrowed; task names the observation layout.
  HorizonTrace(const actor::TaskSpec& spec, const ExecutionHorizonHead<float>* head,
               const diffusion::DiffusionPolicy* policy);

  // Every decision of the evaluation, in each env's order; the trace keeps seed
  // 0's first episode on env 0, the aggregates take all.
  void Observe(int seed_index, const ChunkTransition& c);

  // {"horizon": H, "decisions": [{"t", "executed", "h", "stages_done",
  // "probs": [H]}]} of the traced episode.
  std::string TraceJson() const;
  // {"phases": [{"phase", "decisions", "mean_h"}], "distance_bins_mm": [...],
  // "h_vs_target_distance": [{"from_mm", "to_mm", "decisions", "mean_h"}]}.
  std::string AggregateJson() const;
  // The aggregates as a text table.
  std::string Table() const;

 private:
  struct Decision {
    int t, executed, h, stages_done;
    std::vector<float> probs;
  };
  const actor::TaskSpec& spec_;
  const ExecutionHorizonHead<float>* head_;
  const diffusion::DiffusionPolicy* policy_;
  int64_t trace_episode_ = -1;
  std::vector<Decision> trace_;
  // Tasks without a phase classifier (bimanual_insertion, leg_assembly): phase k
  // is "stageK", the stage the episode works on at the decision, i.e. the stages
  // done at the end of its env's previous chunk in the same episode; and no
  // distance table, which has no meaning there.
  bool by_stage_ = false;
  std::map<std::pair<int, int>, std::pair<int64_t, int>>
      last_stages_;  // (seed, env) -> (episode, done)
  std::vector<std::string> phase_names_;
  std::vector<double> phase_sum_, phase_count_;
  std::vector<double> bin_edges_mm_ = {0, 5, 10, 20, 50, 100, 1e9};
  std::vector<double> bin_sum_, bin_count_;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_HORIZON_TRACE_H_

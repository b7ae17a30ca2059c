// The stage oracle: a diagnostic horizon strategy, not a baseline and not
// deployable. It executes a fixed h for each stage of the task, read from
// the env's stage progress (StrategyInput::stages_done, privileged), and
// replans as soon as that progress changes, so that no chunk begun in one
// stage runs on into the next. On a frozen policy it measures what a horizon
// chosen by the stage alone can give: the part of a learned head's headroom
// over the best fixed h that needs no state within a stage. (A fixed h is
// the oracle with one h for every stage, so its best schedule is at least the
// best fixed h; a tuned grid of schedules shows how much above.)
#ifndef DEHP_ACTOR_STAGE_ORACLE_H_
#define DEHP_ACTOR_STAGE_ORACLE_H_

#include <string>
#include <vector>

#include "actor/horizon_strategy.h"

namespace dehp::actor {

class StageOracle : public HorizonStrategy {
 public:
  // h_by_stage[k] is the h of every chunk begun while k stages are done;
  // each is clamped to 1..horizon, and a k past the list takes its last
  // entry. The list must not be empty.
  StageOracle(std::vector<int> h_by_stage, int horizon, int action_dim);
  std::string name() const override { return "stage_oracle"; }
  // Replans once env's stage progress differs from its chunk's.
  bool Replan(int env, int queued, int stages_done) const override;
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;
  // The rule: the h of a chunk begun with `stages_done` stages done.
  int HFor(int stages_done) const;

 private:
  std::vector<int> h_;
  int A_;
  std::vector<int> chunk_stage_;  // per env: the stages done when its chunk began
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_STAGE_ORACLE_H_

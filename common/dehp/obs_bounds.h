// The raw observations that count as physically possible for a task, from the
// base policy's normaliser (the demonstrations' range): that range widened by
// kSaneObsMargin times its width plus kSaneObsSlack on each side. Raw units (m,
// rad, m/s): the demonstrations can span a sliver of what a rollout reaches (a
// quaternion component that is -0.99 in every demo is +0.4 after a sign flip, a
// tumbling peg spins fast), so only the absurd falls outside. The learner
// refuses transitions outside it (learner/service/transition_validator.h), and
// an actor's envs end an episode that reaches it, as a MuJoCo warning does
// (actor/env.h): one rule on both sides, so an actor never sends what its
// learner refuses.
#ifndef DEHP_COMMON_DEHP_OBS_BOUNDS_H_
#define DEHP_COMMON_DEHP_OBS_BOUNDS_H_

#include <vector>

namespace dehp {

inline constexpr double kSaneObsMargin = 10.0;
inline constexpr double kSaneObsSlack = 100.0;

struct ObsBounds {
  std::vector<float> lo, hi;
};

// min and max: one entry per dimension (min[i] <= max[i]).
ObsBounds SaneObsBounds(const std::vector<float>& min, const std::vector<float>& max,
                        double margin = kSaneObsMargin);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_OBS_BOUNDS_H_

// point_insert: a 3-DoF Cartesian carrier (three slide joints, stiff lateral
// and compliant vertical position servos, gravity compensated) holds a square
// peg above a plate with one square hole. Hole position is random per episode
// (a mocap body); with `obstacle` a tall post stands halfway between the start
// and the hole and must be passed on the left or the right.
//
// action (3): target displacement per control step in [-1, 1] x max_step.
// obs (13): peg-bottom position (3), velocity (3), servo target minus
//           position (3), hole centre xy (2), post xy (2; zeros without one).
// One stage: the peg bottom is 15 mm deep in the 20 mm hole. H = 8, 200 steps.
// The expert hovers 20 mm above the hole, aligns to 0.4 mm and descends at half
// speed, so the precision phase spans about ten control steps.
#ifndef DEHP_ACTOR_TASKS_POINT_INSERT_H_
#define DEHP_ACTOR_TASKS_POINT_INSERT_H_

#include <memory>

#include "absl/status/statusor.h"
#include "actor/task.h"

namespace dehp::actor {

absl::StatusOr<std::unique_ptr<Task>> MakePointInsert(const v1::TaskConfig& config);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_POINT_INSERT_H_

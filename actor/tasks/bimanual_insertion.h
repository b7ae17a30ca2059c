// bimanual_insertion: two 7-DoF capsule arms (actor/tasks/capsule_arm.h, the
// arm of multi_insertion) face each other across a table. One picks up a
// syringe, the other a needle; they meet in mid-air and the needle's tip goes
// into the syringe's bore.
//
// Layout (metres, table surface z = 0): the syringe arm's pedestal at
// (0, 0) facing +x, the needle arm's at (1.1, 0) facing -x. Both objects lie
// on the table along x: the syringe at (0.40, 0.12) with its mouth toward +x,
// the needle at (0.70, -0.12) with its tip toward -x; each start position is
// jittered within ±randomization_mm and its yaw within ±object_yaw_deg.
// The arms' links, hands and fingers collide with the table, both objects and
// the other arm, never with their own arm.
//
// Syringe (52 g): a 60 x 24 x 24 mm grip box (the fingers hold it across its
// y faces) and, in front of it, a 35 mm barrel with an octagonal bore whose
// inscribed radius is opening_radius_mm (3): eight boxes around the bore,
// outer width 24 mm; a 45° chamfer of chamfer_mm (1.5) at the mouth, built
// as in multi_insertion's fixtures (wider boxes plus bars turned 45°). The
// bore ends at the grip box. Primitive geoms only.
// Needle (43 g): a 60 x 24 x 24 mm handle box and, on its axis, a capsule of
// radius tip_radius_mm (2) with a 40 mm straight part: the shaft and its
// rounded tip. Contacts are stiff (solref 4 ms, solimp 0.99) as in
// multi_insertion, so a tip 1 mm wider than the bore stops on the chamfer.
//
// action (14): per arm (syringe arm first, then needle arm) 7 components as
//             in multi_insertion: Δposition (3) × max_step_mm (10) and
//             Δrotation as a world-frame axis-angle (3) × max_rotation_deg
//             (6), applied to the arm's controller target (kept within 2 cm
//             and 0.3 rad of the hand), and gripper (1): -1 open … +1 closed.
// obs (64):   [0, 22)  syringe arm, [22, 44) needle arm, each: grasp site
//                      position (3), rotation 6D (6), linear (3) and angular
//                      (3) velocity, finger opening (1), target minus current
//                      position (3), target rotation error (3)
//             [44, 51) syringe: grip box centre (3), quaternion (4, w >= 0)
//             [51, 58) needle: handle centre (3), quaternion (4, w >= 0)
//             [58, 61) syringe mouth centre (on the bore axis), m
//             [61, 64) needle tip (the capsule's far end), m
// Both objects' local +x is their axis: the syringe's bore points along +x
// (mouth at x = +65 mm), the needle's tip along -x (at x = -72 mm for 2 mm).
//
// Stages (latched, in order; Env gives reward 1 and terminates after all 3):
//   1 grasped: each object is at least 50 mm up (its centre) and touches
//     both fingers of its arm.
//   2 aligned: the needle tip is within align_tolerance_mm (3) of the bore
//     axis, at most 20 mm in front of the mouth (and not past the bore's
//     end), with the needle's axis within 10° of the bore's.
//   3 inserted: the tip is at least insert_depth_mm (10) inside the mouth and
//     within opening_radius_mm of the axis.
// H = 16; 300 control steps at 25 Hz (20 physics steps of 2 ms each). With
// sparse constraint Jacobians a control step costs about 1.2-2 ms of CPU on
// the 2-core build machine (1.5-2x multi_insertion measured side by side).
//
// Expert: one state machine per arm, steering each controller target through
// normalised actions. Each arm approaches its object (random travel height),
// descends (random grasp height), closes, lifts (back to the approach if the
// fingers missed). The syringe arm carries the mouth to a random meeting
// point, turning the bore's axis onto +x (or, with meet_yaw_deg and
// meet_pitch_deg, onto an axis drawn within those ranges: at 30° / 20° the
// expert still succeeds in 200 of 200 episodes at action noise 0.1), and
// holds it. The needle arm carries
// the tip to a staging point 50 mm in front, then aligns it on the bore's
// axis at a random standoff (integrating the lateral error, turning the
// needle parallel to the bore), pushes it in with a small lead and backs out
// to align again if it jams.
#ifndef DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_H_
#define DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_H_

#include <memory>

#include "absl/status/statusor.h"
#include "actor/task.h"

namespace dehp::actor {

// Validates config.bimanual_insertion() (INVALID_ARGUMENT naming the field)
// and compiles the model.
absl::StatusOr<std::unique_ptr<Task>> MakeBimanualInsertion(const v1::TaskConfig& config);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_H_

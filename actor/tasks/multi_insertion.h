// multi_insertion: a 7-DoF capsule arm with a parallel-jaw gripper inserts
// three square pegs into three square holes, tightest first.
//
// Arm: joint axes z-y-z-y-z-y-z (yaw, shoulder pitch, upper-arm roll, elbow,
// forearm roll, wrist pitch, flange roll), shoulder 0.35 m above the table,
// 0.4 m upper arm, 0.4 m forearm, hand pointing down in its home posture. Two
// slide-joint fingers (box pads, friction 1.5) hold a peg by friction only.
// Torques come from an operational-space controller run at the physics rate
// (2 ms): F = Λ (Kp e - Kd v) with Λ = (J M⁻¹ Jᵀ + εI)⁻¹, τ = Jᵀ F + null-space
// posture torque + qfrc_bias. The pegs are separate kinematic trees, so M is
// block diagonal and mj_solveM on the full model gives the arm's M⁻¹ Jᵀ.
//
// Pegs: 20 x 20 x 70 mm free boxes (50 g) standing in a row, each jittered
// within ±randomization_mm and rotated by up to ±peg_yaw_deg about z. Holes:
// 25 mm deep square holes in 70 mm fixtures (mocap bodies, jittered the same
// way, axis-aligned; with shared_jitter one draw moves all pegs and one all
// holes); widths = 20 mm + clearance (2, 4, 6 mm by default, times
// clearance_scale), with a 45° chamfer_mm (1.5) chamfer at the mouth. The
// table is the hole bottom. Contacts are stiff (solref 4 ms, solimp 0.99), so
// a peg 1 mm wider than its hole stops on the chamfer, 24 mm above the bottom.
//
// action (7): Δposition (3) × max_step_mm (10), Δrotation as a world-frame
//             axis-angle (3) × max_rotation_deg (6), applied to the
//             controller's target pose, which is then kept within 2 cm and
//             0.3 rad of the hand (this bounds the force of a blocked hand to
//             about 40 N); gripper (1): -1 open … +1 closed (finger servo
//             target, linear in between). All in [-1, 1].
// obs (49):   [0, 3)   end-effector (grasp site) position, m
//             [3, 9)   its rotation as the first two columns of R (6D)
//             [9, 12)  its linear velocity, m/s
//             [12, 15) its angular velocity, rad/s (world frame)
//             [15]     finger opening (sum of both finger joints), m
//             [16, 19) target position minus current position, m
//             [19, 22) target rotation error (world axis-angle), rad
//             [22, 43) for each peg 1..3: position (3) + quaternion (4, w >= 0)
//             [43, 49) for each hole 1..3: centre xy (2)
//             with relative_features (obs 64):
//             [49, 58) for each peg: its position minus [0, 3), each axis
//                      clipped to ±50 mm
//             [58, 64) for each hole: its centre minus its peg's bottom
//                      centre, xy, clipped to ±20 mm
// Stages: stage k is done once stage k-1 is done and peg k's bottom centre is
// within hole k's footprint and at least 15 mm below the fixture top. Stages
// are latched. H = 16, 640 steps at 25 Hz (20 physics steps per control step).
//
// Expert: a state machine per peg, steering the controller target through
// normalised actions: approach above the peg (random travel height), descend
// (random grasp height), close, lift (back to the approach if the fingers
// missed), carry the peg's bottom over its hole while turning the hand so the
// peg stands upright and square to the hole, align at a random hover height,
// press in with a small push, open, retreat. It reads the same object poses
// the observation carries, and backs out to align again when a peg jams or
// tips in the fingers.
#ifndef DEHP_ACTOR_TASKS_MULTI_INSERTION_H_
#define DEHP_ACTOR_TASKS_MULTI_INSERTION_H_

#include <memory>

#include "absl/status/statusor.h"
#include "actor/task.h"

namespace dehp::actor {

// Validates config.multi_insertion() (INVALID_ARGUMENT naming the field) and
// compiles the model.
absl::StatusOr<std::unique_ptr<Task>> MakeMultiInsertion(const v1::TaskConfig& config);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_MULTI_INSERTION_H_

// leg_assembly: one 7-DoF capsule arm (actor/tasks/capsule_arm.h) assembles
// a table leg in the spirit of FurnitureBench's one_leg: it picks the leg up,
// inserts it through the bore of an upside-down tabletop into a keyed
// threaded insert, and screws it in by turning it, regrasping every quarter
// turn, as a parallel gripper has to.
//
// Layout (metres, table surface z = 0): the arm's pedestal at the origin
// facing +x. The leg, a 24 x 24 x 100 mm square bar (60 g), stands upright at
// (0.40, 0.16); the tabletop, a 140 x 140 x 40 mm block, lies at
// (0.55, -0.10). Each position is jittered within ±randomization_mm, the leg's
// yaw within ±leg_yaw_deg and the tabletop's within ±table_yaw_deg. The
// tabletop is a mocap body (static, placed per episode).
//
// Tabletop: an octagonal bore of apothem 19.5 mm through its 40 mm height
// (the leg's corners clear it by 2.5 mm, its faces by 7.5 mm). At the bore's
// bottom sits the threaded insert, a body with two joints, a hinge about -z
// (positive = clockwise from above, the direction that screws the leg in) and
// a slide along z, coupled by an equality constraint
//     slide = -thread_pitch / (2 pi) * angle,
// so the insert descends thread_pitch_mm per turn. The hinge has Coulomb
// friction thread_friction_nm (and the thread does not back-drive: a pushed
// leg does not turn it while thread_friction_nm exceeds F · pitch / 2π for a
// push F: 0.025 N m per 40 N at 4 mm). The insert's top is a square recess
// 15 mm deep and key_clearance_mm wider than the leg, with a 45° chamfer of
// chamfer_mm at its mouth: a leg enters it only square to it (within about 5°
// at 2 mm), and once in, turning the leg turns the insert. The recess's floor
// starts 14 mm above the table (its 4 mm plate 10 mm above, so turns ×
// thread_pitch_mm may be at most 10 mm), its mouth 29 mm (11 mm below the
// tabletop's top).
//
// action (10): Δposition (3) × max_step_mm (10); a rotation in the 6-D
//             representation (6): the first two columns of the per-step
//             rotation matrix minus the identity's, divided by
//             max_rotation_deg (6°) in radians, turned into a rotation by
//             Gram-Schmidt and applied to the controller's target (zero is no
//             rotation; the world-frame axis-angle of the result, in units of
//             max_rotation_deg, is clipped to ±1 per axis); gripper (1):
//             -1 open … +1 closed.
// obs (43):   [0, 22)  the arm: grasp site position (3), rotation 6D (6),
//                      linear (3) and angular (3) velocity, finger opening (1),
//                      target minus current position (3), target rotation
//                      error (3)
//             [22, 29) leg: centre (3), quaternion (4, w >= 0)
//             [29, 36) tabletop: top centre (3), quaternion (4, w >= 0)
//             [36, 43) insert: recess floor centre (3), quaternion (4, w >= 0);
//                      its height tells how far it has turned.
//
// Stages (latched, in order; Env gives reward 1 and terminates after all 3):
//   1 grasped: the leg's centre at least 30 mm above its resting height,
//     touching both fingers.
//   2 inserted: the leg's bottom centre at most 10 mm above the recess floor
//     (5 mm inside the mouth), within 3 mm of the insert's axis, the leg's
//     axis within 8° of vertical.
//   3 screwed: the insert has turned `turns` turns (2) with the leg still
//     inserted.
// H = 32; 1100 control steps at 25 Hz (20 physics steps of 2 ms each).
//
// Expert: approach over the leg (random travel height), descend (random grasp
// height), close, lift (back to the approach if the fingers missed); carry
// the leg's bottom over the bore, turning it upright and square to the key;
// align above the bore (integrating the lateral error), push it in (back out
// and align again if it jams); then screw: turn the hand a quarter turn
// clockwise, open, turn back, close, and again, pushing lightly down, until
// the insert has turned `turns` turns; release and retreat.
#ifndef DEHP_ACTOR_TASKS_LEG_ASSEMBLY_H_
#define DEHP_ACTOR_TASKS_LEG_ASSEMBLY_H_

#include <memory>

#include "absl/status/statusor.h"
#include "actor/task.h"

namespace dehp::actor {

// Validates config.leg_assembly() (INVALID_ARGUMENT naming the field) and
// compiles the model.
absl::StatusOr<std::unique_ptr<Task>> MakeLegAssembly(const v1::TaskConfig& config);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_LEG_ASSEMBLY_H_

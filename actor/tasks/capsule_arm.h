// The 7-DoF capsule arm with a parallel-jaw gripper, shared by
// multi_insertion, bimanual_insertion and leg_assembly: its MJCF and its
// operational-space controller (CapsuleArmController; ApplyTorques lives in
// capsule_arm_osc.h, inline, so that multi_insertion's published numbers keep
// their last bit).
//
// Arm: joint axes z-y-z-y-z-y-z (yaw, shoulder pitch, upper-arm roll, elbow,
// forearm roll, wrist pitch, flange roll), shoulder 0.35 m above the table,
// 0.4 m upper arm, 0.4 m forearm, hand pointing down in its home posture
// (grasp site about 0.465 m in front of the pedestal, 0.2 m up). Two slide
// fingers (box pads, friction 1.5, condim 4) close along the hand's y axis
// and hold objects by friction only; each finger's inner face travels 0-30 mm
// from the centre.
//
// Controller (run at the physics rate, 2 ms): F = Λ (Kp e - Kd v) with
// Λ = (J M⁻¹ Jᵀ + εI)⁻¹, τ = Jᵀ F + null-space posture torque + qfrc_bias.
// Every arm is its own kinematic tree, so M is block diagonal and mj_solveM on
// the full model gives this arm's M⁻¹ Jᵀ. Λ is about 4-5 kg in translation,
// so the stiffness is about 2000 N/m; the target is kept within 2 cm and 0.3
// rad of the hand, which bounds the force of a blocked hand to about 40 N.
#ifndef DEHP_ACTOR_TASKS_CAPSULE_ARM_H_
#define DEHP_ACTOR_TASKS_CAPSULE_ARM_H_

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "mujoco/mujoco.h"

namespace dehp::actor {

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;

inline constexpr int kCapsuleArmJoints = 7;
// Arm joints plus the two fingers: the dofs of one arm's kinematic tree.
inline constexpr int kCapsuleArmDofs = kCapsuleArmJoints + 2;
// Actions per arm: Δposition (3), Δrotation (3), gripper (1).
inline constexpr int kCapsuleArmActionDim = 7;
// Observations per arm, see CapsuleArmController::Observe.
inline constexpr int kCapsuleArmObsDim = 22;
// The names and sizes of those observations (robomimic style, e.g.
// robot0_eef_pos), appended to *keys.
void AppendCapsuleArmObsKeys(const std::string& robot,
                             std::vector<std::pair<std::string, int>>* keys);
// Finger servo target for gripper = -1 (each finger's inner face from the
// centre, m).
inline constexpr double kCapsuleArmFingerOpen = 0.025;

struct CapsuleArmSpec {
  // Prefix of every name: <prefix>j1..j7, <prefix>hand, <prefix>grip (site),
  // <prefix>finger_l, <prefix>finger_r (bodies and joints).
  std::string prefix;
  double base_x = 0.0, base_y = 0.0;  // pedestal centre on the table, m
  double base_yaw = 0.0;              // rad about world z; 0 faces +x
  // Collision bits of links, hand and fingers (the pedestal and first link
  // collide with nothing).
  int contype = 4, conaffinity = 1;
  // False: the pedestal and the first link go straight into the enclosing
  // body, without a <prefix>base body (base_x, base_y and base_yaw must then
  // be 0). multi_insertion's model has always been built this way; an extra
  // static body would renumber its bodies and change its contact order, and
  // so its numbers at the last bit (tests/actor/golden_trace_test.cc).
  bool base_body = true;
};

// Appends the arm's bodies (inside <worldbody>) and its 7 torque motors and 2
// finger servos (inside <actuator>). An arm's actuators are contiguous, in
// this order.
void AppendCapsuleArmBodies(const CapsuleArmSpec& spec, std::string* xml);
void AppendCapsuleArmActuators(const CapsuleArmSpec& spec, std::string* xml);

// Where one arm lives in a compiled model. The arm's joints are hinges and
// slides, so its qpos and dof addresses coincide: dof .. dof + 8.
struct CapsuleArmIds {
  int site = -1;
  int dof = -1;   // first of its kCapsuleArmDofs dofs
  int ctrl = -1;  // first of its 9 actuators
};
// Aborts if the model lacks the arm (a programming error).
CapsuleArmIds FindCapsuleArm(const mjModel* m, const std::string& prefix);

struct CapsuleArmLimits {
  double max_step = 0.01;         // m per control step at |action| = 1
  double max_rot = 0.1;           // rad per control step at |action| = 1
  Vec3 target_lo{}, target_hi{};  // world box the target stays in, m
};

// End-effector (grasp site) state, refreshed after every control step.
struct EeState {
  Vec3 pos{};
  double mat[9] = {0};
  Quat quat{};
  Vec3 linvel{}, angvel{};
};

// One arm's controller state in one environment: the target pose and
// scratch. Not thread-safe; one per arm per TaskEnv.
class CapsuleArmController {
 public:
  CapsuleArmController(const mjModel* m, const CapsuleArmIds& ids, const CapsuleArmLimits& limits);

  // Puts the arm near its home posture (joint jitter ±0.05 rad drawn from
  // uniform u[0..7)), fingers open. Call mj_forward, then Hold.
  void SetHomePosture(const double* u, mjData* d) const;
  // Makes the current hand pose the target (after mj_forward).
  void Hold(const mjData* d);
  // Applies a normalised action (kCapsuleArmActionDim components) to the
  // target pose and sets the finger servos.
  void Command(const float* action, mjData* d);
  // Sets the torques for the current state; call between mj_step1 and
  // mj_step2. Defined in capsule_arm_osc.h (include it to call this).
  [[gnu::always_inline]] inline void ApplyTorques(mjData* d);
  // Reads the hand state; call after the positions are current.
  void Refresh(const mjData* d);

  // obs (kCapsuleArmObsDim floats):
  //   [0, 3)   grasp site position, m
  //   [3, 9)   its rotation as the first two columns of R (6D)
  //   [9, 12)  its linear velocity, m/s
  //   [12, 15) its angular velocity, rad/s (world frame)
  //   [15]     finger opening (sum of both finger joints), m
  //   [16, 19) target position minus current position, m
  //   [19, 22) target rotation error (world axis-angle), rad
  void Observe(const mjData* d, float* obs) const;

  const EeState& ee() const { return ee_; }
  const Vec3& target_pos() const { return target_pos_; }
  const Quat& target_quat() const { return target_quat_; }
  const CapsuleArmLimits& limits() const { return limits_; }
  const CapsuleArmIds& ids() const { return ids_; }
  double FingerOpening(const mjData* d) const;

 private:
  const mjModel* m_;
  CapsuleArmIds ids_;
  CapsuleArmLimits limits_;
  EeState ee_;
  Vec3 target_pos_{};
  Quat target_quat_{};
  // Scratch, row-major 6 x nv each.
  std::vector<mjtNum> jac_, jminv_;
};

// The hand pointing straight down with yaw psi: Rz(psi) * Ry(pi).
Quat DownQuat(double psi);
// World-frame axis-angle taking orientation `from` to `to`.
Vec3 RotationError(const Quat& to, const Quat& from);
// The hand orientation that turns a rigidly held object's axis (world) onto
// goal (unit) by the smallest rotation, then rolls the hand about goal so that
// it points as nearly straight down as it can.
Quat AxisAligningHandQuat(const Vec3& axis, const Vec3& goal, const Quat& hand);
// The hand orientation that would turn a rigidly held square bar (orientation
// obj_quat, its local z its axis) upright, with its faces at yaw face_yaw
// (modulo 90°), given the hand's orientation: tilt the axis onto world z,
// then yaw.
Quat UprightingHandQuat(const Quat& obj_quat, const Quat& hand_quat, double face_yaw);
// Wraps an angle to [-pi/4, pi/4]: a square looks the same every 90°.
double WrapQuarter(double a);
// Angle between two directions, rad in [0, pi].
double AngleBetween(const Vec3& a, const Vec3& b);
// Converts a goal for the target (position step, orientation) into a
// normalised action for `arm`: action[0..7).
void ArmAction(const CapsuleArmController& arm, const Vec3& step, const Quat& want, double grip,
               float* action);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_CAPSULE_ARM_H_

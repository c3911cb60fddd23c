// Kinematics of a serial arm with N joints described by a Denavit-Hartenberg table: forward
// kinematics, the geometric Jacobian, damped-least-squares inverse kinematics for camera poses
// and the joint limits every command must respect.
//
// Inputs: joint positions in radians (metres for prismatic joints), ordered as the table.
// Outputs: T_base_tool, the tool frame (for armeye: the end-effector camera, i.e. the flange
// times the hand-eye transform) in the arm's base frame (z up), metres.
//
// A 5-joint arm cannot reach every 6-D camera pose. The inverse kinematics first tries the full
// pose; when that does not converge it solves for position first and spends the remaining
// freedom (the null space of the position Jacobian) on orientation (task priority, Chiaverini
// 1997). The result says which of the two it achieved.
//
// Everything here is pure computation and thread-safe for concurrent const use.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace armeye {

/// Limits of one joint, at the joint (after the gear). Units: rad, rad/s, rad/s^2 (metres for
/// prismatic joints).
struct JointLimits {
  double min_position = -std::numeric_limits<double>::infinity();
  double max_position = std::numeric_limits<double>::infinity();
  double max_velocity = 1.0;
  double max_acceleration = 4.0;

  bool IsValid(std::string* error) const;
  bool Contains(double position) const {
    return position >= min_position && position <= max_position;
  }
};

/// One row of the DH table with its joint's name and limits.
struct DhJoint {
  std::string name;
  bool prismatic = false;
  double a_m = 0.0;               ///< link length
  double alpha_rad = 0.0;         ///< link twist
  double d_m = 0.0;               ///< link offset (added to q for prismatic joints)
  double theta_offset_rad = 0.0;  ///< added to q for revolute joints
  JointLimits limits;
};

enum class DhConvention {
  kStandard,  ///< T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)  (Denavit-Hartenberg 1955)
  kModified,  ///< T_i = Rx(alpha_i) Tx(a_i) Rz(theta_i) Tz(d_i)  (Craig), a/alpha of link i-1
};

/// Options of InverseKinematics. Validates itself.
struct IkOptions {
  int max_iterations = 200;
  double position_tolerance_m = 1e-5;
  double orientation_tolerance_rad = 1e-4;
  /// Orientation error is weighted by this length when position and orientation are solved
  /// together (metres per radian), so that both terms have comparable scale.
  double orientation_weight_m = 0.2;
  double initial_damping = 1e-2;  ///< Levenberg-Marquardt lambda (adapted per iteration)
  double max_step_rad = 0.2;      ///< largest joint change per iteration
  /// Allow the position-first fallback when the full pose is unreachable.
  bool allow_position_only = true;

  bool IsValid(std::string* error) const;
};

/// What InverseKinematics achieved.
struct IkResult {
  enum class Mode { kFullPose, kPositionFirst, kFailed };
  Mode mode = Mode::kFailed;
  std::vector<double> q;               ///< inside the joint limits, always set (best found)
  double position_error_m = 0.0;       ///< |p_target - p(q)|
  double orientation_error_rad = 0.0;  ///< angle of R_target R(q)^T
  int iterations = 0;

  bool ok() const { return mode != Mode::kFailed; }
};

const char* IkModeName(IkResult::Mode mode);

/// A serial chain: T_base_tool(q) = T_base_link0 * prod_i A_i(q_i) * T_flange_tool.
class KinematicChain {
 public:
  KinematicChain() = default;
  /// Throws std::invalid_argument with a sentence naming the joint when a row or limit is invalid.
  KinematicChain(std::vector<DhJoint> joints, DhConvention convention,
                 Eigen::Isometry3d T_base_link0 = Eigen::Isometry3d::Identity(),
                 Eigen::Isometry3d T_flange_tool = Eigen::Isometry3d::Identity());

  std::size_t size() const { return joints_.size(); }
  const std::vector<DhJoint>& joints() const { return joints_; }
  std::vector<std::string> names() const;
  DhConvention convention() const { return convention_; }
  const Eigen::Isometry3d& T_base_link0() const { return T_base_link0_; }
  const Eigen::Isometry3d& T_flange_tool() const { return T_flange_tool_; }
  /// The same chain with another tool (hand-eye) transform.
  KinematicChain WithTool(const Eigen::Isometry3d& T_flange_tool) const;

  /// Transform of joint i's DH link at position q_i.
  Eigen::Isometry3d LinkTransform(std::size_t i, double q) const;
  /// Flange (last DH frame) in the base frame. q.size() must equal size() (else
  /// std::invalid_argument).
  Eigen::Isometry3d ForwardFlange(const std::vector<double>& q) const;
  /// Tool (camera) in the base frame: ForwardFlange(q) * T_flange_tool.
  Eigen::Isometry3d Forward(const std::vector<double>& q) const;
  /// Geometric Jacobian of the tool frame in the base frame: rows 0-2 linear velocity (m/s),
  /// rows 3-5 angular velocity (rad/s), one column per joint.
  Eigen::MatrixXd Jacobian(const std::vector<double>& q) const;

  /// Damped-least-squares inverse kinematics of the tool pose, from `seed` (clamped into the
  /// limits). Never leaves the joint limits. Returns mode kFailed when neither the pose nor
  /// (if allowed) the position converged within the tolerances.
  IkResult InverseKinematics(const Eigen::Isometry3d& T_base_tool_target,
                             const std::vector<double>& seed, const IkOptions& options = {}) const;

  /// True when every q_i is inside its limits; else false with a sentence naming the joint.
  bool WithinLimits(const std::vector<double>& q, std::string* error) const;
  /// q with every entry clamped into its limits.
  std::vector<double> Clamp(std::vector<double> q) const;

 private:
  IkResult Solve(const Eigen::Isometry3d& target, std::vector<double> q, const IkOptions& o,
                 bool position_first) const;

  std::vector<DhJoint> joints_;
  DhConvention convention_ = DhConvention::kStandard;
  Eigen::Isometry3d T_base_link0_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_flange_tool_ = Eigen::Isometry3d::Identity();
};

/// Orientation error vector (axis * angle, base frame) that rotates R_current onto R_target.
Eigen::Vector3d RotationError(const Eigen::Matrix3d& R_target, const Eigen::Matrix3d& R_current);

}  // namespace armeye

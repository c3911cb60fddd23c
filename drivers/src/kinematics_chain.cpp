#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "armeye/drivers/kinematics.hpp"

namespace armeye {

namespace {

bool Fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

}  // namespace

bool JointLimits::IsValid(std::string* error) const {
  if (std::isnan(min_position) || std::isnan(max_position) || !(min_position < max_position))
    return Fail(error, "position limits must satisfy min < max");
  if (!(max_velocity > 0.0) || !std::isfinite(max_velocity))
    return Fail(error, "max velocity must be positive and finite");
  if (!(max_acceleration > 0.0) || !std::isfinite(max_acceleration))
    return Fail(error, "max acceleration must be positive and finite");
  return true;
}

bool IkOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) return Fail(error, "ik.max_iterations must be >= 1");
  if (!(position_tolerance_m > 0.0)) return Fail(error, "ik.position_tolerance_m must be > 0");
  if (!(orientation_tolerance_rad > 0.0))
    return Fail(error, "ik.orientation_tolerance_rad must be > 0");
  if (!(orientation_weight_m > 0.0)) return Fail(error, "ik.orientation_weight_m must be > 0");
  if (!(initial_damping > 0.0)) return Fail(error, "ik.initial_damping must be > 0");
  if (!(max_step_rad > 0.0)) return Fail(error, "ik.max_step_rad must be > 0");
  return true;
}

const char* IkModeName(IkResult::Mode mode) {
  switch (mode) {
    case IkResult::Mode::kFullPose:
      return "full pose";
    case IkResult::Mode::kPositionFirst:
      return "position first";
    case IkResult::Mode::kFailed:
      break;
  }
  return "failed";
}

Eigen::Vector3d RotationError(const Eigen::Matrix3d& R_target, const Eigen::Matrix3d& R_current) {
  const Eigen::AngleAxisd aa(R_target * R_current.transpose());
  return aa.axis() * aa.angle();
}

KinematicChain::KinematicChain(std::vector<DhJoint> joints, DhConvention convention,
                               Eigen::Isometry3d T_base_link0, Eigen::Isometry3d T_flange_tool)
    : joints_(std::move(joints)),
      convention_(convention),
      T_base_link0_(T_base_link0),
      T_flange_tool_(T_flange_tool) {
  if (joints_.empty()) throw std::invalid_argument("kinematics: the chain has no joints");
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const DhJoint& j = joints_[i];
    const std::string who = "kinematics: joint " + std::to_string(i) +
                            (j.name.empty() ? std::string() : " (" + j.name + ")");
    if (!std::isfinite(j.a_m) || !std::isfinite(j.alpha_rad) || !std::isfinite(j.d_m) ||
        !std::isfinite(j.theta_offset_rad))
      throw std::invalid_argument(who + ": DH parameters must be finite");
    std::string why;
    if (!j.limits.IsValid(&why)) throw std::invalid_argument(who + ": " + why);
  }
}

std::vector<std::string> KinematicChain::names() const {
  std::vector<std::string> n;
  for (const DhJoint& j : joints_) n.push_back(j.name);
  return n;
}

KinematicChain KinematicChain::WithTool(const Eigen::Isometry3d& T_flange_tool) const {
  KinematicChain c = *this;
  c.T_flange_tool_ = T_flange_tool;
  return c;
}

Eigen::Isometry3d KinematicChain::LinkTransform(std::size_t i, double q) const {
  const DhJoint& j = joints_.at(i);
  const double theta = j.theta_offset_rad + (j.prismatic ? 0.0 : q);
  const double d = j.d_m + (j.prismatic ? q : 0.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (convention_ == DhConvention::kStandard) {
    T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
    T.translate(Eigen::Vector3d(j.a_m, 0.0, d));
    T.rotate(Eigen::AngleAxisd(j.alpha_rad, Eigen::Vector3d::UnitX()));
  } else {
    T.rotate(Eigen::AngleAxisd(j.alpha_rad, Eigen::Vector3d::UnitX()));
    T.translate(Eigen::Vector3d(j.a_m, 0.0, 0.0));
    T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
    T.translate(Eigen::Vector3d(0.0, 0.0, d));
  }
  return T;
}

Eigen::Isometry3d KinematicChain::ForwardFlange(const std::vector<double>& q) const {
  if (q.size() != joints_.size())
    throw std::invalid_argument("kinematics: expected " + std::to_string(joints_.size()) +
                                " joint positions, got " + std::to_string(q.size()));
  Eigen::Isometry3d T = T_base_link0_;
  for (std::size_t i = 0; i < q.size(); ++i) T = T * LinkTransform(i, q[i]);
  return T;
}

Eigen::Isometry3d KinematicChain::Forward(const std::vector<double>& q) const {
  return ForwardFlange(q) * T_flange_tool_;
}

Eigen::MatrixXd KinematicChain::Jacobian(const std::vector<double>& q) const {
  if (q.size() != joints_.size())
    throw std::invalid_argument("kinematics: expected " + std::to_string(joints_.size()) +
                                " joint positions, got " + std::to_string(q.size()));
  // Joint i turns about the z axis of the frame just before its Rz(theta_i): frame i-1 in the
  // standard convention, frame i-1 * Rx(alpha_i) Tx(a_i) in the modified one.
  std::vector<Eigen::Vector3d> axis(q.size()), origin(q.size());
  Eigen::Isometry3d T = T_base_link0_;
  for (std::size_t i = 0; i < q.size(); ++i) {
    Eigen::Isometry3d pre = T;
    if (convention_ == DhConvention::kModified) {
      pre.rotate(Eigen::AngleAxisd(joints_[i].alpha_rad, Eigen::Vector3d::UnitX()));
      pre.translate(Eigen::Vector3d(joints_[i].a_m, 0.0, 0.0));
    }
    axis[i] = pre.linear().col(2);
    origin[i] = pre.translation();
    T = T * LinkTransform(i, q[i]);
  }
  const Eigen::Vector3d p_tool = (T * T_flange_tool_).translation();
  Eigen::MatrixXd J(6, static_cast<Eigen::Index>(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    if (joints_[i].prismatic) {
      J.block<3, 1>(0, c) = axis[i];
      J.block<3, 1>(3, c).setZero();
    } else {
      J.block<3, 1>(0, c) = axis[i].cross(p_tool - origin[i]);
      J.block<3, 1>(3, c) = axis[i];
    }
  }
  return J;
}

bool KinematicChain::WithinLimits(const std::vector<double>& q, std::string* error) const {
  if (q.size() != joints_.size())
    return Fail(error, "expected " + std::to_string(joints_.size()) + " joint positions, got " +
                           std::to_string(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i) {
    const JointLimits& l = joints_[i].limits;
    if (!std::isfinite(q[i]) || !l.Contains(q[i])) {
      std::ostringstream s;
      s << "joint " << joints_[i].name << ": position " << q[i] << " outside [" << l.min_position
        << ", " << l.max_position << "]";
      return Fail(error, s.str());
    }
  }
  return true;
}

std::vector<double> KinematicChain::Clamp(std::vector<double> q) const {
  for (std::size_t i = 0; i < q.size() && i < joints_.size(); ++i) {
    const JointLimits& l = joints_[i].limits;
    if (std::isnan(q[i])) q[i] = 0.0;
    q[i] = std::clamp(q[i], l.min_position, l.max_position);
  }
  return q;
}

namespace {

// Damped pseudo-inverse applied to a vector: A^T (A A^T + lambda^2 I)^-1 b.
Eigen::VectorXd DampedSolve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double lambda) {
  const Eigen::MatrixXd AAt =
      A * A.transpose() + lambda * lambda * Eigen::MatrixXd::Identity(A.rows(), A.rows());
  return A.transpose() * AAt.ldlt().solve(b);
}

Eigen::MatrixXd DampedPinv(const Eigen::MatrixXd& A, double lambda) {
  const Eigen::MatrixXd AAt =
      A * A.transpose() + lambda * lambda * Eigen::MatrixXd::Identity(A.rows(), A.rows());
  return A.transpose() * AAt.ldlt().solve(Eigen::MatrixXd::Identity(A.rows(), A.rows()));
}

}  // namespace

IkResult KinematicChain::Solve(const Eigen::Isometry3d& target, std::vector<double> q,
                               const IkOptions& o, bool position_first) const {
  const auto n = static_cast<Eigen::Index>(joints_.size());
  const double w = o.orientation_weight_m;
  // Position first: the orientation term only breaks ties, so it gets a small weight in the
  // acceptance cost; the step itself keeps it out of the position task (null-space projection).
  const double cost_w = position_first ? 1e-3 * w : w;
  auto errors = [&](const std::vector<double>& qq, Eigen::Vector3d* ep, Eigen::Vector3d* eo) {
    const Eigen::Isometry3d T = Forward(qq);
    *ep = target.translation() - T.translation();
    *eo = RotationError(target.linear(), T.linear());
  };
  auto cost = [&](const Eigen::Vector3d& ep, const Eigen::Vector3d& eo) {
    return ep.squaredNorm() + cost_w * cost_w * eo.squaredNorm();
  };
  Eigen::Vector3d ep, eo;
  errors(q, &ep, &eo);
  double c = cost(ep, eo);
  double lambda = o.initial_damping;
  IkResult r;
  int it = 0;
  for (; it < o.max_iterations; ++it) {
    const bool pose_done =
        ep.norm() < o.position_tolerance_m && eo.norm() < o.orientation_tolerance_rad;
    if (pose_done) break;
    const Eigen::MatrixXd J = Jacobian(q);
    Eigen::VectorXd dq;
    if (!position_first) {
      Eigen::MatrixXd Jw = J;
      Jw.bottomRows(3) *= w;
      Eigen::VectorXd e(6);
      e << ep, w * eo;
      dq = DampedSolve(Jw, e, lambda);
    } else {
      const Eigen::MatrixXd Jp = J.topRows(3), Jo = J.bottomRows(3);
      const Eigen::MatrixXd Jp_pinv = DampedPinv(Jp, lambda);
      const Eigen::VectorXd dq1 = Jp_pinv * ep;
      const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(n, n) - Jp_pinv * Jp;
      const Eigen::MatrixXd JoN = Jo * N;
      dq = dq1 + N * DampedSolve(JoN, eo - Jo * dq1, lambda);
    }
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > o.max_step_rad) dq *= o.max_step_rad / step;
    std::vector<double> q_new = q;
    for (Eigen::Index i = 0; i < n; ++i) q_new[static_cast<std::size_t>(i)] += dq(i);
    q_new = Clamp(std::move(q_new));
    Eigen::Vector3d ep_new, eo_new;
    errors(q_new, &ep_new, &eo_new);
    const double c_new = cost(ep_new, eo_new);
    if (c_new < c) {
      const double gain = c - c_new;
      q = std::move(q_new);
      ep = ep_new;
      eo = eo_new;
      c = c_new;
      lambda = std::max(lambda * 0.5, 1e-7);
      // Stationary: the remaining error is what the chain cannot remove from here.
      if (gain < 1e-14 * std::max(c, 1e-12) || step < 1e-12) break;
    } else {
      lambda *= 4.0;
      if (lambda > 1e4) break;
    }
  }
  r.q = q;
  r.iterations = it;
  r.position_error_m = ep.norm();
  r.orientation_error_rad = eo.norm();
  if (r.position_error_m < o.position_tolerance_m) {
    r.mode = r.orientation_error_rad < o.orientation_tolerance_rad ? IkResult::Mode::kFullPose
             : position_first                                      ? IkResult::Mode::kPositionFirst
                                                                   : IkResult::Mode::kFailed;
  }
  return r;
}

IkResult KinematicChain::InverseKinematics(const Eigen::Isometry3d& target,
                                           const std::vector<double>& seed,
                                           const IkOptions& options) const {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("kinematics: " + why);
  if (seed.size() != joints_.size())
    throw std::invalid_argument("kinematics: IK seed has " + std::to_string(seed.size()) +
                                " entries, the chain " + std::to_string(joints_.size()));
  IkResult best;
  if (!target.matrix().allFinite()) {
    best.q = Clamp(seed);
    best.position_error_m = std::numeric_limits<double>::infinity();
    best.orientation_error_rad = std::numeric_limits<double>::infinity();
    return best;
  }
  IkResult full = Solve(target, Clamp(seed), options, false);
  if (full.mode == IkResult::Mode::kFullPose || !options.allow_position_only) return full;
  // The full pose did not converge (a 5-joint arm cannot hold every orientation, or a limit is
  // in the way): position first, starting from the least-squares compromise, then from the seed.
  IkResult pos = Solve(target, full.q, options, true);
  if (pos.mode == IkResult::Mode::kFailed) {
    IkResult pos2 = Solve(target, Clamp(seed), options, true);
    if (pos2.position_error_m < pos.position_error_m) pos = pos2;
  }
  pos.iterations += full.iterations;
  if (pos.mode == IkResult::Mode::kFailed && full.position_error_m < pos.position_error_m)
    return full;
  return pos;
}

}  // namespace armeye

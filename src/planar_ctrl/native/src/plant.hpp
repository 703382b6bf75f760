// The plant of the compiled loop: a Pinocchio model rebuilt from the numbers
// of the Python model, and the contact environments.
//
// The model is not parsed from the URDF here: the Python side already holds the
// validated pinocchio.Model (payload included), so its joint placements,
// inertias, armature, gravity and tip frame are copied verbatim.  Every joint
// must be a revolute joint about z (the Python side checks it first).
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace planar_native {

namespace pin = pinocchio;

struct PlantSpec {
  std::vector<int> parents;                // (njoints,), parents[0] = 0 (universe)
  std::vector<pin::SE3> placements;        // (njoints,)
  std::vector<pin::Inertia> inertias;      // (njoints,)
  Eigen::VectorXd armature;                // (nv,)
  Eigen::Vector3d gravity;                 // linear gravity [m/s^2]
  int tip_parent = 0;
  pin::SE3 tip_placement = pin::SE3::Identity();
};

class Plant {
 public:
  explicit Plant(const PlantSpec& s) {
    const int nj = static_cast<int>(s.parents.size());
    if (nj < 2) throw std::invalid_argument("native plant: the model has no joint");
    for (int i = 1; i < nj; ++i) {
      const pin::JointIndex id = model_.addJoint(
          static_cast<pin::JointIndex>(s.parents[i]), pin::JointModelRZ(), s.placements[i],
          "joint" + std::to_string(i));
      model_.inertias[id] = s.inertias[i];
    }
    if (s.armature.size() != model_.nv)
      throw std::invalid_argument("native plant: armature must have nv entries");
    model_.armature = s.armature;
    model_.gravity.linear(s.gravity);
    model_.gravity.angular().setZero();
    tip_ = model_.addFrame(pin::Frame("tip", static_cast<pin::JointIndex>(s.tip_parent),
                                      s.tip_placement, pin::OP_FRAME));
    data_ = pin::Data(model_);
    J_ = pin::Data::Matrix6x::Zero(6, model_.nv);
  }

  int nv() const { return model_.nv; }

  // Tip Jacobian in LOCAL_WORLD_ALIGNED (6, nv) at q; also places the tip frame.
  const pin::Data::Matrix6x& jacobian(const Eigen::VectorXd& q) {
    J_.setZero();
    pin::computeFrameJacobian(model_, data_, q, tip_, pin::LOCAL_WORLD_ALIGNED, J_);
    return J_;
  }

  // Tip placement of the last jacobian() call.
  const pin::SE3& tip() const { return data_.oMf[tip_]; }

  // Forward dynamics a = ABA(q, v, tau) [rad/s^2].
  const Eigen::VectorXd& aba(const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                             const Eigen::VectorXd& tau) {
    return pin::aba(model_, data_, q, v, tau);
  }

 private:
  pin::Model model_;
  pin::Data data_;
  pin::FrameIndex tip_ = 0;
  pin::Data::Matrix6x J_;
};

// The environments of planar_ctrl.environments, same formulas and branch order.
struct Environment {
  enum Kind { kFree = 0, kWall = 1, kBore = 2 };
  int kind = kFree;
  double k_e = 0.0, x_e = 0.0, cx = 0.0, cy = 0.0, radius = 0.0;

  // Force on the tip (fx, fy) [N] and the normal-force magnitude fn >= 0 [N].
  void force(double x, double y, double& fx, double& fy, double& fn) const {
    fx = fy = fn = 0.0;
    if (kind == kWall) {
      const double d = x - x_e;
      if (d > 0.0) {
        fn = k_e * d;
        fx = -fn;
      }
    } else if (kind == kBore) {
      const double dx = x - cx, dy = y - cy;
      const double r = std::hypot(dx, dy);
      const double d = r - radius;
      if (d > 0.0) {
        fn = k_e * d;
        fx = -fn * dx / r;
        fy = -fn * dy / r;
      }
    }
  }

  // Unit direction in which the tip pushes on the surface.
  void normal(double x, double y, double& nx, double& ny) const {
    nx = 1.0;
    ny = 0.0;
    if (kind == kBore) {
      const double dx = x - cx, dy = y - cy;
      const double r = std::hypot(dx, dy);
      if (r != 0.0) {
        nx = dx / r;
        ny = dy / r;
      }
    }
  }
};

}  // namespace planar_native

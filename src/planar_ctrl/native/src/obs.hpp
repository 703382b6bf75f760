// What a controller reads at one step, apart from the plant that fills it, so a
// kernel's own file needs Eigen only (no Pinocchio headers to compile).
#pragma once

#include <Eigen/Core>

namespace planar_native {

using RowJ = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>;

// What a controller reads at step k: planar_ctrl.controllers.base.ControlInput.
struct Obs {
  Eigen::VectorXd q, v, q_ref, v_ref, a_ref;  // (nv,)
  Eigen::Vector3d x, xd, x_ref, xd_ref, xdd_ref;
  RowJ J;                        // (3, nv) planar rows vx, vy, wz
  Eigen::Vector2d force, normal;
  double scalars[4] = {0, 0, 0, 0};  // t [s], f_n [N], f_n_ref [N], k
  double t() const { return scalars[0]; }
  double f_n() const { return scalars[1]; }
  double f_n_ref() const { return scalars[2]; }
  long k() const { return static_cast<long>(scalars[3]); }
};

}  // namespace planar_native

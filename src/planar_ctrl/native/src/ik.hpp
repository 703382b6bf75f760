// Inverse kinematics along a sampled path: the damped least squares of
// planar_ctrl.arm.ik_numeric.solve_seeded, step for step, on the Dynamics' Pinocchio model.
//
// Sample k is seeded by sample k-1's solution (the first by the given seed), as
// planar_ctrl.arm.ik_path.ik_path_per_sample does; the walk stops at the first sample
// whose seeded solve fails, so the Python side can apply its multi-seed fallback
// (or raise) there and resume.
//
// The arithmetic is the Python one's, operation for operation, in the order numpy's
// OpenBLAS performs it on x86-64 (found by comparing bit patterns on random
// inputs): J J^T accumulates with fused multiply-adds, its matrix kernel's way;
// the 2x2 or 3x3 solve is dgesv's unblocked left-looking LU (pivots applied to a
// column as it is reached, the column's updates as unfused dot products, scaling by
// the reciprocal pivot) and its triangular solves; J^T y and the norms are unfused
// sequential sums.  So the two agree bit for bit where numpy runs on those kernels,
// and to round-off elsewhere.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "plant.hpp"

namespace planar_native {

struct IkSettings {
  int rows = 3;           // controlled rows of (x, y, phi): 3, or 2 for (x, y)
  double tol = 1e-10;     // tip error a solution must meet [m], [rad]
  int max_iter = 200;     // iterations per sample
  double max_step = 0.5;  // largest joint step per iteration [rad]
};

// Tip pose (x [m], y [m], yaw [rad]) at q, as ArmModel.tip_pose computes it.
inline void tip_pose(Dynamics& dyn, const Eigen::VectorXd& q, double pose[3]) {
  dyn.tip_position(q);
  const pin::SE3& M = dyn.tip();
  pose[0] = M.translation()[0];
  pose[1] = M.translation()[1];
  pose[2] = std::atan2(M.rotation()(1, 0), M.rotation()(0, 0));
}

class PathIK {
 public:
  PathIK(Dynamics& dyn, const IkSettings& s) : dyn_(dyn), s_(s) {
    if (s.rows != 2 && s.rows != 3) throw std::invalid_argument("ik_path: rows must be 2 or 3");
    const int nv = dyn.nv();
    q_new_ = dq_ = Eigen::VectorXd::Zero(nv);
  }

  // Solves for target (3,) from q (the seed) in place; false (q untouched) on failure.
  bool solve(const double* target, Eigen::VectorXd& q) {
    const int m = s_.rows, nv = dyn_.nv();
    double e[3], e_new[3], A[9], y[3];
    double lam2 = 1e-6;
    error(q, target, e);
    Eigen::VectorXd& qk = work_;
    qk = q;
    for (int it = 0; it < s_.max_iter; ++it) {
      if (max_abs(e, m) < s_.tol) {
        q = qk;
        return true;
      }
      const Data::Matrix6x& J6 = dyn_.jacobian(qk);
      for (int i = 0; i < m; ++i)  // J J^T + lam2 I
        for (int j = 0; j < m; ++j) {
          double acc = 0.0;
          for (int c = 0; c < nv; ++c) acc = std::fma(J6(rows_[i], c), J6(rows_[j], c), acc);
          A[i * 3 + j] = acc + (i == j ? lam2 : 0.0);
        }
      for (int i = 0; i < m; ++i) y[i] = e[i];
      solve_small(A, y, m);
      double step = 0.0;
      for (int c = 0; c < nv; ++c) {  // dq = J^T y
        double acc = 0.0;
        for (int r = 0; r < m; ++r) acc += J6(rows_[r], c) * y[r];
        dq_[c] = acc;
        step = std::max(step, std::abs(acc));
      }
      if (step > s_.max_step) dq_ *= s_.max_step / step;
      q_new_ = qk + dq_;
      error(q_new_, target, e_new);
      if (norm(e_new, m) < norm(e, m)) {
        qk = q_new_;
        for (int i = 0; i < m; ++i) e[i] = e_new[i];
        lam2 = std::max(lam2 / 10.0, 1e-12);
      } else {  // a worse step: damp more (Levenberg-Marquardt)
        lam2 *= 10.0;
        if (lam2 > 1e6) return false;
      }
    }
    if (max_abs(e, m) < s_.tol) {
      q = qk;
      return true;
    }
    return false;
  }

 private:
  // e = target - pose on the controlled rows, the orientation error wrapped to [-pi, pi].
  void error(const Eigen::VectorXd& q, const double* target, double* e) {
    double pose[3];
    tip_pose(dyn_, q, pose);
    double full[3];
    for (int i = 0; i < 3; ++i) full[i] = target[i] - pose[i];
    full[2] = std::remainder(full[2], 2.0 * M_PI);
    for (int i = 0; i < s_.rows; ++i) e[i] = full[i];
  }
  static double max_abs(const double* e, int m) {
    double r = 0.0;
    for (int i = 0; i < m; ++i) r = std::max(r, std::abs(e[i]));
    return r;
  }
  static double norm(const double* e, int m) {  // numpy: sqrt of a sequential dot
    double s = 0.0;
    for (int i = 0; i < m; ++i) s += e[i] * e[i];
    return std::sqrt(s);
  }
  // A y = b for m <= 3 (A row-major, 3 wide), b overwritten by y: LU with partial
  // pivoting (the first largest pivot), left-looking as dgesv's unblocked kernel.
  static void solve_small(double* A, double* b, int m) {
    int piv[3];
    double col[3];
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < m; ++i) col[i] = A[i * 3 + j];
      for (int i = 0; i < j; ++i)  // earlier row swaps reach this column now
        if (piv[i] != i) std::swap(col[i], col[piv[i]]);
      for (int i = 1; i < j; ++i) {  // U's part of the column: unit-lower solve
        double dot = 0.0;
        for (int k = 0; k < i; ++k) dot += A[i * 3 + k] * col[k];
        col[i] -= dot;
      }
      if (j > 0)
        for (int i = j; i < m; ++i) {  // the rest: minus L's rows times U's part
          double dot = 0.0;
          for (int k = 0; k < j; ++k) dot += A[i * 3 + k] * col[k];
          col[i] -= dot;
        }
      int p = j;
      for (int i = j + 1; i < m; ++i)
        if (std::abs(col[i]) > std::abs(col[p])) p = i;
      piv[j] = p;
      const double inv = 1.0 / col[p];
      for (int i = 0; i < m; ++i) A[i * 3 + j] = col[i];
      if (p != j)  // the finished columns 0..j swap rows j and p
        for (int c = 0; c <= j; ++c) std::swap(A[j * 3 + c], A[p * 3 + c]);
      for (int i = j + 1; i < m; ++i) A[i * 3 + j] *= inv;
    }
    for (int j = 0; j < m; ++j)
      if (piv[j] != j) std::swap(b[j], b[piv[j]]);
    for (int k = 0; k < m; ++k)  // L (unit diagonal)
      for (int i = k + 1; i < m; ++i) b[i] -= b[k] * A[i * 3 + k];
    for (int k = m - 1; k >= 0; --k) {  // U
      b[k] /= A[k * 3 + k];
      for (int i = 0; i < k; ++i) b[i] -= b[k] * A[i * 3 + k];
    }
  }

  Dynamics& dyn_;
  IkSettings s_;
  int rows_[3] = {0, 1, 5};  // vx, vy, wz of the 6D Jacobian
  Eigen::VectorXd work_, q_new_, dq_;
};

// Solves targets (n, 3) row by row from seed, writing q (n, nv); returns how many
// samples were solved before the first failure (n if none failed).
inline long ik_path(Dynamics& dyn, const IkSettings& s, const double* targets, long n,
                    const Eigen::VectorXd& seed, double* q_out) {
  PathIK ik(dyn, s);
  const int nv = dyn.nv();
  Eigen::VectorXd q = seed;
  for (long k = 0; k < n; ++k) {
    if (!ik.solve(targets + 3 * k, q)) return k;
    for (int c = 0; c < nv; ++c) q_out[k * nv + c] = q[c];
  }
  return n;
}

}  // namespace planar_native

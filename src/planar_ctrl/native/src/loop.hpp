// The compiled step loop: planar_ctrl.simulator.simulate statement by statement.
//
// The controller runs once per step and its torque is held over the step; the
// contact force is evaluated at every integrator stage and enters through the
// tip Jacobian, M a + h = tau + J^T f.  Logs are written into arrays that the
// Python side allocated, row k being the state at the start of step k.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "control.hpp"
#include "plant.hpp"

namespace planar_native {

struct LoopSpec {
  double dt = 1e-3, vmax2 = 4e4, max_speed = 200.0;
  bool rk4 = true, saturate = false;
  Eigen::VectorXd effort;  // (nv,) used when saturate
  long n = 0;              // rows of the reference
  const double *q_ref = nullptr, *v_ref = nullptr, *f_n_ref = nullptr;  // (n, nv), (n, nv), (n,)
};

// Where each row goes; null pointers are not logged.
struct Logs {
  double *q = nullptr, *v = nullptr, *tau = nullptr, *ext = nullptr;  // (n, nv)
  double *x = nullptr, *xd = nullptr, *f = nullptr, *fn = nullptr;    // (n, 3), (n, 3), (n, 2), (n,)
  // nn-pid: O, tau_theta, e_int (n, nv); fuzzy-pid: 7 scalars (n,) and tau_f (n, nv).
  double *O = nullptr, *tau_theta = nullptr, *e_int = nullptr;
  double *e_f = nullptr, *de_f = nullptr, *u_F = nullptr, *gain = nullptr, *int_e_f = nullptr,
         *e_f_int = nullptr, *U = nullptr, *tau_f = nullptr;
};

// Why a run stopped.  kind: "" (still running or completed), "learning",
// "fuzzy", "tau", "state", "speed"; k: the step, as the Python loop reports it;
// value: the weight norm, the measured normal force, tau^T tau, |v|^2 or max |v|.
struct Status {
  std::string kind;
  long k = 0;
  long done = 0;  // rows fully logged
  double value = 0.0;
};

class Loop {
 public:
  Loop(const PlantSpec& plant, const Environment& env, const LoopSpec& spec, const Logs& logs,
       std::unique_ptr<NNPID> nn, std::unique_ptr<FuzzyPID> fz, const Eigen::VectorXd& q0,
       const Eigen::VectorXd& v0)
      : plant_(plant), env_(env), s_(spec), L_(logs), nn_(std::move(nn)), fz_(std::move(fz)),
        q_(q0), v_(v0) {
    nv_ = plant_.nv();
    J6_.setZero(6, nv_);
    tau_ = tau_st_ = v2_ = v3_ = v4_ = a1_ = a2_ = a3_ = a4_ = qs_ = Eigen::VectorXd::Zero(nv_);
  }

  const NNPID* nn() const { return nn_.get(); }
  const FuzzyPID* fz() const { return fz_.get(); }
  const Eigen::VectorXd& tau() const { return tau_; }
  const Eigen::VectorXd& v() const { return v_; }

  // Steps [k, k_end); stops early and fills status on a divergence.
  void run(long k_end, Status& st) {
    const double h = s_.dt, hh = 0.5 * h, h6 = h / 6.0;
    for (long k = st.done; k < k_end; ++k) {
      J6_ = plant_.jacobian(q_);
      const auto& M = plant_.tip();
      const double px = M.translation()[0], py = M.translation()[1];
      const double phi = std::atan2(M.rotation()(1, 0), M.rotation()(0, 0));
      double fx, fy, fn, nx, ny;
      env_.force(px, py, fx, fy, fn);
      env_.normal(px, py, nx, ny);
      const double* qr = s_.q_ref + k * nv_;
      const double* vr = s_.v_ref + k * nv_;
      if (nn_ && !nn_->compute(q_, v_, qr, vr)) return stop(st, "learning", k, nn_->norm());
      if (fz_ && !fz_->compute(s_.f_n_ref[k], fn, J6_.row(0).data(), J6_.row(1).data(), nx, ny))
        return stop(st, "fuzzy", k, fn);
      if (nn_ && fz_) tau_ = nn_->tau() + fz_->tau();
      else tau_ = nn_ ? nn_->tau() : fz_->tau();
      const double s = tau_.dot(tau_);
      if (s - s != 0.0) return stop(st, "tau", k, s);
      if (s_.saturate) tau_ = tau_.cwiseMax(-s_.effort).cwiseMin(s_.effort);
      log_row(k, px, py, phi, fx, fy, fn);
      st.done = k + 1;
      // Stage 1 is at the step's (q, v): its Jacobian and tip position are the ones above.
      accel_at(q_, v_, J6_.row(0), J6_.row(1), px, py, a1_);
      if (s_.rk4) {
        v2_ = v_ + hh * a1_;
        qs_ = q_ + hh * v_;
        accel(qs_, v2_, a2_);
        v3_ = v_ + hh * a2_;
        qs_ = q_ + hh * v2_;
        accel(qs_, v3_, a3_);
        v4_ = v_ + h * a3_;
        qs_ = q_ + h * v3_;
        accel(qs_, v4_, a4_);
        q_ = q_ + h6 * (v_ + 2.0 * (v2_ + v3_) + v4_);
        v_ = v_ + h6 * (a1_ + 2.0 * (a2_ + a3_) + a4_);
      } else {
        v_ = v_ + h * a1_;
        q_ = q_ + h * v_;
      }
      const double sv = v_.dot(v_), sq = q_.dot(q_);
      if (!(sv < s_.vmax2 && sq - sq == 0.0)) {
        if ((sv + sq) - (sv + sq) != 0.0) return stop(st, "state", k + 1, sv);
        const double vmax = v_.cwiseAbs().maxCoeff();
        if (vmax > s_.max_speed) return stop(st, "speed", k + 1, vmax);
      }
    }
  }

 private:
  static void stop(Status& st, const char* kind, long k, double value) {
    st.kind = kind;
    st.k = k;
    st.value = value;
  }

  // a = ABA(q, v, tau + J^T f(q)): contact is part of the plant, so every stage sees it.
  void accel(const Eigen::VectorXd& q, const Eigen::VectorXd& v, Eigen::VectorXd& a) {
    const auto& J = plant_.jacobian(q);
    const auto& p = plant_.tip().translation();
    accel_at(q, v, J.row(0), J.row(1), p[0], p[1], a);
  }

  // The same, given the tip Jacobian's x and y rows and the tip position at q.
  template <typename Row0, typename Row1>
  void accel_at(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Row0& Jx,
                const Row1& Jy, double px, double py, Eigen::VectorXd& a) {
    double fx, fy, fn;
    env_.force(px, py, fx, fy, fn);
    if (fx != 0.0 || fy != 0.0) {
      tau_st_ = tau_ + fx * Jx.transpose() + fy * Jy.transpose();
      a = plant_.aba(q, v, tau_st_);
    } else {
      a = plant_.aba(q, v, tau_);
    }
  }

  static void put(double* log, long k, int n, const double* src) {
    if (log) std::copy(src, src + n, log + k * n);
  }

  void log_row(long k, double px, double py, double phi, double fx, double fy, double fn) {
    const int n = nv_;
    put(L_.q, k, n, q_.data());
    put(L_.v, k, n, v_.data());
    put(L_.tau, k, n, tau_.data());
    const double pose[3] = {px, py, phi};
    put(L_.x, k, 3, pose);
    double xd[3] = {0.0, 0.0, 0.0};
    for (int j = 0; j < n; ++j) {
      xd[0] += J6_(0, j) * v_[j];
      xd[1] += J6_(1, j) * v_[j];
      xd[2] += J6_(5, j) * v_[j];
    }
    put(L_.xd, k, 3, xd);
    if (fn != 0.0) {
      for (int j = 0; j < n && L_.ext; ++j) L_.ext[k * n + j] = J6_(0, j) * fx + J6_(1, j) * fy;
      const double f[2] = {fx, fy};
      put(L_.f, k, 2, f);
      if (L_.fn) L_.fn[k] = fn;
    }
    if (nn_) {
      put(L_.O, k, n, nn_->O().data());
      put(L_.tau_theta, k, n, nn_->tau().data());
      put(L_.e_int, k, n, nn_->integral().data());
    }
    if (fz_) {
      const double sig[7] = {fz_->ef, fz_->rate, fz_->uF, fz_->g, fz_->int_ef, fz_->integral, fz_->U};
      double* dst[7] = {L_.e_f, L_.de_f, L_.u_F, L_.gain, L_.int_e_f, L_.e_f_int, L_.U};
      for (int i = 0; i < 7; ++i)
        if (dst[i]) dst[i][k] = sig[i];
      put(L_.tau_f, k, n, fz_->tau().data());
    }
  }

  Plant plant_;
  Environment env_;
  LoopSpec s_;
  Logs L_;
  std::unique_ptr<NNPID> nn_;
  std::unique_ptr<FuzzyPID> fz_;
  int nv_ = 0;
  Eigen::VectorXd q_, v_, tau_, tau_st_, v2_, v3_, v4_, a1_, a2_, a3_, a4_, qs_;
  Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor> J6_;  // rows contiguous
};

}  // namespace planar_native

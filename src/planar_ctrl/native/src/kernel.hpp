// Controller kernels: the compiled twins of planar_ctrl's controllers.
//
// A kernel computes tau from the plant's observation, as its Python class's
// compute() does (same operations in the same order, so the two agree to
// round-off), and writes its signals into log rows that Python allocated from
// the kernel's declared signals.  Kernels compose by summing (Sum), as the
// Python classes do.
#pragma once

#include <memory>
#include <stdexcept>
#include <vector>

#include "plant.hpp"

namespace planar_native {

// Why a kernel stopped the run: which kernel (its pre-order index in the tree),
// a code of its own, and up to four numbers its Python spec turns into an error.
struct Failure {
  int id = -1;
  int code = 0;
  double info[4] = {0.0, 0.0, 0.0, 0.0};
};

class Kernel {
 public:
  virtual ~Kernel() = default;
  // tau (nv,) for the observation; false on a failure (fail filled, nothing logged).
  virtual bool compute(const Obs& o, Eigen::VectorXd& tau, Failure& fail) = 0;
  // Entries of each signal per row, in the order of the Python spec's signals.
  virtual std::vector<int> signal_sizes() const = 0;
  // Signals of the last compute() into row k.
  virtual void log(long k) const = 0;

  void bind_logs(std::vector<double*> logs) {
    if (logs.size() != signal_sizes().size())
      throw std::invalid_argument("native kernel: wrong number of signal logs");
    logs_ = std::move(logs);
  }
  int id = -1;

 protected:
  void put(size_t i, long k, const double* src, int n) const {
    if (logs_[i]) std::copy(src, src + n, logs_[i] + k * n);
  }
  void put(size_t i, long k, double x) const {
    if (logs_[i]) logs_[i][k] = x;
  }
  std::vector<double*> logs_;
};

// tau = sum of the parts' torques, each part's torque optionally logged.
class Sum : public Kernel {
 public:
  Sum(std::vector<std::unique_ptr<Kernel>> parts, bool publish_tau, int nv)
      : parts_(std::move(parts)), publish_tau_(publish_tau) {
    if (parts_.empty()) throw std::invalid_argument("native sum kernel: no parts");
    taus_.assign(parts_.size(), Eigen::VectorXd::Zero(nv));
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure& fail) override {
    for (size_t i = 0; i < parts_.size(); ++i) {
      if (!parts_[i]->compute(o, taus_[i], fail)) return false;
      if (i == 0) tau = taus_[0];
      else tau += taus_[i];
    }
    return true;
  }
  std::vector<int> signal_sizes() const override {
    return std::vector<int>(publish_tau_ ? parts_.size() : 0, static_cast<int>(taus_[0].size()));
  }
  void log(long k) const override {
    for (size_t i = 0; i < parts_.size(); ++i) {
      if (publish_tau_) put(i, k, taus_[i].data(), static_cast<int>(taus_[i].size()));
      parts_[i]->log(k);
    }
  }
  const std::vector<std::unique_ptr<Kernel>>& parts() const { return parts_; }
  bool publish_tau() const { return publish_tau_; }
  int nv() const { return static_cast<int>(taus_[0].size()); }

 private:
  std::vector<std::unique_ptr<Kernel>> parts_;
  std::vector<Eigen::VectorXd> taus_;
  bool publish_tau_;
};

// PD (and PD + G(q)): tau = K_P (q_ref - q) + K_D (v_ref - v) [+ G(q)].
class PD : public Kernel {
 public:
  PD(const Eigen::VectorXd& kp, const Eigen::VectorXd& kd, const Dynamics* gravity)
      : kp_(kp), kd_(kd) {
    if (gravity) dyn_ = std::make_unique<Dynamics>(*gravity);
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    if (dyn_) {
      const Eigen::VectorXd& g = dyn_->gravity(o.q);
      tau = kp_.cwiseProduct(o.q_ref - o.q) + kd_.cwiseProduct(o.v_ref - o.v) + g;
    } else {
      tau = kp_.cwiseProduct(o.q_ref - o.q) + kd_.cwiseProduct(o.v_ref - o.v);
    }
    return true;
  }
  std::vector<int> signal_sizes() const override { return {}; }
  void log(long) const override {}

 private:
  Eigen::VectorXd kp_, kd_;
  std::unique_ptr<Dynamics> dyn_;
};

// Computed torque: tau = RNEA(q, v, a_ref + K_P e + K_D de) [- J_xy^T f].
class ComputedTorque : public Kernel {
 public:
  ComputedTorque(const Eigen::VectorXd& kp, const Eigen::VectorXd& kd, bool compensate,
                 const Dynamics& dyn)
      : kp_(kp), kd_(kd), compensate_(compensate), dyn_(dyn) {
    e_ = a_des_ = tau_f_ = Eigen::VectorXd::Zero(kp.size());
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    e_ = o.q_ref - o.q;
    a_des_ = o.a_ref + kp_.cwiseProduct(e_) + kd_.cwiseProduct(o.v_ref - o.v);
    tau = dyn_.rnea(o.q, o.v, a_des_);
    if (compensate_) {
      tau_f_ = -(o.J.row(0).transpose() * o.force[0] + o.J.row(1).transpose() * o.force[1]);
      tau += tau_f_;
    }
    return true;
  }
  std::vector<int> signal_sizes() const override {
    const int n = static_cast<int>(e_.size());
    return {n, n, n};
  }
  void log(long k) const override {
    const int n = static_cast<int>(e_.size());
    put(0, k, e_.data(), n);
    put(1, k, a_des_.data(), n);
    put(2, k, tau_f_.data(), n);
  }

 private:
  Eigen::VectorXd kp_, kd_, e_, a_des_, tau_f_;
  bool compensate_;
  Dynamics dyn_;
};

// Pose error x_ref - x with the angle wrapped to (-pi, pi] (impedance.cartesian_error).
inline Eigen::Vector3d cartesian_error(const Obs& o) {
  Eigen::Vector3d e = o.x_ref - o.x;
  e[2] = std::remainder(e[2], 2.0 * M_PI);
  return e;
}

// Cartesian impedance: tau = J^T (K e_x + D (xd_ref - xd) [+ F^d n]) + G(q).
class Impedance : public Kernel {
 public:
  Impedance(const Eigen::Vector3d& k, const Eigen::Vector3d& d, bool feedforward,
            const Dynamics& dyn)
      : k_(k), d_(d), ff_(feedforward), dyn_(dyn) {
    tau_f_ = Eigen::VectorXd::Zero(dyn.nv());
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    e_x_ = cartesian_error(o);
    w_ = k_.cwiseProduct(e_x_) + d_.cwiseProduct(o.xd_ref - o.xd);
    const Eigen::Vector2d& n = o.normal;
    if (ff_) w_.head<2>() += o.f_n_ref() * n;
    f_n_ = n[0] * w_[0] + n[1] * w_[1];
    const Eigen::Vector2d fn = f_n_ * n;
    tau_f_ = o.J.row(0).transpose() * fn[0] + o.J.row(1).transpose() * fn[1];
    const Eigen::VectorXd& g = dyn_.gravity(o.q);
    tau = o.J.transpose() * w_ + g;
    e_f_ = o.f_n_ref() - o.f_n();
    return true;
  }
  std::vector<int> signal_sizes() const override {
    return {3, 3, 1, 1, static_cast<int>(tau_f_.size())};
  }
  void log(long k) const override {
    put(0, k, e_x_.data(), 3);
    put(1, k, w_.data(), 3);
    put(2, k, f_n_);
    put(3, k, e_f_);
    put(4, k, tau_f_.data(), static_cast<int>(tau_f_.size()));
  }

 private:
  Eigen::Vector3d k_, d_, e_x_, w_;
  bool ff_;
  Dynamics dyn_;
  Eigen::VectorXd tau_f_;
  double f_n_ = 0.0, e_f_ = 0.0;
};

struct HybridSpec {
  Eigen::Vector3d kp, kd;
  double k_fp = 0.0, k_fi = 0.0, d_n = 0.0, int_max = 0.0, dt = 1e-3;
};

// Hybrid position/force: PI force along the normal, PD elsewhere, + G(q).
class Hybrid : public Kernel {
 public:
  Hybrid(const HybridSpec& s, const Dynamics& dyn) : s_(s), dyn_(dyn) {
    tau_f_ = tau_p_ = Eigen::VectorXd::Zero(dyn.nv());
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    const double n0 = o.normal[0], n1 = o.normal[1];
    e_x_ = cartesian_error(o);
    const Eigen::Vector3d de_x = o.xd_ref - o.xd;
    // R = [n t] with t = (-n1, n0): task -> world; R^T maps world to task.
    const Eigen::Vector3d e_task(n0 * e_x_[0] + n1 * e_x_[1], -n1 * e_x_[0] + n0 * e_x_[1],
                                 e_x_[2]);
    const Eigen::Vector3d de_task(n0 * de_x[0] + n1 * de_x[1], -n1 * de_x[0] + n0 * de_x[1],
                                  de_x[2]);
    Eigen::Vector3d w = s_.kp.cwiseProduct(e_task) + s_.kd.cwiseProduct(de_task);
    e_f_ = o.f_n_ref() - o.f_n();
    force_mode_ = o.f_n_ref() > 0.0;
    if (force_mode_) {
      integ_ = std::min(s_.int_max, std::max(-s_.int_max, integ_ + e_f_ * s_.dt));
      f_cmd_ = o.f_n_ref() + s_.k_fp * e_f_ + s_.k_fi * integ_;
      f_damp_ = s_.d_n * de_task[0];
      w[0] = 0.0;
    } else {
      integ_ = 0.0;
      f_cmd_ = f_damp_ = 0.0;
    }
    const double fn = f_cmd_ + f_damp_;
    tau_f_ = o.J.row(0).transpose() * (fn * n0) + o.J.row(1).transpose() * (fn * n1);
    const Eigen::Vector3d w_world(n0 * w[0] - n1 * w[1], n1 * w[0] + n0 * w[1], w[2]);
    tau_p_ = o.J.transpose() * w_world;
    const Eigen::VectorXd& g = dyn_.gravity(o.q);
    tau = tau_f_ + tau_p_ + g;
    return true;
  }
  std::vector<int> signal_sizes() const override {
    const int n = static_cast<int>(tau_f_.size());
    return {3, 3, 1, 1, 1, 1, n, n};
  }
  void log(long k) const override {
    const double S[3] = {force_mode_ ? 1.0 : 0.0, 0.0, 0.0};
    const int n = static_cast<int>(tau_f_.size());
    put(0, k, e_x_.data(), 3);
    put(1, k, S, 3);
    put(2, k, e_f_);
    put(3, k, integ_);
    put(4, k, f_cmd_);
    put(5, k, f_damp_);
    put(6, k, tau_f_.data(), n);
    put(7, k, tau_p_.data(), n);
  }

 private:
  HybridSpec s_;
  Dynamics dyn_;
  Eigen::Vector3d e_x_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd tau_f_, tau_p_;
  double e_f_ = 0.0, integ_ = 0.0, f_cmd_ = 0.0, f_damp_ = 0.0;
  bool force_mode_ = false;
};

}  // namespace planar_native

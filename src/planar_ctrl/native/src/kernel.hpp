// Controller kernels: the compiled twins of planar_ctrl's controllers.
//
// A kernel computes tau from the plant's observation, as its Python class's
// compute() does (same operations in the same order, so the two agree to
// round-off), and exposes its signals by name (kernel_base.hpp); each class lists
// its parameters once (Params::read) and registers itself under its Python
// class's registry name.  Kernels compose by summing (Sum), as the Python classes do.
#pragma once

#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "kernel_base.hpp"
#include "plant.hpp"

namespace planar_native {

// tau = sum of the parts' torques, each part's torque optionally logged (the tree's
// structure, not a controller: core.cpp builds it from the spec's parts).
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
  // The logs of the parts' torques (publish_tau), one per part; the parts bind their own.
  void bind(const std::vector<std::string>&, std::vector<double*> logs) override {
    if (logs.size() != (publish_tau_ ? parts_.size() : 0))
      throw std::invalid_argument("native sum kernel: one tau log per part");
    tau_logs_ = std::move(logs);
  }
  void log(long k) const override {
    const long n = nv();
    for (size_t i = 0; i < parts_.size(); ++i) {
      if (publish_tau_) std::copy(taus_[i].data(), taus_[i].data() + n, tau_logs_[i] + k * n);
      parts_[i]->log(k);
    }
  }
  const std::vector<std::unique_ptr<Kernel>>& parts() const { return parts_; }
  bool publish_tau() const { return publish_tau_; }
  int nv() const { return static_cast<int>(taus_[0].size()); }

 private:
  std::vector<std::unique_ptr<Kernel>> parts_;
  std::vector<Eigen::VectorXd> taus_;
  std::vector<double*> tau_logs_;
  bool publish_tau_;
};

struct PDParams {
  Eigen::VectorXd kp, kd;  // (nv,)
  void read(Fields& f) { f.joints("kp", kp), f.joints("kd", kd); }
};

// PD (and PD + G(q)): tau = K_P (q_ref - q) + K_D (v_ref - v) [+ G(q)].
class PD : public Kernel {
 public:
  using Params = PDParams;
  PD(const Params& p, const Dynamics&) : kp_(p.kp), kd_(p.kd) {}
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    if (dyn_) {
      const Eigen::VectorXd& g = dyn_->gravity(o.q);
      tau = kp_.cwiseProduct(o.q_ref - o.q) + kd_.cwiseProduct(o.v_ref - o.v) + g;
    } else {
      tau = kp_.cwiseProduct(o.q_ref - o.q) + kd_.cwiseProduct(o.v_ref - o.v);
    }
    return true;
  }

 protected:
  std::unique_ptr<Dynamics> dyn_;

 private:
  Eigen::VectorXd kp_, kd_;
};

class PDGravity : public PD {
 public:
  PDGravity(const Params& p, const Dynamics& dyn) : PD(p, dyn) {
    dyn_ = std::make_unique<Dynamics>(dyn);
  }
};

inline const RegisterKernel<PD> registered_pd{"pd"};
inline const RegisterKernel<PDGravity> registered_pd_gravity{"pd-gravity"};

struct ComputedTorqueParams {
  Eigen::VectorXd kp, kd;  // (nv,)
  bool compensate_contact = false;
  void read(Fields& f) {
    f.joints("kp", kp), f.joints("kd", kd), f("compensate_contact", compensate_contact);
  }
};

// Computed torque: tau = RNEA(q, v, a_ref + K_P e + K_D de) [- J_xy^T f].
class ComputedTorque : public Kernel {
 public:
  using Params = ComputedTorqueParams;
  ComputedTorque(const Params& p, const Dynamics& dyn)
      : kp_(p.kp), kd_(p.kd), compensate_(p.compensate_contact), dyn_(dyn) {
    const int n = static_cast<int>(kp_.size());
    e_ = a_des_ = tau_f_ = Eigen::VectorXd::Zero(n);
    expose("e", e_.data(), n);
    expose("a_des", a_des_.data(), n);
    expose("tau_f", tau_f_.data(), n);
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

 private:
  Eigen::VectorXd kp_, kd_, e_, a_des_, tau_f_;
  bool compensate_;
  Dynamics dyn_;
};

inline const RegisterKernel<ComputedTorque> registered_computed_torque{"computed-torque"};

// Pose error x_ref - x with the angle wrapped to (-pi, pi] (impedance.cartesian_error).
inline Eigen::Vector3d cartesian_error(const Obs& o) {
  Eigen::Vector3d e = o.x_ref - o.x;
  e[2] = std::remainder(e[2], 2.0 * M_PI);
  return e;
}

struct ImpedanceParams {
  Eigen::Vector3d stiffness, damping;
  bool force_feedforward = false;
  void read(Fields& f) {
    f("stiffness", stiffness), f("damping", damping), f("force_feedforward", force_feedforward);
  }
};

// Cartesian impedance: tau = J^T (K e_x + D (xd_ref - xd) [+ F^d n]) + G(q).
class Impedance : public Kernel {
 public:
  using Params = ImpedanceParams;
  Impedance(const Params& p, const Dynamics& dyn)
      : k_(p.stiffness), d_(p.damping), ff_(p.force_feedforward), dyn_(dyn) {
    tau_f_ = Eigen::VectorXd::Zero(dyn_.nv());
    expose("e_x", e_x_.data(), 3);
    expose("F_imp", w_.data(), 3);
    expose("F_n", &f_n_, 1);
    expose("e_f", &e_f_, 1);
    expose("tau_f", tau_f_.data(), static_cast<int>(tau_f_.size()));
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

 private:
  Eigen::Vector3d k_, d_;
  Eigen::Vector3d e_x_ = Eigen::Vector3d::Zero(), w_ = Eigen::Vector3d::Zero();
  bool ff_;
  Dynamics dyn_;
  Eigen::VectorXd tau_f_;
  double f_n_ = 0.0, e_f_ = 0.0;
};

inline const RegisterKernel<Impedance> registered_impedance{"impedance"};

struct HybridParams {
  Eigen::Vector3d kp, kd;
  double k_fp = 0.0, k_fi = 0.0, d_n = 0.0, int_max = 0.0, dt = 1e-3;
  void read(Fields& f) {
    f("kp", kp), f("kd", kd), f("k_fp", k_fp), f("k_fi", k_fi), f("d_n", d_n);
    f("int_max", int_max), f("dt", dt);
  }
};

// Hybrid position/force: PI force along the normal, PD elsewhere, + G(q).
class Hybrid : public Kernel {
 public:
  using Params = HybridParams;
  Hybrid(const Params& s, const Dynamics& dyn) : s_(s), dyn_(dyn) {
    const int n = dyn_.nv();
    tau_f_ = tau_p_ = Eigen::VectorXd::Zero(n);
    expose("e_x", e_x_.data(), 3);
    expose("S", S_, 3);
    expose("e_f", &e_f_, 1);
    expose("e_f_int", &integ_, 1);
    expose("F_cmd", &f_cmd_, 1);
    expose("F_damp", &f_damp_, 1);
    expose("tau_f", tau_f_.data(), n);
    expose("tau_p", tau_p_.data(), n);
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
    const bool force_mode = o.f_n_ref() > 0.0;
    S_[0] = force_mode ? 1.0 : 0.0;
    if (force_mode) {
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

 private:
  Params s_;
  Dynamics dyn_;
  Eigen::Vector3d e_x_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd tau_f_, tau_p_;
  double S_[3] = {0.0, 0.0, 0.0};  // the selection along (n, t, phi)
  double e_f_ = 0.0, integ_ = 0.0, f_cmd_ = 0.0, f_damp_ = 0.0;
};

inline const RegisterKernel<Hybrid> registered_hybrid{"hybrid"};

}  // namespace planar_native

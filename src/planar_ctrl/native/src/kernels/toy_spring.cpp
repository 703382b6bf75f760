// A test fixture: the C++ twin of tests/data/toy_spring.py's ToySpring, registered
// under a test-only name.  It is the whole of what a new kernel needs on this side:
// its parameters, its law, its signals and one registration line, in its own file
// (setup.py compiles every native/src/kernels/*.cpp); tests/test_toy_kernel.py checks
// that nothing else names it.
#include "kernel_base.hpp"

namespace planar_native {
namespace {

// tau = K (q_ref - q), with the error and its sum as signals.
class ToySpring : public Kernel {
 public:
  struct Params {
    Eigen::VectorXd k;  // (nv,) stiffness [N m/rad]
    void read(Fields& f) { f.joints("k", k); }
  };
  ToySpring(const Params& p, const Dynamics&) : k_(p.k) {
    e_ = Eigen::VectorXd::Zero(k_.size());
    expose("e", e_.data(), static_cast<int>(e_.size()));
    expose("e_sum", &e_sum_, 1);
  }
  bool compute(const Obs& o, Eigen::VectorXd& tau, Failure&) override {
    e_ = o.q_ref - o.q;
    e_sum_ = 0.0;  // a plain loop, as the Python twin's sum(): the same bits
    for (int j = 0; j < e_.size(); ++j) e_sum_ += e_[j];
    tau = k_.cwiseProduct(e_);
    return true;
  }

 private:
  Eigen::VectorXd k_, e_;
  double e_sum_ = 0.0;
};

const RegisterKernel<ToySpring> registered{"test-toy-spring"};

}  // namespace
}  // namespace planar_native

// What every controller kernel shares: the base class, its typed parameters, its
// signals and its state, and the factory that kernels register themselves in.
//
// Eigen only (no Pinocchio, no pybind11), so a kernel in its own file
// (native/src/kernels/*.cpp, compiled by setup.py's glob) builds in seconds.
//
// * Parameters: each kernel lists its fields once, in `Params::read(Fields&)`;
//   core.cpp fills them from the spec's params dict and refuses a key no field reads.
// * Signals: a kernel exposes each signal once by name (`expose`); the order of the
//   logs is the Python class's declaration (`KernelSpec.signals`), checked by name.
// * State: `state()` hands back what the Python object keeps after a run (learned
//   weights), so no caller needs to know the kernel's class.
#pragma once

#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "obs.hpp"

namespace planar_native {

class Dynamics;      // plant.hpp: Pinocchio's algorithms on the run's model
struct FuzzyTables;  // fuzzy.hpp

// Why a kernel stopped the run: which kernel (its pre-order index in the tree),
// a code of its own, and up to four numbers its Python spec turns into an error.
struct Failure {
  int id = -1;
  int code = 0;
  double info[4] = {0.0, 0.0, 0.0, 0.0};
};

// The typed reader of one kernel's parameters (core.cpp: from the Python dict).
class Fields {
 public:
  explicit Fields(std::string kind, int nv) : kind(std::move(kind)), nv(nv) {}
  virtual ~Fields() = default;
  virtual void operator()(const char* key, double& x) = 0;
  virtual void operator()(const char* key, int& x) = 0;
  virtual void operator()(const char* key, bool& x) = 0;
  virtual void operator()(const char* key, Eigen::VectorXd& x) = 0;
  virtual void operator()(const char* key, Eigen::Vector3d& x) = 0;
  virtual void operator()(const char* key, Eigen::MatrixXd& x) = 0;
  virtual void operator()(const char* key, FuzzyTables& x) = 0;

  // A per-joint field: read, then its length checked against the arm's nv.
  void joints(const char* key, Eigen::VectorXd& x) {
    (*this)(key, x);
    require(x.size() == nv, std::string(key) + " must have nv entries");
  }
  void require(bool ok, const std::string& what) const {
    if (!ok) throw std::invalid_argument("native kernel '" + kind + "': " + what);
  }
  const std::string kind;
  const int nv;
};

// One entry of a kernel's final state: a value and how many dimensions Python gets.
struct StateEntry {
  std::string name;
  Eigen::MatrixXd value;
  int ndim = 2;  // 0: a number, 1: a vector (the column), 2: a matrix
};

class Kernel {
 public:
  virtual ~Kernel() = default;
  // tau (nv,) for the observation; false on a failure (fail filled, nothing logged).
  virtual bool compute(const Obs& o, Eigen::VectorXd& tau, Failure& fail) = 0;
  // What the Python object takes back after the run (Python's finish hook); none here.
  virtual std::vector<StateEntry> state() const { return {}; }

  // Entries per row of the exposed signal `name` (throws if there is none).
  int signal_size(const std::string& name) const { return find(name).n; }
  // The logs of the signals `names` (the Python declaration's order), one per name;
  // every exposed signal must be named exactly once.
  virtual void bind(const std::vector<std::string>& names, std::vector<double*> logs) {
    if (names.size() != logs.size()) throw std::invalid_argument("native kernel: one log per signal");
    bound_.clear();
    for (size_t i = 0; i < names.size(); ++i) bound_.push_back({&find(names[i]), logs[i]});
    if (bound_.size() != exposed_.size())
      throw std::invalid_argument("native kernel: the spec declares " +
                                  std::to_string(names.size()) + " signals, the kernel exposes " +
                                  std::to_string(exposed_.size()) + " (" + exposed_names() + ")");
  }
  // Signals of the last compute() into row k.
  virtual void log(long k) const {
    for (const auto& b : bound_) std::copy(b.sig->src, b.sig->src + b.sig->n, b.log + k * b.sig->n);
  }
  int id = -1;

 protected:
  // Publish the `n` doubles at `src` (a member: it must outlive the kernel's runs).
  void expose(const std::string& name, const double* src, int n) {
    exposed_.push_back({name, src, n});
  }

 private:
  struct Exposed {
    std::string name;
    const double* src;
    int n;
  };
  struct Bound {
    const Exposed* sig;
    double* log;
  };
  const Exposed& find(const std::string& name) const {
    for (const auto& e : exposed_)
      if (e.name == name) return e;
    throw std::invalid_argument("native kernel: no signal '" + name + "' (it exposes " +
                                exposed_names() + ")");
  }
  std::string exposed_names() const {
    std::string out;
    for (const auto& e : exposed_) out += (out.empty() ? "" : ", ") + e.name;
    return out.empty() ? "none" : out;
  }
  std::vector<Exposed> exposed_;
  std::vector<Bound> bound_;
};

// The factory: kind -> builder from the parameters and the run's dynamics.
using KernelFactory = std::function<std::unique_ptr<Kernel>(Fields&, const Dynamics&)>;

inline std::map<std::string, KernelFactory>& kernel_factories() {
  static std::map<std::string, KernelFactory> factories;  // built on first use: no init order
  return factories;
}

// A kernel class K with `struct Params { void read(Fields&); }` and a constructor
// K(const Params&, const Dynamics&): its parameters are read, then it is built.
template <class K>
std::unique_ptr<Kernel> make_kernel(Fields& f, const Dynamics& dyn) {
  typename K::Params p;
  p.read(f);
  return std::make_unique<K>(p, dyn);
}

// `inline const RegisterKernel<K> registered_k{"name"};` beside the class registers it.
template <class K>
struct RegisterKernel {
  explicit RegisterKernel(const char* kind) { kernel_factories()[kind] = &make_kernel<K>; }
};

}  // namespace planar_native

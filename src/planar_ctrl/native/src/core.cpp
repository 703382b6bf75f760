// planar_ctrl.native._core: the Python binding of the compiled plant and kernels.
//
// Specs arrive as dicts of numbers and arrays (src/planar_ctrl/sim/compiled.py builds
// the plant's; each controller's native_kernel() its kernel's); logs and
// references are numpy arrays the Python side allocated and that these objects keep
// alive.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "control.hpp"
#include "ik.hpp"
#include "kernel.hpp"
#include "plant.hpp"

namespace py = pybind11;
namespace pn = planar_native;

namespace {

using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IArr = py::array_t<int, py::array::c_style | py::array::forcecast>;

double num(const py::dict& d, const char* key) { return d[key].cast<double>(); }
bool flag(const py::dict& d, const char* key) { return d[key].cast<bool>(); }

Eigen::VectorXd vec(const py::dict& d, const char* key) {
  Arr a = d[key].cast<Arr>();
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
}

Eigen::Vector3d vec3(const py::dict& d, const char* key) {
  Eigen::VectorXd v = vec(d, key);
  if (v.size() != 3) throw std::invalid_argument(std::string("native kernel: ") + key +
                                                 " must have 3 entries");
  return v;
}

std::vector<double> dvec(const py::dict& d, const char* key) {
  Arr a = d[key].cast<Arr>();
  return std::vector<double>(a.data(), a.data() + a.size());
}

std::vector<int> ivec(const py::dict& d, const char* key) {
  IArr a = d[key].cast<IArr>();
  return std::vector<int>(a.data(), a.data() + a.size());
}

pn::pin::SE3 se3(const double* m) {  // row-major 4x4 homogeneous matrix
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  return pn::pin::SE3(R, Eigen::Vector3d(m[3], m[7], m[11]));
}

pn::ModelSpec model_spec(const py::dict& d) {
  pn::ModelSpec s;
  s.parents = ivec(d, "parents");
  const size_t nj = s.parents.size();
  Arr pl = d["placements"].cast<Arr>(), lever = d["lever"].cast<Arr>();
  Arr inertia = d["inertia"].cast<Arr>(), mass = d["mass"].cast<Arr>();
  if (static_cast<size_t>(pl.size()) != 16 * nj || static_cast<size_t>(lever.size()) != 3 * nj ||
      static_cast<size_t>(inertia.size()) != 9 * nj || static_cast<size_t>(mass.size()) != nj)
    throw std::invalid_argument("native plant: placements/lever/inertia/mass sizes disagree");
  for (size_t i = 0; i < nj; ++i) {
    s.placements.push_back(se3(pl.data() + 16 * i));
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> I(inertia.data() + 9 * i);
    s.inertias.emplace_back(mass.data()[i], Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(
                                                lever.data() + 3 * i)),
                            Eigen::Matrix3d(I));
  }
  s.armature = vec(d, "armature");
  s.gravity = vec(d, "gravity");
  s.tip_parent = d["tip_parent"].cast<int>();
  s.tip_placement = se3(d["tip_placement"].cast<Arr>().data());
  return s;
}

pn::FuzzyTables tables(const py::dict& d) {
  pn::FuzzyTables t;
  t.lo0 = num(d, "lo0"), t.hi0 = num(d, "hi0"), t.lo1 = num(d, "lo1"), t.hi1 = num(d, "hi1");
  t.c0 = num(d, "c0");
  t.bp0 = dvec(d, "bp0"), t.bp1 = dvec(d, "bp1");
  t.nseg1 = d["nseg1"].cast<int>();
  t.fire_off = ivec(d, "fire_off"), t.fire_slot = ivec(d, "fire_slot");
  t.geom_off = ivec(d, "geom_off"), t.pair_off = ivec(d, "pair_off");
  t.pair_i = ivec(d, "pair_i"), t.pair_j = ivec(d, "pair_j");
  t.fire = dvec(d, "fire"), t.geom = dvec(d, "geom");
  t.pair_w = dvec(d, "pair_w"), t.pair_m0 = dvec(d, "pair_m0");
  const size_t cells = (t.bp0.size() + 1) * (t.bp1.size() + 1);
  if (t.fire_off.size() != cells + 1 || t.geom_off.size() != cells + 1 ||
      t.pair_off.size() != cells + 1)
    throw std::invalid_argument("native fuzzy tables: offsets do not match the cells");
  for (size_t c = 0; c < cells; ++c)
    if (t.geom_off[c + 1] - t.geom_off[c] > 16)
      throw std::invalid_argument("native fuzzy tables: more than 16 output terms in a cell");
  return t;
}

pn::Environment environment(const py::dict& d) {
  pn::Environment e;
  e.kind = d["kind"].cast<int>();
  e.k_e = num(d, "k_e"), e.x_e = num(d, "x_e");
  e.cx = num(d, "cx"), e.cy = num(d, "cy"), e.radius = num(d, "radius");
  return e;
}

std::unique_ptr<pn::Kernel> nnpid(const py::dict& d, int nv) {
  pn::NNPIDSpec s;
  s.kp = vec(d, "kp"), s.ki = vec(d, "ki"), s.kd = vec(d, "kd");
  s.omin = vec(d, "o_min"), s.omax = vec(d, "o_max");
  s.alpha = num(d, "alpha"), s.scale = num(d, "scale"), s.norm = num(d, "norm");
  s.e_scale = num(d, "e_scale"), s.leak = num(d, "leak");
  s.integral_limit = num(d, "integral_limit"), s.max_norm = num(d, "max_norm");
  s.dt = num(d, "dt");
  s.delays = d["delays"].cast<int>();
  s.with_error = flag(d, "with_error"), s.rule = d["rule"].cast<int>();
  s.learn = flag(d, "learn");
  if (s.rule < 0 || s.rule > 2) throw std::invalid_argument("native nn-pid: rule must be 0-2");
  s.W = d["W"].cast<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>();
  s.b = vec(d, "b");
  if (s.kp.size() != nv || s.W.rows() != nv || s.b.size() != nv ||
      s.W.cols() != (s.with_error ? 3 : 2) * nv * (s.delays + 1))
    throw std::invalid_argument("native nn-pid: weight shapes do not match the joints and taps");
  return std::make_unique<pn::NNPID>(s);
}

std::unique_ptr<pn::Kernel> fuzzypid(const py::dict& d, const pn::Dynamics& dyn) {
  pn::FuzzyPIDSpec s;
  s.gain = vec(d, "gain");
  s.k_err = num(d, "k_err"), s.k_derr = num(d, "k_derr"), s.lim = num(d, "lim");
  s.alpha = num(d, "alpha"), s.beta = num(d, "beta"), s.g_min = num(d, "g_min");
  s.integral_limit = num(d, "integral_limit"), s.rate_filter = num(d, "rate_filter");
  s.dt = num(d, "dt");
  s.structure = d["structure"].cast<int>(), s.feedforward = flag(d, "feedforward");
  s.rescale_gain = flag(d, "rescale_gain"), s.g_lo = num(d, "g_lo"), s.g_hi = num(d, "g_hi");
  if (s.structure < 0 || s.structure > 2 || s.g_hi <= s.g_lo)
    throw std::invalid_argument("native fuzzy-pid: structure must be 0-2 and g_hi > g_lo");
  s.table1 = tables(d["table1"].cast<py::dict>());
  s.table2 = tables(d["table2"].cast<py::dict>());
  return std::make_unique<pn::FuzzyPID>(s, flag(d, "gravity") ? &dyn : nullptr);
}

void check_nv(const Eigen::VectorXd& v, int nv, const std::string& what) {
  if (v.size() != nv) throw std::invalid_argument("native kernel: " + what + " must have nv entries");
}

// A kernel tree from a planar_ctrl.controllers.kernel.KernelSpec; ids in pre-order.
std::unique_ptr<pn::Kernel> build(const py::handle& spec, const pn::Dynamics& dyn, int& next_id) {
  const std::string kind = spec.attr("kind").cast<std::string>();
  const py::dict p = spec.attr("params").cast<py::dict>();
  const int nv = dyn.nv();
  const int id = next_id++;
  std::unique_ptr<pn::Kernel> k;
  if (kind == "sum") {
    std::vector<std::unique_ptr<pn::Kernel>> parts;
    for (const auto& part : spec.attr("parts")) parts.push_back(build(part, dyn, next_id));
    k = std::make_unique<pn::Sum>(std::move(parts), flag(p, "publish_tau"), nv);
  } else if (kind == "pd" || kind == "pd-gravity") {
    const Eigen::VectorXd kp = vec(p, "kp"), kd = vec(p, "kd");
    check_nv(kp, nv, "kp"), check_nv(kd, nv, "kd");
    k = std::make_unique<pn::PD>(kp, kd, kind == "pd-gravity" ? &dyn : nullptr);
  } else if (kind == "computed-torque") {
    const Eigen::VectorXd kp = vec(p, "kp"), kd = vec(p, "kd");
    check_nv(kp, nv, "kp"), check_nv(kd, nv, "kd");
    k = std::make_unique<pn::ComputedTorque>(kp, kd, flag(p, "compensate_contact"), dyn);
  } else if (kind == "impedance") {
    k = std::make_unique<pn::Impedance>(vec3(p, "stiffness"), vec3(p, "damping"),
                                        flag(p, "force_feedforward"), dyn);
  } else if (kind == "hybrid") {
    pn::HybridSpec s;
    s.kp = vec3(p, "kp"), s.kd = vec3(p, "kd");
    s.k_fp = num(p, "k_fp"), s.k_fi = num(p, "k_fi"), s.d_n = num(p, "d_n");
    s.int_max = num(p, "int_max"), s.dt = num(p, "dt");
    k = std::make_unique<pn::Hybrid>(s, dyn);
  } else if (kind == "nn-pid") {
    k = nnpid(p, nv);
  } else if (kind == "fuzzy-pid") {
    auto f = fuzzypid(p, dyn);
    k = std::move(f);
  } else {
    throw std::invalid_argument("native kernel: unknown kind '" + kind + "'");
  }
  k->id = id;
  return k;
}

double* array_ptr(const py::handle& obj, long size, const std::string& what) {
  auto a = py::reinterpret_borrow<py::array>(obj);  // no conversion: a copy would lose the writes
  if (!a.dtype().is(py::dtype::of<double>()) || !(a.flags() & py::array::c_style) ||
      !a.writeable() || a.size() != size)
    throw std::invalid_argument("native: " + what +
                                " must be a writable C-contiguous float64 array of the run's size");
  return static_cast<double*>(a.mutable_data());
}

// Binds the flat, pre-order list of signal logs to the tree (Sum: each part's tau first).
void bind(pn::Kernel& k, const py::list& logs, size_t& next, long rows) {
  auto take = [&](int size) {
    if (next >= logs.size()) throw std::invalid_argument("native kernel: too few signal logs");
    return array_ptr(logs[next++], rows * size, "a signal log");
  };
  if (auto* s = dynamic_cast<pn::Sum*>(&k)) {
    std::vector<double*> own;
    for (const auto& part : s->parts()) {
      if (s->publish_tau()) own.push_back(take(s->nv()));
      bind(*part, logs, next, rows);
    }
    k.bind_logs(std::move(own));
    return;
  }
  std::vector<double*> own;
  for (int size : k.signal_sizes()) own.push_back(take(size));
  k.bind_logs(std::move(own));
}

void collect_states(const pn::Kernel& k, py::list& out) {
  py::dict d;
  if (const auto* nn = dynamic_cast<const pn::NNPID*>(&k)) {
    d["W"] = Eigen::MatrixXd(nn->W());
    d["b"] = Eigen::VectorXd(nn->b());
    d["updates"] = nn->updates();
  }
  out.append(d);
  if (const auto* s = dynamic_cast<const pn::Sum*>(&k))
    for (const auto& part : s->parts()) collect_states(*part, out);
}

// A built kernel and the log arrays it writes into.
class KernelHandle {
 public:
  KernelHandle(const py::dict& model, const py::handle& spec, py::list logs, long rows)
      : logs_(logs), rows_(rows), dyn_(model_spec(model)) {
    int next_id = 0;
    kernel_ = build(spec, dyn_, next_id);
    size_t next = 0;
    bind(*kernel_, logs_, next, rows_);
    if (next != logs_.size()) throw std::invalid_argument("native kernel: too many signal logs");
    tau_ = Eigen::VectorXd::Zero(dyn_.nv());
  }
  pn::Kernel& kernel() { return *kernel_; }
  int nv() const { return dyn_.nv(); }
  pn::Failure& failure() { return fail_; }

  // One compute() on an observation given as a dict of arrays, logged into `row`:
  // (ok, tau). For the per-step drift tests against the Python classes.
  py::tuple evaluate(const py::dict& o, long row) {
    if (row < 0 || row >= rows_) throw std::out_of_range("evaluate: row outside the logs");
    pn::Obs obs;
    obs.q = vec(o, "q"), obs.v = vec(o, "v"), obs.q_ref = vec(o, "q_ref");
    obs.v_ref = vec(o, "v_ref"), obs.a_ref = vec(o, "a_ref");
    obs.x = vec3(o, "x"), obs.xd = vec3(o, "xd"), obs.x_ref = vec3(o, "x_ref");
    obs.xd_ref = vec3(o, "xd_ref"), obs.xdd_ref = vec3(o, "xdd_ref");
    Arr J = o["J"].cast<Arr>();
    if (J.size() != 3 * nv()) throw std::invalid_argument("evaluate: J must be (3, nv)");
    obs.J = Eigen::Map<const pn::RowJ>(J.data(), 3, nv());
    obs.force = vec(o, "force"), obs.normal = vec(o, "normal");
    obs.scalars[0] = num(o, "t"), obs.scalars[1] = num(o, "f_n");
    obs.scalars[2] = num(o, "f_n_ref"), obs.scalars[3] = num(o, "k");
    const bool ok = kernel_->compute(obs, tau_, fail_);
    if (ok) kernel_->log(row);
    return py::make_tuple(ok, Eigen::VectorXd(tau_));
  }

  py::dict failure_dict() const {
    py::dict d;
    d["id"] = fail_.id;
    d["code"] = fail_.code;
    d["info"] = std::vector<double>(fail_.info, fail_.info + 4);
    return d;
  }

  py::list states() const {
    py::list out;
    collect_states(*kernel_, out);
    return out;
  }

 private:
  py::list logs_;
  long rows_;
  pn::Dynamics dyn_;
  std::unique_ptr<pn::Kernel> kernel_;
  Eigen::VectorXd tau_;
  pn::Failure fail_;
};

const double* ref_ptr(const py::dict& ref, const char* key, long size, py::list& keep) {
  Arr a = ref[key].cast<Arr>();
  if (a.size() != size)
    throw std::invalid_argument(std::string("native plant: reference '") + key +
                                "' has the wrong size");
  keep.append(a);
  return a.data();
}

// The plant, the references and logs it reads and writes, and the status.
class Plant {
 public:
  Plant(const py::dict& model, const py::dict& env, const py::dict& sim, const py::dict& ref,
        const py::dict& logs, const Arr& q0, const Arr& v0)
      : logs_(logs) {
    pn::StepSpec s;
    s.dt = num(sim, "dt"), s.max_speed = num(sim, "max_speed");
    s.rk4 = flag(sim, "rk4"), s.saturate = flag(sim, "saturate"), s.effort = vec(sim, "effort");
    const long nv = q0.size();
    pn::Reference r;
    r.n = ref["t"].cast<Arr>().size();
    r.t = ref_ptr(ref, "t", r.n, keep_);
    r.q = ref_ptr(ref, "q", r.n * nv, keep_), r.v = ref_ptr(ref, "v", r.n * nv, keep_);
    r.a = ref_ptr(ref, "a", r.n * nv, keep_);
    r.x = ref_ptr(ref, "x", r.n * 3, keep_), r.xd = ref_ptr(ref, "xd", r.n * 3, keep_);
    r.xdd = ref_ptr(ref, "xdd", r.n * 3, keep_), r.f_n = ref_ptr(ref, "f_n", r.n, keep_);
    pn::Logs L;
    L.q = array_ptr(logs["q"], r.n * nv, "log 'q'"), L.v = array_ptr(logs["v"], r.n * nv, "log 'v'");
    L.tau = array_ptr(logs["tau"], r.n * nv, "log 'tau'");
    L.ext = array_ptr(logs["ext"], r.n * nv, "log 'ext'");
    L.x = array_ptr(logs["x"], r.n * 3, "log 'x'"), L.xd = array_ptr(logs["xd"], r.n * 3, "log 'xd'");
    L.f = array_ptr(logs["f"], r.n * 2, "log 'f'"), L.fn = array_ptr(logs["fn"], r.n, "log 'fn'");
    plant_ = std::make_unique<pn::Plant>(model_spec(model), environment(env), s, r, L,
                                         Eigen::Map<const Eigen::VectorXd>(q0.data(), nv),
                                         Eigen::Map<const Eigen::VectorXd>(v0.data(), nv));
    tau_ = Eigen::VectorXd::Zero(nv);
  }

  // One step with a Python controller's torque; kBadTau (nothing done) unless it is a
  // C-contiguous float64 array of nv entries, which the caller then converts.
  int step(const py::handle& tau) {
    if (!py::isinstance<py::array>(tau)) return pn::kBadTau;
    auto a = py::reinterpret_borrow<py::array>(tau);
    if (a.ndim() != 1 || a.shape(0) != plant_->nv() || !a.dtype().is(py::dtype::of<double>()) ||
        !(a.flags() & py::array::c_style))
      return pn::kBadTau;
    return plant_->step(static_cast<const double*>(a.data()));
  }

  // Steps with the kernel up to k_end (exclusive), without the GIL.
  int run(KernelHandle& h, long k_end) {
    if (h.nv() != plant_->nv()) throw std::invalid_argument("native plant: kernel nv differs");
    py::gil_scoped_release release;
    pn::Plant& p = *plant_;
    pn::Kernel& k = h.kernel();
    while (p.k() < k_end && p.k() < p.n()) {
      if (p.status().code != pn::kOk) return p.status().code;
      if (!k.compute(p.obs(), tau_, h.failure())) return p.kernel_failed();
      k.log(p.k());
      const int code = p.step(tau_.data());
      if (code != pn::kOk) return code;
    }
    return p.status().code;
  }

  // Views of the observation (writable here; the Python side marks them read-only).
  py::dict views(py::object self) {
    pn::Obs& o = plant_->obs_mut();
    const long nv = plant_->nv();
    auto view = [&](double* data, std::vector<py::ssize_t> shape) {
      std::vector<py::ssize_t> strides(shape.size(), sizeof(double));
      if (shape.size() == 2) strides[0] = shape[1] * sizeof(double);
      return py::array_t<double>(shape, strides, data, self);
    };
    py::dict d;
    d["q"] = view(o.q.data(), {nv}), d["v"] = view(o.v.data(), {nv});
    d["q_ref"] = view(o.q_ref.data(), {nv}), d["v_ref"] = view(o.v_ref.data(), {nv});
    d["a_ref"] = view(o.a_ref.data(), {nv});
    d["x"] = view(o.x.data(), {3}), d["xd"] = view(o.xd.data(), {3});
    d["x_ref"] = view(o.x_ref.data(), {3}), d["xd_ref"] = view(o.xd_ref.data(), {3});
    d["xdd_ref"] = view(o.xdd_ref.data(), {3});
    d["J"] = view(o.J.data(), {3, nv});
    d["force"] = view(o.force.data(), {2}), d["normal"] = view(o.normal.data(), {2});
    d["scalars"] = view(o.scalars, {4});
    return d;
  }

  py::dict status() const {
    const pn::Status& st = plant_->status();
    py::dict d;
    d["code"] = st.code;
    d["k"] = st.k;
    d["value"] = st.value;
    d["done"] = plant_->done();
    d["tau"] = Eigen::VectorXd(plant_->tau());
    return d;
  }

  long k() const { return plant_->k(); }
  long done() const { return plant_->done(); }

 private:
  py::dict logs_;
  py::list keep_;
  std::unique_ptr<pn::Plant> plant_;
  Eigen::VectorXd tau_;
};

// Single calls of the compiled dynamics, for the cross-checks against Pinocchio's
// Python bindings and the per-call timing in bench/bench_sim.py.
class DynamicsCheck {
 public:
  explicit DynamicsCheck(const py::dict& model) : dyn_(model_spec(model)) {}
  Eigen::VectorXd aba(const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                      const Eigen::VectorXd& tau) {
    return dyn_.aba(q, v, tau);
  }
  Eigen::VectorXd rnea(const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                       const Eigen::VectorXd& a) {
    return dyn_.rnea(q, v, a);
  }
  Eigen::VectorXd gravity(const Eigen::VectorXd& q) { return dyn_.gravity(q); }
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& q) { return dyn_.jacobian(q); }
  Eigen::Matrix4d tip(const Eigen::VectorXd& q) {
    dyn_.jacobian(q);
    return dyn_.tip().toHomogeneousMatrix();
  }
  // Mean wall time of one aba and one tip Jacobian over n calls each [us].
  py::dict timing(Eigen::VectorXd q, const Eigen::VectorXd& v, const Eigen::VectorXd& tau, long n) {
    using clock = std::chrono::steady_clock;
    double sink = 0.0;  // keeps the calls from being optimised away
    const auto t0 = clock::now();
    for (long i = 0; i < n; ++i) {
      q[0] += 1e-9;
      sink += dyn_.aba(q, v, tau)[0];
    }
    const auto t1 = clock::now();
    for (long i = 0; i < n; ++i) {
      q[0] += 1e-9;
      sink += dyn_.jacobian(q)(0, 0);
    }
    const auto t2 = clock::now();
    py::dict d;
    d["aba_us"] = std::chrono::duration<double, std::micro>(t1 - t0).count() / n;
    d["jacobian_us"] = std::chrono::duration<double, std::micro>(t2 - t1).count() / n;
    d["sink"] = sink;
    return d;
  }

 private:
  pn::Dynamics dyn_;
};

// Rows of q (n, nv) for the kinematics functions, checked against the model.
long path_rows(const Arr& q, int nv, const char* what) {
  if (q.ndim() != 2 || q.shape(1) != nv)
    throw std::invalid_argument(std::string(what) + ": q must be (n, nv)");
  return static_cast<long>(q.shape(0));
}

// Damped least squares along a path (ik.hpp): (q (n, nv), samples solved).
py::tuple ik_path(const py::dict& model, const Arr& targets, const Arr& seed, int rows,
                  double tol, int max_iter, double max_step) {
  pn::Dynamics dyn(model_spec(model));
  const int nv = dyn.nv();
  if (targets.ndim() != 2 || targets.shape(1) != 3)
    throw std::invalid_argument("ik_path: targets must be (n, 3)");
  if (seed.size() != nv) throw std::invalid_argument("ik_path: seed must have nv entries");
  pn::IkSettings s;
  s.rows = rows, s.tol = tol, s.max_iter = max_iter, s.max_step = max_step;
  const long n = static_cast<long>(targets.shape(0));
  Arr q(std::vector<py::ssize_t>{n, nv});
  std::fill(q.mutable_data(), q.mutable_data() + n * nv, std::nan(""));
  const Eigen::VectorXd q0 = Eigen::Map<const Eigen::VectorXd>(seed.data(), nv);
  long done = 0;
  {
    py::gil_scoped_release release;
    done = pn::ik_path(dyn, s, targets.data(), n, q0, q.mutable_data());
  }
  return py::make_tuple(q, done);
}

// Tip poses (x, y, yaw) of every row of q (n, nv): (n, 3).
Arr tip_poses(const py::dict& model, const Arr& q) {
  pn::Dynamics dyn(model_spec(model));
  const int nv = dyn.nv();
  const long n = path_rows(q, nv, "tip_poses");
  Arr out(std::vector<py::ssize_t>{n, 3});
  {
    py::gil_scoped_release release;
    Eigen::VectorXd qk(nv);
    for (long k = 0; k < n; ++k) {
      for (int c = 0; c < nv; ++c) qk[c] = q.data()[k * nv + c];
      pn::tip_pose(dyn, qk, out.mutable_data() + 3 * k);
    }
  }
  return out;
}

// Planar tip Jacobians (rows vx, vy, wz) of every row of q (n, nv): (n, 3, nv).
Arr tip_jacobians(const py::dict& model, const Arr& q) {
  pn::Dynamics dyn(model_spec(model));
  const int nv = dyn.nv();
  const long n = path_rows(q, nv, "tip_jacobians");
  Arr out(std::vector<py::ssize_t>{n, 3, nv});
  {
    py::gil_scoped_release release;
    Eigen::VectorXd qk(nv);
    const int rows[3] = {0, 1, 5};
    for (long k = 0; k < n; ++k) {
      for (int c = 0; c < nv; ++c) qk[c] = q.data()[k * nv + c];
      const auto& J = dyn.jacobian(qk);
      double* o = out.mutable_data() + 3 * nv * k;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < nv; ++c) o[r * nv + c] = J(rows[r], c);
    }
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "Compiled plant and controller kernels of planar_ctrl (Pinocchio C++ dynamics).";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("BAD_TAU") = static_cast<int>(pn::kBadTau);
  py::class_<KernelHandle>(m, "Kernel")
      .def(py::init<const py::dict&, const py::handle&, py::list, long>(), py::arg("model"),
           py::arg("spec"), py::arg("logs"), py::arg("rows"))
      .def("evaluate", &KernelHandle::evaluate, py::arg("obs"), py::arg("row"))
      .def("failure", &KernelHandle::failure_dict)
      .def("states", &KernelHandle::states);
  py::class_<Plant>(m, "Plant")
      .def(py::init<const py::dict&, const py::dict&, const py::dict&, const py::dict&,
                    const py::dict&, const Arr&, const Arr&>(),
           py::arg("model"), py::arg("env"), py::arg("sim"), py::arg("ref"), py::arg("logs"),
           py::arg("q0"), py::arg("v0"))
      .def("step", &Plant::step, py::arg("tau"))
      .def("run", &Plant::run, py::arg("kernel"), py::arg("k_end"))
      .def("views", [](py::object self) { return self.cast<Plant&>().views(self); })
      .def("status", &Plant::status)
      .def_property_readonly("k", &Plant::k)
      .def_property_readonly("done", &Plant::done);
  py::class_<DynamicsCheck>(m, "Dynamics")
      .def(py::init<const py::dict&>(), py::arg("model"))
      .def("aba", &DynamicsCheck::aba, py::arg("q"), py::arg("v"), py::arg("tau"))
      .def("rnea", &DynamicsCheck::rnea, py::arg("q"), py::arg("v"), py::arg("a"))
      .def("gravity", &DynamicsCheck::gravity, py::arg("q"))
      .def("jacobian", &DynamicsCheck::jacobian, py::arg("q"))
      .def("tip", &DynamicsCheck::tip, py::arg("q"))
      .def("timing", &DynamicsCheck::timing, py::arg("q"), py::arg("v"), py::arg("tau"),
           py::arg("n"));
  m.def("ik_path", &ik_path, py::arg("model"), py::arg("targets"), py::arg("seed"),
        py::arg("rows"), py::arg("tol"), py::arg("max_iter"), py::arg("max_step"));
  m.def("tip_poses", &tip_poses, py::arg("model"), py::arg("q"));
  m.def("tip_jacobians", &tip_jacobians, py::arg("model"), py::arg("q"));
  m.def(
      "fuzzy_evaluate",
      [](const py::dict& spec, const Arr& x, const Arr& y) {
        const pn::FuzzyTables t = tables(spec);
        if (x.size() != y.size()) throw std::invalid_argument("fuzzy_evaluate: x and y sizes differ");
        Arr out(x.size());
        for (py::ssize_t i = 0; i < x.size(); ++i) out.mutable_data()[i] = t.evaluate(x.data()[i], y.data()[i]);
        return out;
      },
      py::arg("tables"), py::arg("x"), py::arg("y"));
}

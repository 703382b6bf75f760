// planar_ctrl.native._core: the Python binding of the compiled step loop.
//
// Specs arrive as dicts of numbers and arrays built by src/planar_ctrl/native/spec.py;
// logs are numpy arrays the Python side allocated and keeps alive.
#include <chrono>
#include <memory>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "loop.hpp"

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

pn::PlantSpec plant_spec(const py::dict& d) {
  pn::PlantSpec s;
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

std::unique_ptr<pn::NNPID> nnpid(const py::dict& d, double dt) {
  pn::NNPIDSpec s;
  s.kp = vec(d, "kp"), s.ki = vec(d, "ki"), s.kd = vec(d, "kd");
  s.omin = vec(d, "omin"), s.omax = vec(d, "omax");
  s.alpha = num(d, "alpha"), s.scale = num(d, "scale"), s.norm = num(d, "norm");
  s.e_scale = num(d, "e_scale"), s.leak = num(d, "leak");
  s.integral_limit = num(d, "integral_limit"), s.max_norm = num(d, "max_norm"), s.dt = dt;
  s.delays = d["delays"].cast<int>();
  s.with_error = flag(d, "with_error"), s.gradient = flag(d, "gradient");
  s.learn = flag(d, "learn");
  s.W = d["W"].cast<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>();
  s.b = vec(d, "b");
  const long n = s.kp.size();
  if (s.W.rows() != n || s.b.size() != n || s.W.cols() != (s.with_error ? 3 : 2) * n * (s.delays + 1))
    throw std::invalid_argument("native nn-pid: weight shapes do not match the joints and taps");
  return std::make_unique<pn::NNPID>(s);
}

std::unique_ptr<pn::FuzzyPID> fuzzypid(const py::dict& d, double dt) {
  pn::FuzzyPIDSpec s;
  s.gain = vec(d, "gain");
  s.k_err = num(d, "k_err"), s.k_derr = num(d, "k_derr"), s.lim = num(d, "lim");
  s.alpha = num(d, "alpha"), s.beta = num(d, "beta"), s.g_min = num(d, "g_min");
  s.integral_limit = num(d, "integral_limit"), s.rate_filter = num(d, "rate_filter"), s.dt = dt;
  s.pid_type = flag(d, "pid_type"), s.feedforward = flag(d, "feedforward");
  s.table1 = tables(d["table1"].cast<py::dict>());
  s.table2 = tables(d["table2"].cast<py::dict>());
  return std::make_unique<pn::FuzzyPID>(s);
}

double* log_ptr(const py::dict& logs, const char* key, long rows, long cols) {
  if (!logs.contains(key)) return nullptr;
  auto a = logs[key].cast<py::array>();  // no conversion: a copy would lose the writes
  if (!a.dtype().is(py::dtype::of<double>()) || !(a.flags() & py::array::c_style) ||
      !a.writeable() || a.size() != rows * cols)
    throw std::invalid_argument(std::string("native loop: log '") + key +
                                "' must be a writable C-contiguous float64 array of the run's size");
  return static_cast<double*>(a.mutable_data());
}

// Owns the loop and keeps the reference and log arrays alive.
class Simulation {
 public:
  Simulation(const py::dict& plant, const py::dict& env, const py::dict& sim,
             const py::dict& controller, py::dict ref, py::dict logs, const Arr& q0, const Arr& v0)
      : ref_(ref), logs_(logs) {
    pn::LoopSpec s;
    s.dt = num(sim, "dt"), s.vmax2 = num(sim, "vmax2"), s.max_speed = num(sim, "max_speed");
    s.rk4 = flag(sim, "rk4"), s.saturate = flag(sim, "saturate"), s.effort = vec(sim, "effort");
    q_ref_ = ref["q"].cast<Arr>(), v_ref_ = ref["v"].cast<Arr>(), f_ref_ = ref["f_n"].cast<Arr>();
    s.n = f_ref_.size();
    const long nv = q0.size();
    if (q_ref_.size() != s.n * nv || v_ref_.size() != s.n * nv || v0.size() != nv)
      throw std::invalid_argument("native loop: reference or initial state shapes disagree");
    s.q_ref = q_ref_.data(), s.v_ref = v_ref_.data(), s.f_n_ref = f_ref_.data();
    pn::Logs L;
    const std::pair<const char*, double**> per_joint[] = {
        {"q", &L.q}, {"v", &L.v}, {"tau", &L.tau}, {"ext", &L.ext}, {"O", &L.O},
        {"tau_theta", &L.tau_theta}, {"e_int", &L.e_int}, {"tau_f", &L.tau_f}};
    for (const auto& [key, ptr] : per_joint) *ptr = log_ptr(logs, key, s.n, nv);
    L.x = log_ptr(logs, "x", s.n, 3), L.xd = log_ptr(logs, "xd", s.n, 3);
    L.f = log_ptr(logs, "f", s.n, 2), L.fn = log_ptr(logs, "fn", s.n, 1);
    const std::pair<const char*, double**> scalars[] = {
        {"e_f", &L.e_f}, {"de_f", &L.de_f}, {"u_F", &L.u_F}, {"gain", &L.gain},
        {"int_e_f", &L.int_e_f}, {"e_f_int", &L.e_f_int}, {"U", &L.U}};
    for (const auto& [key, ptr] : scalars) *ptr = log_ptr(logs, key, s.n, 1);
    std::unique_ptr<pn::NNPID> nn;
    std::unique_ptr<pn::FuzzyPID> fz;
    if (controller.contains("nn")) nn = nnpid(controller["nn"].cast<py::dict>(), s.dt);
    if (controller.contains("fuzzy")) fz = fuzzypid(controller["fuzzy"].cast<py::dict>(), s.dt);
    if (!nn && !fz) throw std::invalid_argument("native loop: no controller part");
    n_ = s.n;
    loop_ = std::make_unique<pn::Loop>(plant_spec(plant), environment(env), s, L, std::move(nn),
                                       std::move(fz), Eigen::Map<const Eigen::VectorXd>(q0.data(), nv),
                                       Eigen::Map<const Eigen::VectorXd>(v0.data(), nv));
  }

  // Runs up to step k_end (exclusive); returns the status as a dict.
  py::dict run(long k_end) {
    if (k_end > n_) k_end = n_;
    if (status_.kind.empty()) {
      py::gil_scoped_release release;
      loop_->run(k_end, status_);
    }
    return status();
  }

  py::dict status() const {
    py::dict d;
    d["kind"] = status_.kind;
    d["k"] = status_.k;
    d["done"] = status_.done;
    d["value"] = status_.value;
    d["tau"] = loop_->tau();
    d["v"] = loop_->v();
    if (const auto* nn = loop_->nn()) {
      d["updates"] = nn->updates();
      d["norm"] = nn->norm();
      d["input_norm2"] = nn->input_norm2();
      d["W"] = Eigen::MatrixXd(nn->W());
      d["b"] = Eigen::VectorXd(nn->b());
    }
    return d;
  }

 private:
  py::dict ref_, logs_;
  Arr q_ref_, v_ref_, f_ref_;
  long n_ = 0;
  pn::Status status_;
  std::unique_ptr<pn::Loop> loop_;
};

// Single calls, for the cross-checks against Pinocchio's Python bindings.
class PlantCheck {
 public:
  explicit PlantCheck(const py::dict& plant) : plant_(plant_spec(plant)) {}
  Eigen::VectorXd aba(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& tau) {
    return plant_.aba(q, v, tau);
  }
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& q) { return plant_.jacobian(q); }
  Eigen::Matrix4d tip(const Eigen::VectorXd& q) {
    plant_.jacobian(q);
    return plant_.tip().toHomogeneousMatrix();
  }
  // Mean wall time of one aba and one tip Jacobian over n calls each [us] (bench_sim.py).
  py::dict timing(Eigen::VectorXd q, const Eigen::VectorXd& v, const Eigen::VectorXd& tau, long n) {
    using clock = std::chrono::steady_clock;
    double sink = 0.0;  // keeps the calls from being optimised away
    const auto t0 = clock::now();
    for (long i = 0; i < n; ++i) {
      q[0] += 1e-9;
      sink += plant_.aba(q, v, tau)[0];
    }
    const auto t1 = clock::now();
    for (long i = 0; i < n; ++i) {
      q[0] += 1e-9;
      sink += plant_.jacobian(q)(0, 0);
    }
    const auto t2 = clock::now();
    py::dict d;
    d["aba_us"] = std::chrono::duration<double, std::micro>(t1 - t0).count() / n;
    d["jacobian_us"] = std::chrono::duration<double, std::micro>(t2 - t1).count() / n;
    d["sink"] = sink;
    return d;
  }

 private:
  pn::Plant plant_;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "Compiled step loop of planar_ctrl (Pinocchio C++ dynamics, the paper's controllers).";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  py::class_<Simulation>(m, "Simulation")
      .def(py::init<const py::dict&, const py::dict&, const py::dict&, const py::dict&, py::dict,
                    py::dict, const Arr&, const Arr&>(),
           py::arg("plant"), py::arg("env"), py::arg("sim"), py::arg("controller"), py::arg("ref"),
           py::arg("logs"), py::arg("q0"), py::arg("v0"))
      .def("run", &Simulation::run, py::arg("k_end"))
      .def("status", &Simulation::status);
  py::class_<PlantCheck>(m, "Plant")
      .def(py::init<const py::dict&>(), py::arg("plant"))
      .def("aba", &PlantCheck::aba, py::arg("q"), py::arg("v"), py::arg("tau"))
      .def("jacobian", &PlantCheck::jacobian, py::arg("q"))
      .def("tip", &PlantCheck::tip, py::arg("q"))
      .def("timing", &PlantCheck::timing, py::arg("q"), py::arg("v"), py::arg("tau"),
           py::arg("n"));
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

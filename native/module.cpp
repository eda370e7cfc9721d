// Python bindings of the compiled per-tick kernels: mcret._native.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "assemble.hpp"
#include "kinematics.hpp"
#include "qp.hpp"
#include "tasks.hpp"

namespace py = pybind11;
using namespace mcret;

namespace {

using DArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
using BArray = py::array_t<bool, py::array::c_style | py::array::forcecast>;

void check_size(const py::array& a, py::ssize_t n, const char* what) {
  if (a.size() != n) throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(n) + " values");
}

std::vector<Mat3> mats(const DArray& a, py::ssize_t n, const char* what) {
  check_size(a, 9 * n, what);
  std::vector<Mat3> out(n);
  const double* p = a.data();
  for (py::ssize_t i = 0; i < n; ++i)
    out[i] = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(p + 9 * i);
  return out;
}

std::vector<Vec3> vecs(const DArray& a, py::ssize_t n, const char* what) {
  check_size(a, 3 * n, what);
  std::vector<Vec3> out(n);
  const double* p = a.data();
  for (py::ssize_t i = 0; i < n; ++i) out[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return out;
}

std::vector<int> ints(const IArray& a) { return std::vector<int>(a.data(), a.data() + a.size()); }

Tree make_tree(int nq, int nv, const IArray& parent, const IArray& kind, const IArray& iq, const IArray& iv,
               const DArray& place_R, const DArray& place_p, const DArray& axis, const DArray& mass,
               const DArray& lever, const DArray& inertia, const DArray& gravity, const IArray& frame_joint,
               const DArray& frame_R, const DArray& frame_p) {
  Tree t;
  t.nq = nq;
  t.nv = nv;
  const py::ssize_t nj = parent.size(), nf = frame_joint.size();
  for (const py::array* a : {static_cast<const py::array*>(&kind), static_cast<const py::array*>(&iq),
                             static_cast<const py::array*>(&iv), static_cast<const py::array*>(&mass)})
    check_size(*a, nj, "joint arrays");
  t.parent = ints(parent);
  t.kind = ints(kind);
  t.iq = ints(iq);
  t.iv = ints(iv);
  t.place_R = mats(place_R, nj, "place_R");
  t.place_p = vecs(place_p, nj, "place_p");
  t.axis = vecs(axis, nj, "axis");
  t.mass.assign(mass.data(), mass.data() + nj);
  t.lever = vecs(lever, nj, "lever");
  t.inertia = mats(inertia, nj, "inertia");
  check_size(gravity, 3, "gravity");
  t.gravity = Vec3(gravity.data()[0], gravity.data()[1], gravity.data()[2]);
  t.frame_joint = ints(frame_joint);
  t.frame_R = mats(frame_R, nf, "frame_R");
  t.frame_p = vecs(frame_p, nf, "frame_p");
  for (py::ssize_t i = 1; i < nj; ++i) {
    if (t.parent[i] < 0 || t.parent[i] >= i) throw std::invalid_argument("parents must come before children");
    if (t.kind[i] == kFreeFlyer && t.parent[i] != 0) throw std::invalid_argument("a free flyer must be a root");
  }
  for (int f : t.frame_joint)
    if (f < 0 || f >= nj) throw std::invalid_argument("frame on an unknown joint");
  return t;
}

py::array view(const RowMat& m, py::handle owner) {
  return py::array_t<double>({m.rows(), m.cols()}, {m.cols() * static_cast<py::ssize_t>(sizeof(double)),
                                                    static_cast<py::ssize_t>(sizeof(double))},
                             m.data(), owner);
}

// The task table keeps the Python parameter blocks alive while the kernel reads them.
struct PyTaskCost {
  std::shared_ptr<Kinematics> kin;
  TaskCost cost;
  std::vector<DArray> blocks;
  std::vector<TaskRef> refs;
  explicit PyTaskCost(std::shared_ptr<Kinematics> k) : kin(std::move(k)), cost(*kin) {}
};

}  // namespace

PYBIND11_MODULE(_native, m) {
  m.doc() = "Compiled per-tick kernels of mcret (kinematics, task cost, joint bounds, active-set QP step)";

  py::class_<Kinematics, std::shared_ptr<Kinematics>>(m, "Kinematics")
      .def(py::init([](int nq, int nv, const IArray& parent, const IArray& kind, const IArray& iq,
                       const IArray& iv, const DArray& place_R, const DArray& place_p, const DArray& axis,
                       const DArray& mass, const DArray& lever, const DArray& inertia, const DArray& gravity,
                       const IArray& frame_joint, const DArray& frame_R, const DArray& frame_p) {
             return std::make_shared<Kinematics>(make_tree(nq, nv, parent, kind, iq, iv, place_R, place_p, axis,
                                                           mass, lever, inertia, gravity, frame_joint, frame_R,
                                                           frame_p));
           }),
           py::arg("nq"), py::arg("nv"), py::arg("parent"), py::arg("kind"), py::arg("iq"), py::arg("iv"),
           py::arg("place_R"), py::arg("place_p"), py::arg("axis"), py::arg("mass"), py::arg("lever"),
           py::arg("inertia"), py::arg("gravity"), py::arg("frame_joint"), py::arg("frame_R"), py::arg("frame_p"))
      .def("dynamics",
           [](const Kinematics& k, Eigen::Ref<RowMat> M, Eigen::Ref<Vec> N) {
             const int nv = k.tree().nv;
             if (M.rows() != nv || M.cols() != nv || N.size() != nv || M.outerStride() != nv)
               throw std::invalid_argument("dynamics: M (nv, nv) C-contiguous and N (nv,)");
             k.dynamics(M.data(), N.data());
           })
      .def("update",
           [](Kinematics& k, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v) {
             if (q.size() != k.tree().nq || v.size() != k.tree().nv)
               throw std::invalid_argument("q and v must have nq and nv values");
             k.update(q.data(), v.data());
           })
      .def_property_readonly("frame_rot", [](py::object self) {
        return view(self.cast<Kinematics&>().frame_rot, self);
      })
      .def_property_readonly("frame_pos", [](py::object self) {
        return view(self.cast<Kinematics&>().frame_pos, self);
      })
      .def_property_readonly("frame_motion", [](py::object self) {
        return view(self.cast<Kinematics&>().frame_motion, self);
      })
      .def_property_readonly("com_jacobian", [](py::object self) {
        return view(self.cast<Kinematics&>().com_jacobian, self);
      })
      .def("com_terms", [](const Kinematics& k) {
        return py::make_tuple(Vec(k.com), Vec(k.com_vel), Vec(k.com_drift));
      })
      .def_property_readonly("total_mass", [](const Kinematics& k) { return k.total_mass; })
      .def("frame_jacobian",
           [](const Kinematics& k, int f) {
             if (f < 0 || f >= k.nframes()) throw std::out_of_range("frame id");
             RowMat J(6, k.tree().nv);
             k.point_jacobian(k.tree().frame_joint[f], k.frame_pos.row(f).transpose(), J.data());
             return J;
           })
      .def("joint_jacobian",
           [](const Kinematics& k, int j) {
             if (j < 0 || j >= k.njoints()) throw std::out_of_range("joint id");
             RowMat J(6, k.tree().nv);
             k.point_jacobian(j, k.o[j], J.data());
             return J;
           })
      .def("joint_motion",
           [](const Kinematics& k, int j) {
             if (j < 0 || j >= k.njoints()) throw std::out_of_range("joint id");
             Vec out(12);
             out << k.vo[j], k.w[j], k.ao[j], k.alpha[j];
             return out;
           })
      .def("projected_row",
           [](const Kinematics& k, int j, const Eigen::Ref<const Vec>& p, const Eigen::Ref<const Vec>& n) {
             if (j <= 0 || j >= k.njoints() || p.size() != 3 || n.size() != 3)
               throw std::invalid_argument("projected_row: a moving joint, a point and a normal");
             const Vec3 pp = p, nn = n;
             RowMat J(6, k.tree().nv);
             k.point_jacobian(j, pp, J.data());
             Vec row = J.topRows(3).transpose() * nn;
             Vec3 lv, av, la, aa;
             k.point_motion(j, pp, lv, av, la, aa);
             return py::make_tuple(row, nn.dot(lv), nn.dot(la));
           })
      .def("damper_rows",
           [](const Kinematics& k, const IArray& joint1, const DArray& p1, const IArray& joint2, const DArray& p2,
              const DArray& normal) {
             // for each pair of witness points (p1 on joint1's body, p2 on joint2's, joint 0: the fixed world):
             // nᵀ(J₂ − J₁) (nv,), the normal velocity nᵀ(ṗ₂ − ṗ₁) and drift nᵀ(J̇₂ − J̇₁)q̇
             const auto K = joint1.size();
             if (joint2.size() != K || p1.size() != 3 * K || p2.size() != 3 * K || normal.size() != 3 * K)
               throw std::invalid_argument("damper_rows: arrays of inconsistent sizes");
             const int nv = k.tree().nv;
             RowMat rows = RowMat::Zero(K, nv);
             Vec ddot = Vec::Zero(K), drift = Vec::Zero(K);
             RowMat J(6, nv);
             for (py::ssize_t i = 0; i < K; ++i) {
               const Vec3 n = Eigen::Map<const Vec3>(normal.data() + 3 * i);
               const int joints[2] = {joint1.data()[i], joint2.data()[i]};
               const double* points[2] = {p1.data() + 3 * i, p2.data() + 3 * i};
               for (int side = 0; side < 2; ++side) {
                 const int j = joints[side];
                 if (j < 0 || j >= k.njoints()) throw std::out_of_range("damper_rows: joint id");
                 if (j == 0) continue;
                 const double sign = side == 0 ? -1.0 : 1.0;
                 const Vec3 p = Eigen::Map<const Vec3>(points[side]);
                 k.point_jacobian(j, p, J.data());
                 rows.row(i) += sign * (n.transpose() * J.topRows(3));
                 Vec3 lv, av, la, aa;
                 k.point_motion(j, p, lv, av, la, aa);
                 ddot[i] += sign * n.dot(lv);
                 drift[i] += sign * n.dot(la);
               }
             }
             return py::make_tuple(std::move(rows), std::move(ddot), std::move(drift));
           })
      .def("joint_placement", [](const Kinematics& k, int j) {
        if (j < 0 || j >= k.njoints()) throw std::out_of_range("joint id");
        return py::make_tuple(Mat3(k.R[j]), Vec3(k.o[j]));
      });

  py::class_<PyTaskCost>(m, "TaskCost")
      .def(py::init<std::shared_ptr<Kinematics>>())
      .def("set_tasks",
           [](PyTaskCost& c, const py::list& tasks) {
             std::vector<DArray> blocks;
             std::vector<TaskRef> refs;
             for (const py::handle& item : tasks) {
               const auto t = item.cast<py::tuple>();
               DArray block = t[4].cast<DArray>();
               if (!block.writeable() || block.ptr() != t[4].ptr())
                 throw std::invalid_argument("a task's parameter block must be a C-contiguous float64 array");
               blocks.push_back(block);
               refs.push_back({t[0].cast<int>(), t[1].cast<int>(), t[2].cast<int>(), t[3].cast<int>(),
                               blocks.back().data()});
             }
             c.cost.set_tasks(refs);
             c.blocks = std::move(blocks);
             c.refs = std::move(refs);
           })
      .def("compute",
           [](PyTaskCost& c, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v, Eigen::Ref<RowMat> H,
              Eigen::Ref<Vec> g, double regularization) {
             const int nv = c.kin->tree().nv;
             if (H.rows() != nv || H.cols() != nv || g.size() != nv) throw std::invalid_argument("H, g size");
             c.cost.compute(q.data(), v.data(), H.data(), g.data());
             H.diagonal().array() += regularization;
           },
           py::arg("q"), py::arg("v"), py::arg("H"), py::arg("g"), py::arg("regularization") = 0.0)
      .def("rows", [](PyTaskCost& c, int i, const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v) {
        if (i < 0 || i >= static_cast<int>(c.refs.size())) throw std::out_of_range("task index");
        const TaskRef& t = c.refs[i];
        RowMat A(t.dim, c.kin->tree().nv);
        Vec r(t.dim);
        c.cost.rows(t, q.data(), v.data(), A.data(), r.data());
        return py::make_tuple(A, r);
      });

  py::class_<ContactSet>(m, "ContactSet")
      .def(py::init([](const Kinematics& kin, const py::list& contacts) {
             ContactSet set;
             for (const py::handle& item : contacts) {
               const auto t = item.cast<py::tuple>();
               ContactBlock c{t[0].cast<int>(), t[1].cast<RowMat>(), 0.0};
               if (c.frame < 0 || c.frame >= kin.nframes() || c.W_local.rows() != 6)
                 throw std::invalid_argument("ContactSet: a contact needs a frame id and a (6, n) wrench map");
               set.blocks.push_back(std::move(c));
             }
             return set;
           }),
           py::arg("kinematics"), py::arg("contacts"))
      .def("__len__", [](const ContactSet& c) { return c.blocks.size(); });

  m.def("assemble",
        [](const Kinematics& kin, bool dynamic, const Eigen::Ref<const RowMat>& Hqq, const Eigen::Ref<const Vec>& gq,
           const Eigen::Ref<const Vec>& lbq, const Eigen::Ref<const Vec>& ubq, ContactSet& contacts,
           const Eigen::Ref<const Vec>& f_ub, const Eigen::Ref<const Vec>& v, double contact_gain,
           const Eigen::Ref<const RowMat>& M, const Eigen::Ref<const Vec>& N, const Eigen::Ref<const RowMat>& Jd,
           const Eigen::Ref<const Vec>& d_lower, const Eigen::Ref<const Vec>& tau_max, double force_reg,
           double rate_reg, const Eigen::Ref<const Vec>& last_f) {
          const int nv = kin.tree().nv;
          if (Hqq.rows() != nv || Hqq.cols() != nv || gq.size() != nv || lbq.size() != nv || ubq.size() != nv ||
              v.size() != nv || Jd.cols() != nv || Jd.rows() != d_lower.size() ||
              f_ub.size() != static_cast<Eigen::Index>(contacts.blocks.size()))
            throw std::invalid_argument("assemble: arrays of inconsistent sizes");
          if (dynamic && (M.rows() != nv || M.cols() != nv || N.size() != nv || tau_max.size() != nv - 6))
            throw std::invalid_argument("assemble: M, N or tau_max of the wrong size");
          for (size_t i = 0; i < contacts.blocks.size(); ++i) contacts.blocks[i].f_ub = f_ub[i];
          Assembled a = assemble(kin, dynamic, Hqq, gq, lbq, ubq, contacts.blocks, v.data(), contact_gain, M, N, Jd,
                                 d_lower, tau_max, force_reg, rate_reg, last_f);
          return py::make_tuple(std::move(a.H), std::move(a.g), std::move(a.A), std::move(a.b), std::move(a.C),
                                std::move(a.l), std::move(a.u), std::move(a.lb), std::move(a.ub), std::move(a.JtW),
                                std::move(a.W));
        });

  m.def("pair_bounds",
        [](const Kinematics& kin, const IArray& joint1, const DArray& c1, const IArray& joint2, const DArray& c2,
           const DArray& r, const DArray& box_RT, const DArray& half, const BArray& usable,
           Eigen::Ref<Vec> out) {
          const auto n = joint1.size();
          if (joint2.size() != n || c1.size() != 3 * n || c2.size() != 3 * n || r.size() != n ||
              box_RT.size() != 9 * n || half.size() != 3 * n || usable.size() != n || out.size() != n)
            throw std::invalid_argument("pair_bounds: arrays of inconsistent sizes");
          for (py::ssize_t k = 0; k < n; ++k) {
            const int j1 = joint1.data()[k], j2 = joint2.data()[k];
            if (usable.data()[k] && (j1 <= 0 || j1 >= kin.njoints() || j2 >= kin.njoints()))
              throw std::invalid_argument("pair_bounds: joint id out of range");
          }
          pair_bounds(kin, static_cast<int>(n), joint1.data(), c1.data(), joint2.data(), c2.data(), r.data(),
                      box_RT.data(), half.data(), usable.data(), out.data());
        });

  m.def("torques",
        [](const Eigen::Ref<const RowMat>& M, const Eigen::Ref<const Vec>& N, const Eigen::Ref<const RowMat>& JtW,
           const Eigen::Ref<const Vec>& qdd, const Eigen::Ref<const Vec>& f) {
          const auto nv = qdd.size();
          if (M.rows() != nv || M.cols() != nv || N.size() != nv || JtW.rows() != nv || JtW.cols() != f.size())
            throw std::invalid_argument("torques: arrays of inconsistent sizes");
          // u = (M q̈ + N − Jᵀ W f) on the actuated rows, M from its upper triangle
          Vec tau = (M.selfadjointView<Eigen::Upper>() * qdd + N - JtW * f).tail(nv - 6);
          return tau;
        });

  m.def("convex_hull_2d", [](const DArray& points) {
    // counter-clockwise hull vertices of 2-D points (n, ≥2 columns: x, y first), by Andrew's monotone chain;
    // collinear points are dropped; fewer than 3 vertices or no area is an error (ValueError)
    if (points.ndim() != 2 || points.shape(1) < 2) throw std::invalid_argument("points must be (n, 2 or 3)");
    const auto n = points.shape(0), cols = points.shape(1);
    std::vector<std::pair<double, double>> p(n);
    for (py::ssize_t i = 0; i < n; ++i) p[i] = {points.data()[i * cols], points.data()[i * cols + 1]};
    std::sort(p.begin(), p.end());
    p.erase(std::unique(p.begin(), p.end()), p.end());
    auto cross = [](const std::pair<double, double>& o, const std::pair<double, double>& a,
                    const std::pair<double, double>& b) {
      return (a.first - o.first) * (b.second - o.second) - (a.second - o.second) * (b.first - o.first);
    };
    std::vector<std::pair<double, double>> h(2 * p.size());
    size_t k = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
      h[k++] = p[i];
    }
    for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
      while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
      h[k++] = p[i];
    }
    if (k > 0) --k;  // the last point repeats the first
    double area = 0.0;
    for (size_t i = 0; i < k; ++i) {
      const auto& a = h[i];
      const auto& b = h[(i + 1) % k];
      area += a.first * b.second - b.first * a.second;
    }
    if (k < 3 || !(0.5 * area > 1e-12)) throw py::value_error("the contact points do not span an area");
    RowMat out(k, 2);
    for (size_t i = 0; i < k; ++i) out.row(i) << h[i].first, h[i].second;
    return out;
  });

  m.def("signed_margin", [](const DArray& point, const DArray& vertices) {
    // distance from a 2-D point to a counter-clockwise polygon's boundary: > 0 inside, < 0 outside
    if (point.size() < 2 || vertices.ndim() != 2 || vertices.shape(1) != 2 || vertices.shape(0) < 1)
      throw std::invalid_argument("signed_margin: a point and (k, 2) vertices");
    const double px = point.data()[0], py = point.data()[1];
    const auto k = vertices.shape(0);
    const double* v = vertices.data();
    double inside_min = std::numeric_limits<double>::infinity(), outside_min = inside_min;
    bool inside = true;
    for (py::ssize_t i = 0; i < k; ++i) {
      const double ax = v[2 * i], ay = v[2 * i + 1];
      const double bx = v[2 * ((i + 1) % k)], by = v[2 * ((i + 1) % k) + 1];
      const double ex = bx - ax, ey = by - ay;
      const double len2 = ex * ex + ey * ey, len = std::sqrt(len2);
      const double side = (ex * (py - ay) - ey * (px - ax)) / len;  // > 0 on the interior side
      if (side < 0) inside = false;
      inside_min = std::min(inside_min, side);
      const double t = std::max(0.0, std::min(1.0, ((px - ax) * ex + (py - ay) * ey) / len2));
      const double dx = ax + t * ex - px, dy = ay + t * ey - py;
      outside_min = std::min(outside_min, std::sqrt(dx * dx + dy * dy));
    }
    return inside ? inside_min : -outside_min;
  });

  m.def("joint_acceleration_bounds",
        [](const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v, const Eigen::Ref<const Vec>& q_min,
           const Eigen::Ref<const Vec>& q_max, const Eigen::Ref<const Vec>& v_max, double dt,
           std::optional<Eigen::Ref<const Vec>> stop, Eigen::Ref<Vec> lower, Eigen::Ref<Vec> upper) {
          const auto n = q.size();
          if (v.size() != n || q_min.size() != n || q_max.size() != n || v_max.size() != n || lower.size() != n ||
              upper.size() != n || (stop && stop->size() != n))
            throw std::invalid_argument("joint arrays of different sizes");
          joint_acceleration_bounds(static_cast<int>(n), q.data(), v.data(), q_min.data(), q_max.data(),
                                    v_max.data(), dt, stop ? stop->data() : nullptr, lower.data(), upper.data());
        });

  m.def("solve_on_active_set",
        [](const Eigen::Ref<const RowMat>& H, const Eigen::Ref<const Vec>& g, const Eigen::Ref<const RowMat>& A,
           const Eigen::Ref<const Vec>& b, const Eigen::Ref<const RowMat>& C, const Eigen::Ref<const Vec>& l,
           const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& lb, const Eigen::Ref<const Vec>& ub,
           const BArray& rows_lower, const BArray& rows_upper, const BArray& box_lower, const BArray& box_upper,
           int k, double tol) -> py::object {
          const auto n = g.size();
          if (H.rows() != n || H.cols() != n || A.cols() != n || C.cols() != n || b.size() != A.rows() ||
              l.size() != C.rows() || u.size() != C.rows() || lb.size() != n || ub.size() != n ||
              rows_lower.size() != C.rows() || rows_upper.size() != C.rows() || box_lower.size() != n ||
              box_upper.size() != n || k < 0 || k > n)
            throw std::invalid_argument("QP arrays of inconsistent sizes");
          ActiveSetResult r;
          {
            py::gil_scoped_release release;
            r = solve_on_active_set(H, g, A, b, C, l, u, lb, ub,
                                    reinterpret_cast<const uint8_t*>(rows_lower.data()),
                                    reinterpret_cast<const uint8_t*>(rows_upper.data()),
                                    reinterpret_cast<const uint8_t*>(box_lower.data()),
                                    reinterpret_cast<const uint8_t*>(box_upper.data()), k, tol);
          }
          if (!r.ok) return py::none();
          return py::make_tuple(r.x, r.y, r.z);
        });
}

#include "tasks.hpp"

#include <cmath>
#include <stdexcept>

namespace mcret {

namespace {

using Mat3R = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// τ̈ᵈ − drift, scaled by √(wω): the right-hand side of the task's rows (error clipped to max_error).
void weighted_rhs(const TaskRef& t, const double* e_in, const double* vel, const double* drift, double* s,
                  double* r) {
  const int d = t.dim;
  const double* p = t.params;
  const double weight = p[0], max_error = p[1];
  const double *K = p + 2, *D = p + 2 + d, *om = p + 2 + 2 * d, *vref = p + 2 + 3 * d, *aref = p + 2 + 4 * d;
  double scale = 1.0;
  if (std::isfinite(max_error)) {
    double n2 = 0.0;
    for (int i = 0; i < d; ++i) n2 += e_in[i] * e_in[i];
    const double norm = std::sqrt(n2);
    if (norm > max_error) scale = max_error / norm;
  }
  for (int i = 0; i < d; ++i) {
    s[i] = std::sqrt(weight * om[i]);
    const double desired = aref[i] + D[i] * (vref[i] - vel[i]) + K[i] * e_in[i] * scale;
    r[i] = s[i] * (desired - drift[i]);
  }
}

Vec3 vec3(const double* a) { return Vec3(a[0], a[1], a[2]); }
Eigen::Map<Vec3> m3(double* a) { return Eigen::Map<Vec3>(a); }
Eigen::Map<Eigen::Vector2d> m2(double* a) { return Eigen::Map<Eigen::Vector2d>(a); }

}  // namespace

void TaskCost::set_tasks(std::vector<TaskRef> tasks) {
  for (const TaskRef& t : tasks)
    if (t.kind < kPosition || t.kind > kPosture) throw std::invalid_argument("unknown task kind");
  tasks_ = std::move(tasks);
  int rows = 0;
  for (const TaskRef& t : tasks_)
    if (t.kind != kPosture) rows += t.dim;
  const int nv = kin_.tree().nv;
  A_.setZero(rows, nv);
  r_.setZero(rows);
  J6a_.setZero(6, nv);
  J6b_.setZero(6, nv);
}

void TaskCost::terms(const TaskRef& t, const double* v, double* J, double* e, double* vel, double* drift) {
  const Kinematics& k = kin_;
  const int nv = k.tree().nv;
  const double* target = t.params + 2 + 5 * t.dim;
  Eigen::Map<RowMat> Jm(J, t.dim, nv);
  Eigen::Map<const Vec> vv(v, nv);
  const int fa = t.frame_a;
  auto pos = [&](int f) { return Vec3(k.frame_pos.row(f).transpose()); };
  auto rot = [&](int f) { return Mat3(Eigen::Map<const Mat3R>(k.frame_rot.row(f).data())); };
  auto motion = [&](int f, int block) { return vec3(k.frame_motion.row(f).data() + 3 * block); };
  auto frame_jac = [&](int f, RowMat& out) { k.point_jacobian(k.tree().frame_joint[f], pos(f), out.data()); };
  switch (t.kind) {
    case kPosition: {
      frame_jac(fa, J6a_);
      Jm = J6a_.topRows(3);
      m3(e) = vec3(target) - pos(fa);
      m3(vel) = motion(fa, 0);
      m3(drift) = motion(fa, 2);
      return;
    }
    case kRelativePosition: {
      const int fb = t.frame_b;
      frame_jac(fa, J6a_);
      frame_jac(fb, J6b_);
      const Mat3 Rb = rot(fb);
      const Vec3 d = pos(fa) - pos(fb);
      Mat3 S;
      S << 0.0, -d.z(), d.y(), d.z(), 0.0, -d.x(), -d.y(), d.x(), 0.0;
      Jm = Rb.transpose() * (J6a_.topRows(3) - J6b_.topRows(3) + S * J6b_.bottomRows(3));
      m3(e) = vec3(target) - Rb.transpose() * d;
      m3(vel) = Jm * vv;
      const Vec3 wb = motion(fb, 1), alpha = motion(fb, 3);
      const Vec3 dv = motion(fa, 0) - motion(fb, 0);
      const Vec3 y = dv - wb.cross(d);
      m3(drift) =
          Rb.transpose() * (motion(fa, 2) - motion(fb, 2) - alpha.cross(d) - wb.cross(dv) - wb.cross(y));
      return;
    }
    case kOrientation: {
      frame_jac(fa, J6a_);
      Jm = J6a_.bottomRows(3);
      const Mat3 T = Eigen::Map<const Mat3R>(target);
      m3(e) = log3(T * rot(fa).transpose());
      m3(vel) = motion(fa, 1);
      m3(drift) = motion(fa, 3);
      return;
    }
    case kNormal: {
      const double* extra = target;  // no target: m (3) then the tangent basis T (2 × 3)
      const Vec3 m = vec3(extra);
      const Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> T(extra + 3);
      frame_jac(fa, J6a_);
      Jm = T * J6a_.bottomRows(3);
      const Vec3 n = rot(fa).col(2);
      const Vec3 axis = n.cross(m);
      const double s = axis.norm();
      const double theta = std::atan2(s, n.dot(m));
      if (s < 1e-12) {
        e[0] = theta;
        e[1] = 0.0;
      } else {
        m2(e) = T * axis * (theta / s);
      }
      m2(vel) = T * motion(fa, 1);
      m2(drift) = T * motion(fa, 3);
      return;
    }
    case kDirection: {
      const int fb = t.frame_b;
      const Vec3 d = pos(fb) - pos(fa);
      const double L = d.norm();
      const Vec3 u = d / L;
      const Mat3 P = Mat3::Identity() - u * u.transpose();
      frame_jac(fa, J6a_);
      frame_jac(fb, J6b_);
      Jm = P * (J6b_.topRows(3) - J6a_.topRows(3)) / L;
      m3(e) = vec3(target) - u;
      m3(vel) = Jm * vv;
      const Vec3 dd = motion(fb, 0) - motion(fa, 0);
      const Vec3 ad = motion(fb, 2) - motion(fa, 2);
      const Vec3 du = P * dd / L;
      const double ud = u.dot(dd);
      m3(drift) = P * ad / L - (du * ud + u * du.dot(dd)) / L - du * ud / L;
      return;
    }
    case kCoM: {
      const int n = t.dim;
      Jm = k.com_jacobian.topRows(n);
      for (int i = 0; i < n; ++i) {
        e[i] = target[i] - k.com[i];
        vel[i] = k.com_vel[i];
        drift[i] = k.com_drift[i];
      }
      return;
    }
    default:
      throw std::invalid_argument("task kind without rows");
  }
}

void TaskCost::rows(const TaskRef& t, const double* q, const double* v, double* A, double* r) {
  const int nv = kin_.tree().nv;
  const int d = t.dim;
  std::vector<double> e(d), vel(d), drift(d), s(d);
  Eigen::Map<RowMat> Am(A, d, nv);
  if (t.kind == kPosture) {
    const double* target = t.params + 2 + 5 * d;
    for (int i = 0; i < d; ++i) {
      e[i] = target[i] - q[7 + i];
      vel[i] = v[6 + i];
      drift[i] = 0.0;
    }
    weighted_rhs(t, e.data(), vel.data(), drift.data(), s.data(), r);
    Am.setZero();
    for (int i = 0; i < d; ++i) Am(i, 6 + i) = s[i];
    return;
  }
  terms(t, v, A, e.data(), vel.data(), drift.data());
  weighted_rhs(t, e.data(), vel.data(), drift.data(), s.data(), r);
  for (int i = 0; i < d; ++i) Am.row(i) *= s[i];
}

void TaskCost::compute(const double* q, const double* v, double* H, double* g) {
  const int nv = kin_.tree().nv;
  Eigen::Map<RowMat> Hm(H, nv, nv);
  Eigen::Map<Vec> gm(g, nv);
  double e[9], vel[9], drift[9], s[9];
  std::vector<double> ep, velp, driftp, sp, rp;
  int row = 0;
  for (const TaskRef& t : tasks_) {
    if (t.kind == kPosture) continue;
    double* J = A_.row(row).data();
    terms(t, v, J, e, vel, drift);
    weighted_rhs(t, e, vel, drift, s, r_.data() + row);
    for (int i = 0; i < t.dim; ++i) A_.row(row + i) *= s[i];
    row += t.dim;
  }
  Hm.setZero();
  if (row) {
    Hm.noalias() = A_.transpose() * A_;
    gm.noalias() = -(A_.transpose() * r_);
  } else {
    gm.setZero();
  }
  for (const TaskRef& t : tasks_) {
    if (t.kind != kPosture) continue;
    const int d = t.dim;
    ep.resize(d);
    velp.resize(d);
    driftp.assign(d, 0.0);
    sp.resize(d);
    rp.resize(d);
    const double* target = t.params + 2 + 5 * d;
    for (int i = 0; i < d; ++i) {
      ep[i] = target[i] - q[7 + i];
      velp[i] = v[6 + i];
    }
    weighted_rhs(t, ep.data(), velp.data(), driftp.data(), sp.data(), rp.data());
    for (int i = 0; i < d; ++i) {  // J = [0 I]: w ω on the diagonal, −√(wω) r on g
      Hm(6 + i, 6 + i) += sp[i] * sp[i];
      gm[6 + i] -= sp[i] * rp[i];
    }
  }
}

}  // namespace mcret

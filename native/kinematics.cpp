#include "kinematics.hpp"

#include <cmath>

namespace mcret {

namespace {

Mat3 skew(const Vec3& a) {
  Mat3 S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

Mat3 axis_rotation(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

}  // namespace

Kinematics::Kinematics(Tree tree) : tree_(std::move(tree)) {
  const int nj = njoints();
  R.assign(nj, Mat3::Identity());
  o.assign(nj, Vec3::Zero());
  w.assign(nj, Vec3::Zero());
  vo.assign(nj, Vec3::Zero());
  alpha.assign(nj, Vec3::Zero());
  ao.assign(nj, Vec3::Zero());
  z_.assign(nj, Vec3::Zero());
  sub_mass_.assign(nj, 0.0);
  sub_moment_.assign(nj, Vec3::Zero());
  frame_rot.setZero(nframes(), 9);
  frame_pos.setZero(nframes(), 3);
  frame_motion.setZero(nframes(), 12);
  com_jacobian.setZero(3, tree_.nv);
  total_mass = 0.0;
  for (int i = 1; i < nj; ++i) total_mass += tree_.mass[i];
}

void Kinematics::update(const double* q, const double* v) {
  const int nj = njoints();
  for (int i = 1; i < nj; ++i) {
    const int p = tree_.parent[i];
    const Mat3 Rp_place = R[p] * tree_.place_R[i];
    const Vec3 origin = o[p] + R[p] * tree_.place_p[i];
    if (tree_.kind[i] == kFreeFlyer) {  // the root: its parent is the fixed world
      const double* qi = q + tree_.iq[i];
      const double* vi = v + tree_.iv[i];
      const Eigen::Quaterniond quat(qi[6], qi[3], qi[4], qi[5]);  // Pinocchio stores (x, y, z, w)
      R[i] = Rp_place * quat.normalized().toRotationMatrix();
      o[i] = origin + Rp_place * Vec3(qi[0], qi[1], qi[2]);
      w[i] = R[i] * Vec3(vi[3], vi[4], vi[5]);
      vo[i] = R[i] * Vec3(vi[0], vi[1], vi[2]);
      alpha[i].setZero();
      ao[i] = w[i].cross(vo[i]);  // the body-frame velocity is constant at zero acceleration
      continue;
    }
    const double qd = v[tree_.iv[i]];
    R[i] = Rp_place * axis_rotation(tree_.axis[i], q[tree_.iq[i]]);
    o[i] = origin;
    z_[i] = Rp_place * tree_.axis[i];
    const Vec3 r = o[i] - o[p];
    w[i] = w[p] + z_[i] * qd;
    vo[i] = vo[p] + w[p].cross(r);
    alpha[i] = alpha[p] + w[p].cross(z_[i]) * qd;
    ao[i] = ao[p] + alpha[p].cross(r) + w[p].cross(w[p].cross(r));
  }
  for (int f = 0; f < nframes(); ++f) {
    const int j = tree_.frame_joint[f];
    const Mat3 Rf = R[j] * tree_.frame_R[f];
    const Vec3 pf = o[j] + R[j] * tree_.frame_p[f];
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(frame_rot.row(f).data()) = Rf;
    frame_pos.row(f) = pf.transpose();
    Vec3 lv, av, la, aa;
    point_motion(j, pf, lv, av, la, aa);
    frame_motion.block<1, 3>(f, 0) = lv.transpose();
    frame_motion.block<1, 3>(f, 3) = av.transpose();
    frame_motion.block<1, 3>(f, 6) = la.transpose();
    frame_motion.block<1, 3>(f, 9) = aa.transpose();
  }
  // centre of mass: subtree masses and first moments, then the Jacobian column of each joint
  com_vel.setZero();
  com_drift.setZero();
  for (int i = nj - 1; i >= 1; --i) {
    const Vec3 c = o[i] + R[i] * tree_.lever[i];
    sub_mass_[i] += tree_.mass[i];
    sub_moment_[i] += tree_.mass[i] * c;
    Vec3 lv, av, la, aa;
    point_motion(i, c, lv, av, la, aa);
    com_vel += tree_.mass[i] * lv;
    com_drift += tree_.mass[i] * la;
    const int p = tree_.parent[i];  // children come after their parent: the subtree of i is complete here
    sub_mass_[p] += sub_mass_[i];
    sub_moment_[p] += sub_moment_[i];
  }
  const Vec3 moment = sub_moment_[0];  // every root's subtree
  const double inv_m = total_mass > 0.0 ? 1.0 / total_mass : 0.0;
  com = moment * inv_m;
  com_vel *= inv_m;
  com_drift *= inv_m;
  com_jacobian.setZero();
  for (int i = 1; i < nj; ++i) {
    const Vec3 rel = sub_moment_[i] - sub_mass_[i] * o[i];  // Σ m (c − o_i) over the subtree
    const int c0 = tree_.iv[i];
    if (tree_.kind[i] == kFreeFlyer) {
      com_jacobian.block<3, 3>(0, c0) = R[i] * (sub_mass_[i] * inv_m);
      com_jacobian.block<3, 3>(0, c0 + 3) = -skew(rel) * R[i] * inv_m;
    } else {
      com_jacobian.col(c0) = z_[i].cross(rel) * inv_m;
    }
  }
  // the subtree sums are rebuilt at every update
  std::fill(sub_mass_.begin(), sub_mass_.end(), 0.0);
  std::fill(sub_moment_.begin(), sub_moment_.end(), Vec3::Zero());
}

void Kinematics::point_motion(int joint, const Vec3& p, Vec3& lin_v, Vec3& ang_v, Vec3& lin_a,
                              Vec3& ang_a) const {
  const Vec3 r = p - o[joint];
  lin_v = vo[joint] + w[joint].cross(r);
  ang_v = w[joint];
  lin_a = ao[joint] + alpha[joint].cross(r) + w[joint].cross(w[joint].cross(r));
  ang_a = alpha[joint];
}

void Kinematics::point_jacobian(int joint, const Vec3& p, double* J) const {
  const int nv = tree_.nv;
  Eigen::Map<RowMat> out(J, 6, nv);
  out.setZero();
  for (int k = joint; k > 0; k = tree_.parent[k]) {
    const int c = tree_.iv[k];
    if (tree_.kind[k] == kFreeFlyer) {
      out.block<3, 3>(0, c) = R[k];
      out.block<3, 3>(0, c + 3) = -skew(p - o[k]) * R[k];
      out.block<3, 3>(3, c + 3) = R[k];
    } else {
      out.block<3, 1>(0, c) = z_[k].cross(p - o[k]);
      out.block<3, 1>(3, c) = z_[k];
    }
  }
}

void Kinematics::add_point_jacobian_linear(int joint, const Vec3& p, double factor, double* J) const {
  const int nv = tree_.nv;
  Eigen::Map<RowMat> out(J, 3, nv);
  for (int k = joint; k > 0; k = tree_.parent[k]) {
    const int c = tree_.iv[k];
    if (tree_.kind[k] == kFreeFlyer) {
      out.block<3, 3>(0, c) += factor * R[k];
      out.block<3, 3>(0, c + 3) -= factor * skew(p - o[k]) * R[k];
    } else {
      out.col(c) += factor * z_[k].cross(p - o[k]);
    }
  }
}

void Kinematics::dynamics(double* Mout, double* Nout) const {
  const int nj = njoints(), nv = tree_.nv;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  Eigen::Map<RowMat> M(Mout, nv, nv);
  Eigen::Map<Vec> N(Nout, nv);
  M.setZero();
  // body i's spatial inertia at the world origin (motion (v_O, ω) → momentum (p, L_O)), summed over subtrees;
  // the body's force (f, n_O) at zero joint acceleration, summed likewise
  std::vector<Mat6> Ic(nj, Mat6::Zero());
  std::vector<Vec6> F(nj, Vec6::Zero());
  for (int i = 1; i < nj; ++i) {
    const double m = tree_.mass[i];
    const Vec3 c = o[i] + R[i] * tree_.lever[i];
    const Mat3 Iw = R[i] * tree_.inertia[i] * R[i].transpose();
    const Mat3 C = skew(c);
    Ic[i].topLeftCorner<3, 3>() = m * Mat3::Identity();
    Ic[i].topRightCorner<3, 3>() = -m * C;
    Ic[i].bottomLeftCorner<3, 3>() = m * C;
    Ic[i].bottomRightCorner<3, 3>() = Iw - m * C * C;
    Vec3 lv, av, la, aa;
    point_motion(i, c, lv, av, la, aa);
    const Vec3 f = m * (la - tree_.gravity);
    const Vec3 n_c = Iw * alpha[i] + w[i].cross(Iw * w[i]);
    F[i].head<3>() = f;
    F[i].tail<3>() = n_c + c.cross(f);
  }
  for (int i = nj - 1; i >= 1; --i) {
    const int p = tree_.parent[i];
    if (p > 0) {
      Ic[p] += Ic[i];
      F[p] += F[i];
    }
  }
  // motion subspace of each joint at the world origin: a 6-vector (revolute) or 6 × 6 (the free-flyer root)
  std::vector<Vec6> s1(nj, Vec6::Zero());
  Mat6 S_root = Mat6::Zero();
  for (int i = 1; i < nj; ++i) {
    if (tree_.kind[i] == kFreeFlyer) {
      S_root.topLeftCorner<3, 3>() = R[i];
      S_root.topRightCorner<3, 3>() = skew(o[i]) * R[i];
      S_root.bottomRightCorner<3, 3>() = R[i];
    } else {
      s1[i] << o[i].cross(z_[i]), z_[i];
    }
  }
  for (int i = 1; i < nj; ++i) {
    const int ci = tree_.iv[i];
    if (tree_.kind[i] == kFreeFlyer) {  // a root: no ancestor
      const Mat6 Fi = Ic[i] * S_root;
      N.segment<6>(ci) = S_root.transpose() * F[i];
      M.block<6, 6>(ci, ci) = S_root.transpose() * Fi;
      continue;
    }
    const Vec6 Fi = Ic[i] * s1[i];
    N[ci] = s1[i].dot(F[i]);
    for (int j = i; j > 0; j = tree_.parent[j]) {
      const int cj = tree_.iv[j];
      if (tree_.kind[j] == kFreeFlyer) {
        const Vec6 col = S_root.transpose() * Fi;
        M.block<6, 1>(cj, ci) = col;
        M.block<1, 6>(ci, cj) = col.transpose();
      } else {
        M(cj, ci) = M(ci, cj) = s1[j].dot(Fi);
      }
    }
  }
}

Vec3 log3(const Mat3& Rm) {
  const Vec3 s(Rm(2, 1) - Rm(1, 2), Rm(0, 2) - Rm(2, 0), Rm(1, 0) - Rm(0, 1));  // 2 sin θ · axis
  const double c = std::max(-1.0, std::min(1.0, 0.5 * (Rm.trace() - 1.0)));
  const double sin_t = 0.5 * s.norm();
  const double theta = std::atan2(sin_t, c);
  if (theta < 1e-4) return 0.5 * (1.0 + theta * theta / 6.0) * s;
  if (theta < M_PI - 1e-3) return (0.5 * theta / sin_t) * s;
  // near π: the axis from the symmetric part R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ, its sign from s
  const double one_minus_c = 1.0 - c;
  Vec3 a;
  int k = 0;
  Rm.diagonal().maxCoeff(&k);
  a[k] = std::sqrt(std::max(0.0, (Rm(k, k) - c) / one_minus_c));
  for (int i = 0; i < 3; ++i)
    if (i != k) a[i] = 0.5 * (Rm(i, k) + Rm(k, i)) / (one_minus_c * a[k]);
  a.normalize();
  if (a.dot(s) < 0.0) a = -a;
  return theta * a;
}

}  // namespace mcret

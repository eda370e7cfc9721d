#include "assemble.hpp"

#include <cmath>
#include <limits>

namespace mcret {

Assembled assemble(const Kinematics& kin, bool dynamic, const Eigen::Ref<const RowMat>& Hqq,
                   const Eigen::Ref<const Vec>& gq, const Eigen::Ref<const Vec>& lbq, const Eigen::Ref<const Vec>& ubq,
                   const std::vector<ContactBlock>& contacts, const double* v, double contact_gain,
                   const Eigen::Ref<const RowMat>& M, const Eigen::Ref<const Vec>& N,
                   const Eigen::Ref<const RowMat>& Jd, const Eigen::Ref<const Vec>& d_lower,
                   const Eigen::Ref<const Vec>& tau_max, double force_reg, double rate_reg,
                   const Eigen::Ref<const Vec>& last_f) {
  const int nv = kin.tree().nv;
  const int nc = static_cast<int>(contacts.size());
  int nf = 0;
  if (dynamic)
    for (const ContactBlock& c : contacts) nf += static_cast<int>(c.W_local.cols());
  const int n = nv + nf;
  const int n_dyn = dynamic ? 6 : 0;
  const int na = dynamic ? nv - 6 : 0;
  const int n_coll = static_cast<int>(Jd.rows());
  const double inf = std::numeric_limits<double>::infinity();
  Assembled out;
  out.H.setZero(n, n);
  out.H.topLeftCorner(nv, nv) = Hqq;
  out.g.setZero(n);
  out.g.head(nv) = gq;
  out.lb.resize(n);
  out.ub.resize(n);
  out.lb.head(nv) = lbq;
  out.ub.head(nv) = ubq;
  out.A.setZero(n_dyn + 6 * nc, n);
  out.b.resize(n_dyn + 6 * nc);
  out.C.setZero(na + n_coll, n);
  out.l.resize(na + n_coll);
  out.u.resize(na + n_coll);
  out.JtW.setZero(nv, nf);
  out.W.setZero(6, nf);
  const Eigen::Map<const Vec> vv(v, nv);
  RowMat J(6, nv);
  int col = 0;
  for (int i = 0; i < nc; ++i) {  // non-sliding contacts (3), stabilised: J q̈ = −J̇q̇ − γ J q̇
    const ContactBlock& c = contacts[i];
    const int f = c.frame;
    kin.point_jacobian(kin.tree().frame_joint[f], kin.frame_pos.row(f).transpose(), J.data());
    out.A.block(n_dyn + 6 * i, 0, 6, nv) = J;
    const auto drift = kin.frame_motion.row(f).segment<6>(6).transpose();
    out.b.segment<6>(n_dyn + 6 * i) = -drift - contact_gain * (J * vv);
    if (!dynamic) continue;
    const int k = static_cast<int>(c.W_local.cols());
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(kin.frame_rot.row(f).data());
    out.W.block(0, col, 3, k) = R * c.W_local.topRows(3);
    out.W.block(3, col, 3, k) = R * c.W_local.bottomRows(3);
    out.JtW.middleCols(col, k).noalias() = J.transpose() * out.W.middleCols(col, k);
    out.lb.segment(nv + col, k).setZero();
    out.ub.segment(nv + col, k).setConstant(c.f_ub);
    col += k;
  }
  if (dynamic) {
    out.H.diagonal().tail(nf).setConstant(force_reg);
    if (rate_reg > 0.0 && last_f.size() == nf) {
      out.H.diagonal().tail(nf).array() += rate_reg;
      out.g.tail(nf) -= rate_reg * last_f;
    }
    // M holds its upper triangle (as Pinocchio's crba leaves it): rows read through the symmetric view
    const RowMat Ms = M.selfadjointView<Eigen::Upper>();
    out.A.topLeftCorner(6, nv) = Ms.topRows(6);
    out.A.block(0, nv, 6, nf) = -out.JtW.topRows(6);
    out.b.head(6) = -N.head(6);
    out.C.topLeftCorner(na, nv) = Ms.bottomRows(na);
    out.C.block(0, nv, na, nf) = -out.JtW.bottomRows(na);
    out.l.head(na) = -tau_max - N.tail(na);
    out.u.head(na) = tau_max - N.tail(na);
  }
  if (n_coll) {
    out.C.block(na, 0, n_coll, nv) = Jd;
    out.l.tail(n_coll) = d_lower;
    out.u.tail(n_coll).setConstant(inf);
  }
  return out;
}

void pair_bounds(const Kinematics& kin, int n, const int* joint1, const double* c1, const int* joint2,
                 const double* c2, const double* r, const double* box_RT, const double* half, const bool* usable,
                 double* out) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    if (!usable[k]) {
      out[k] = -inf;
      continue;
    }
    const int j1 = joint1[k];
    const Vec3 p1 = kin.o[j1] + kin.R[j1] * Eigen::Map<const Vec3>(c1 + 3 * k);
    if (joint2[k] >= 0) {
      const int j2 = joint2[k];
      const Vec3 p2 = kin.o[j2] + kin.R[j2] * Eigen::Map<const Vec3>(c2 + 3 * k);
      out[k] = (p1 - p2).norm() - r[k];
    } else {
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> RT(box_RT + 9 * k);
      const Vec3 local = RT * (p1 - Eigen::Map<const Vec3>(c2 + 3 * k));
      const Eigen::Map<const Vec3> h(half + 3 * k);
      const Vec3 gap = local - local.cwiseMax(-h).cwiseMin(h);
      out[k] = gap.norm() - r[k];
    }
  }
}

}  // namespace mcret

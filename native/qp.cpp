#include "qp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace mcret {

namespace {

double stoppable_upper(double gap, double v, double stop, double dt) {
  const double b = dt * (2.0 * v + stop * dt);
  const double c = v * v - 2.0 * stop * (gap - v * dt);
  const double disc = b * b - 4.0 * dt * dt * c;
  if (!(disc >= 0.0)) return -stop;
  const double root = (-b + std::sqrt(disc)) / (2.0 * dt * dt);
  return std::max(root, -stop);
}

}  // namespace

void joint_acceleration_bounds(int n, const double* q, const double* v, const double* q_min, const double* q_max,
                               const double* v_max, double dt, const double* stop, double* lower, double* upper) {
  const double h = 0.5 * dt * dt;
  for (int i = 0; i < n; ++i) {
    double lo_pos = (q_min[i] - q[i] - v[i] * dt) / h;
    double hi_pos = (q_max[i] - q[i] - v[i] * dt) / h;
    if (stop != nullptr && q[i] <= q_max[i] && q[i] >= q_min[i]) {
      hi_pos = stoppable_upper(q_max[i] - q[i], v[i], stop[i], dt);
      lo_pos = -stoppable_upper(q[i] - q_min[i], -v[i], stop[i], dt);
    }
    const double lo_vel = (-v_max[i] - v[i]) / dt;
    const double hi_vel = (v_max[i] - v[i]) / dt;
    double lo = std::max(lo_pos, lo_vel);
    double up = std::min(hi_pos, hi_vel);
    if (lo > up) {  // outside the range: the velocity side that brings the joint back wins
      if (q[i] + v[i] * dt > q_max[i]) {
        lo = up = std::max(hi_pos, lo_vel);
      } else {
        lo = up = std::min(lo_pos, hi_vel);
      }
    }
    lower[i] = lo;
    upper[i] = up;
  }
}

namespace {

// Cholesky factor L Lᵀ of a small dense matrix, unblocked (Eigen's blocked LLT costs more below ~100 rows).
struct Chol {
  Eigen::MatrixXd L;
  bool compute(const Eigen::MatrixXd& A) {
    L = A;
    return Eigen::internal::llt_inplace<double, Eigen::Lower>::unblocked(L) == -1;
  }
  Eigen::TriangularView<const Eigen::MatrixXd, Eigen::Lower> matrixL() const { return L.triangularView<Eigen::Lower>(); }
  Eigen::TriangularView<const Eigen::Transpose<const Eigen::MatrixXd>, Eigen::Upper> matrixU() const {
    return L.transpose().triangularView<Eigen::Upper>();
  }
  Vec solve(const Vec& b) const { return matrixU().solve(Vec(matrixL().solve(b))); }
};

// Factor of H_f = blockdiag(H1, diag(d)) and of the Schur complement S = E H_f⁻¹ Eᵀ = Yᵀ Y.
struct RangeSpace {
  Chol L1, LS;
  Eigen::LDLT<Eigen::MatrixXd> LD;  // S when it is (nearly) singular
  bool weak = false;
  Vec inv_sqrt_d;
  Eigen::MatrixXd Y;  // L⁻¹ Eᵀ
  int k1 = 0;

  Vec lower(const Vec& w) const {  // L⁻¹ w
    Vec out(w.size());
    out.head(k1) = L1.matrixL().solve(w.head(k1));
    out.tail(w.size() - k1) = w.tail(w.size() - k1).cwiseProduct(inv_sqrt_d);
    return out;
  }
  Vec upper(const Vec& w) const {  // L⁻ᵀ w
    Vec out(w.size());
    out.head(k1) = L1.matrixU().solve(w.head(k1));
    out.tail(w.size() - k1) = w.tail(w.size() - k1).cwiseProduct(inv_sqrt_d);
    return out;
  }
  // (x, λ) of min ½xᵀH_f x + gᵀx s.t. E x = e
  void solve(const Vec& g, const Vec& e, Vec& x, Vec& lam) const {
    const Vec w = lower(g);
    const Vec rhs = e + Y.transpose() * w;
    lam = weak ? Vec(-LD.solve(rhs)) : Vec(-LS.solve(rhs));
    x = -upper(w + Y * lam);
  }
};

}  // namespace

ActiveSetResult solve_on_active_set(const Eigen::Ref<const RowMat>& H, const Eigen::Ref<const Vec>& g,
                                    const Eigen::Ref<const RowMat>& A, const Eigen::Ref<const Vec>& b,
                                    const Eigen::Ref<const RowMat>& C, const Eigen::Ref<const Vec>& l,
                                    const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& lb,
                                    const Eigen::Ref<const Vec>& ub, const uint8_t* rows_lower,
                                    const uint8_t* rows_upper, const uint8_t* box_lower, const uint8_t* box_upper,
                                    int k, double tol) {
  ActiveSetResult out;
  const int n = static_cast<int>(g.size());
  const int n_eq = static_cast<int>(A.rows());
  const int n_in = static_cast<int>(C.rows());
  std::vector<int> free_idx, fixed_idx, active_rows;
  free_idx.reserve(n);
  int k1 = 0;
  for (int i = 0; i < n; ++i) {
    if (box_lower[i] || box_upper[i]) {
      fixed_idx.push_back(i);
    } else {
      free_idx.push_back(i);
      if (i < k) ++k1;
    }
  }
  for (int i = 0; i < n_in; ++i)
    if (rows_lower[i] || rows_upper[i]) active_rows.push_back(i);
  const int nf = static_cast<int>(free_idx.size());
  const int m = n_eq + static_cast<int>(active_rows.size());
  if (m > nf) return out;
  Vec x_fixed(fixed_idx.size());
  for (size_t j = 0; j < fixed_idx.size(); ++j) {
    const int i = fixed_idx[j];
    x_fixed[j] = box_lower[i] ? lb[i] : ub[i];
  }
  // E and e on the free variables, the fixed ones moved to the right-hand side
  Eigen::MatrixXd E(m, nf);
  Vec e(m);
  auto row_of = [&](int r) -> Eigen::Ref<const Eigen::RowVectorXd> {
    return r < n_eq ? A.row(r) : C.row(active_rows[r - n_eq]);
  };
  Eigen::MatrixXd H1(k1, k1);
  Vec g_f(nf), d(nf - k1);
  if (fixed_idx.empty()) {  // the usual tick: no bound active, so E and H₁ are blocks of the problem
    if (n_eq) E.topRows(n_eq) = A;
    e.head(n_eq) = b;
    for (size_t j = 0; j < active_rows.size(); ++j) {
      const int i = active_rows[j];
      E.row(n_eq + j) = C.row(i);
      e[n_eq + j] = rows_lower[i] ? l[i] : u[i];
    }
    H1 = H.topLeftCorner(k1, k1);
    d = H.diagonal().tail(nf - k1);
    g_f = g;
  } else {
    for (int r = 0; r < m; ++r) {
      const auto src = row_of(r);
      double rhs = r < n_eq ? b[r] : (rows_lower[active_rows[r - n_eq]] ? l[active_rows[r - n_eq]]
                                                                          : u[active_rows[r - n_eq]]);
      for (size_t j = 0; j < fixed_idx.size(); ++j) rhs -= src[fixed_idx[j]] * x_fixed[j];
      for (int c = 0; c < nf; ++c) E(r, c) = src[free_idx[c]];
      e[r] = rhs;
    }
    for (int a = 0; a < nf; ++a) {
      const int ia = free_idx[a];
      double ga = g[ia];
      if (a < k1) {
        for (int c = 0; c < k1; ++c) H1(a, c) = H(ia, free_idx[c]);
        for (size_t j = 0; j < fixed_idx.size(); ++j)
          if (fixed_idx[j] < k) ga += H(ia, fixed_idx[j]) * x_fixed[j];
      } else {
        d[a - k1] = H(ia, ia);
      }
      g_f[a] = ga;
    }
  }
  if (d.size() && !(d.minCoeff() > 0.0)) return out;
  RangeSpace rs;
  rs.k1 = k1;
  if (!rs.L1.compute(H1)) return out;
  rs.inv_sqrt_d = d.cwiseSqrt().cwiseInverse();
  rs.Y.resize(nf, m);
  if (m) {
    rs.Y.topRows(k1) = rs.L1.matrixL().solve(E.leftCols(k1).transpose());
    rs.Y.bottomRows(nf - k1) = rs.inv_sqrt_d.asDiagonal() * E.rightCols(nf - k1).transpose();
  }
  // S = Y₁ᵀY₁ + E₂ diag(1/d) E₂ᵀ: only the rows of E with entries on the diagonal block (the dynamics and
  // torque rows, not the contact rows) add to the second term
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(m, m);
  S.selfadjointView<Eigen::Lower>().rankUpdate(rs.Y.topRows(k1).transpose());
  std::vector<int> tail_rows;
  for (int r = 0; r < m; ++r)
    if (nf > k1 && E.row(r).tail(nf - k1).cwiseAbs().maxCoeff() > 0.0) tail_rows.push_back(r);
  if (!tail_rows.empty()) {
    const int t = static_cast<int>(tail_rows.size());
    Eigen::MatrixXd Yt(nf - k1, t);
    for (int j = 0; j < t; ++j) Yt.col(j) = rs.Y.col(tail_rows[j]).tail(nf - k1);
    const Eigen::MatrixXd St = Yt.transpose() * Yt;
    for (int a = 0; a < t; ++a)
      for (int c = 0; c <= a; ++c) S(tail_rows[a], tail_rows[c]) += St(a, c);
  }
  const bool factored = rs.LS.compute(S);
  if (m) {
    // redundant contacts (two on one limb) make active rows dependent and S singular: x is still unique, and
    // the pivoted LDLᵀ of S (zero pivots dropped) gives a λ for the consistent system; the checks below accept
    // the result only if it satisfies every constraint
    const double scale = std::max(1.0, S.diagonal().maxCoeff());
    rs.weak = !factored || rs.LS.L.diagonal().cwiseAbs2().minCoeff() < 1e-10 * scale;
    if (rs.weak) {
      rs.LD.compute(S);
      if (rs.LD.info() != Eigen::Success) return out;
    }
  }
  Vec x_f, lam;
  rs.solve(g_f, e, x_f, lam);
  // one step of iterative refinement, when the residuals are not negligible already
  Vec r_stat(nf);
  r_stat.head(k1) = H1 * x_f.head(k1);
  r_stat.tail(nf - k1) = d.cwiseProduct(x_f.tail(nf - k1));
  r_stat += g_f;
  if (m) r_stat += E.transpose() * lam;
  Vec r_eq = e - E * x_f;
  const double res = std::max(r_stat.size() ? r_stat.cwiseAbs().maxCoeff() : 0.0,
                              r_eq.size() ? r_eq.cwiseAbs().maxCoeff() : 0.0);
  if (!(res <= 1e-3 * tol)) {
    Vec dx, dlam;
    rs.solve(r_stat, r_eq, dx, dlam);
    x_f += dx;
    lam += dlam;
  }
  Vec x(n);
  for (int a = 0; a < nf; ++a) x[free_idx[a]] = x_f[a];
  for (size_t j = 0; j < fixed_idx.size(); ++j) x[fixed_idx[j]] = x_fixed[j];
  // primal feasibility (a NaN fails every comparison below)
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) worst = std::max({worst, lb[i] - x[i], x[i] - ub[i]});
  bool finite = x.allFinite();
  if (n_eq) {
    const Vec ax = A * x - b;
    worst = std::max(worst, ax.cwiseAbs().maxCoeff());
    finite = finite && ax.allFinite();
  }
  Vec cx;
  if (n_in) {
    cx = C * x;
    for (int i = 0; i < n_in; ++i) worst = std::max({worst, l[i] - cx[i], cx[i] - u[i]});
    finite = finite && cx.allFinite();
  }
  if (!finite || !(worst <= tol)) return out;
  Vec y = lam.head(n_eq);
  Vec z = Vec::Zero(n_in + n);
  for (size_t j = 0; j < active_rows.size(); ++j) {
    const int i = active_rows[j];
    const double zi = lam[n_eq + j];
    if ((rows_lower[i] && zi > tol) || (rows_upper[i] && zi < -tol)) return out;
    z[i] = zi;
  }
  if (!fixed_idx.empty()) {
    Vec gradient = H * x + g;
    if (n_eq) gradient += A.transpose() * y;
    if (n_in) gradient += C.transpose() * z.head(n_in);
    for (int i : fixed_idx) {
      const double zi = -gradient[i];
      if ((box_lower[i] && zi > tol) || (box_upper[i] && zi < -tol)) return out;
      z[n_in + i] = zi;
    }
  }
  out.ok = true;
  out.x = std::move(x);
  out.y = std::move(y);
  out.z = std::move(z);
  return out;
}

}  // namespace mcret

// The QP of one tick from its ingredients (see mcret.tasks.stack for the formulations), and the broad-phase
// distance bounds of the collision pairs.
#pragma once

#include <vector>

#include "kinematics.hpp"

namespace mcret {

struct ContactBlock {
  int frame;
  RowMat W_local;  // (6, n_forces): force coefficients to the wrench at the surface origin, surface axes
  double f_ub;     // upper bound of every coefficient
};

// The contacts of one contact set, parsed once (their force bounds change every tick).
struct ContactSet {
  std::vector<ContactBlock> blocks;
};

struct Assembled {
  RowMat H, A, C, JtW, W;  // W: (6, nf) the contacts' wrench maps, world axes
  Vec g, b, l, u, lb, ub;
};

// kinematic (dynamic false): x = q̈; dynamic: the torque-eliminated x = (q̈, f).
// Hqq/gq: task cost; lbq/ubq: bounds on q̈; M (its upper triangle is read), N: mass matrix and nonlinear
// effects (dynamic only);
// Jd/d_lower: collision rows Jd q̈ ≥ d_lower; last_f: previous force coefficients (empty: none).
Assembled assemble(const Kinematics& kin, bool dynamic, const Eigen::Ref<const RowMat>& Hqq,
                   const Eigen::Ref<const Vec>& gq, const Eigen::Ref<const Vec>& lbq, const Eigen::Ref<const Vec>& ubq,
                   const std::vector<ContactBlock>& contacts, const double* v, double contact_gain,
                   const Eigen::Ref<const RowMat>& M, const Eigen::Ref<const Vec>& N,
                   const Eigen::Ref<const RowMat>& Jd, const Eigen::Ref<const Vec>& d_lower,
                   const Eigen::Ref<const Vec>& tau_max, double force_reg, double rate_reg,
                   const Eigen::Ref<const Vec>& last_f);

// Lower bounds of pair distances from bounding spheres: body 1 a sphere (centre c1 in joint1's frame), body 2
// a sphere on joint2 or, where joint2 < 0, a fixed box (centre c2 and axes box_RT in the world, half sizes).
// r is the sum of the radii. Pairs not usable get −inf.
void pair_bounds(const Kinematics& kin, int n, const int* joint1, const double* c1, const int* joint2,
                 const double* c2, const double* r, const double* box_RT, const double* half, const bool* usable,
                 double* out);

}  // namespace mcret

// Per-tick QP pieces: joint-acceleration bounds from the joint limits, and the QP's optimum on a guessed
// active set (see mcret.tasks.limits and mcret.tasks.kkt for the maths; these are their compiled forms).
#pragma once

#include <cstdint>

#include "kinematics.hpp"

namespace mcret {

// Bounds on the actuated q̈ from the position and velocity limits (stop < 0: the one-tick bound alone).
void joint_acceleration_bounds(int n, const double* q, const double* v, const double* q_min, const double* q_max,
                               const double* v_max, double dt, const double* stop, double* lower, double* upper);

struct ActiveSetResult {
  bool ok = false;
  Vec x, y, z;
};

// min ½xᵀHx + gᵀx s.t. Ax = b, l ≤ Cx ≤ u, lb ≤ x ≤ ub, solved on the active set given by the four masks;
// ok only if the point satisfies every constraint and the multipliers have the right signs (within tol).
// H[k:, k:] must be diagonal and H[k:, :k] zero.
ActiveSetResult solve_on_active_set(const Eigen::Ref<const RowMat>& H, const Eigen::Ref<const Vec>& g,
                                    const Eigen::Ref<const RowMat>& A, const Eigen::Ref<const Vec>& b,
                                    const Eigen::Ref<const RowMat>& C, const Eigen::Ref<const Vec>& l,
                                    const Eigen::Ref<const Vec>& u, const Eigen::Ref<const Vec>& lb,
                                    const Eigen::Ref<const Vec>& ub, const uint8_t* rows_lower,
                                    const uint8_t* rows_upper, const uint8_t* box_lower, const uint8_t* box_upper,
                                    int k, double tol);

}  // namespace mcret

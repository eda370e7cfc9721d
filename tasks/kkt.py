"""The QP's optimum on a guessed active set, verified by the KKT conditions.

Between two control ticks the set of active constraints rarely changes (on the benchmark's 4-contact
stance none is active at all). Given the previous tick's active set, the QP

    min ½ xᵀHx + gᵀx   s.t.   A x = b,   l ≤ C x ≤ u,   lb ≤ x ≤ ub

reduces to an equality-constrained problem: the active rows of C hold at their bound and the active
bounds fix their variables. That problem is solved directly (Cholesky of the free block of H and of the
Schur complement E H⁻¹ Eᵀ, one step of iterative refinement), and its solution is the QP's optimum if and
only if it satisfies every constraint and the multipliers of the active set have the right sign (the KKT
conditions of a convex QP). When either check fails the guess was wrong, nothing is returned and the
caller runs the full solver.

Multipliers follow proxsuite's convention: ``H x + g + Aᵀ y + Cᵀ z_C + z_box = 0``, a lower-active
constraint has z ≤ 0, an upper-active one z ≥ 0, an inactive one z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from mcret import _native
from mcret.tasks.problem import QPProblem


@dataclass
class ActiveSet:
    """Which inequality rows and bounds hold at their lower or upper value.

    Attributes:
        rows_lower: (n_in,) rows of C at l.
        rows_upper: (n_in,) rows of C at u.
        box_lower: (n,) variables at lb.
        box_upper: (n,) variables at ub.
    """

    rows_lower: np.ndarray
    rows_upper: np.ndarray
    box_lower: np.ndarray
    box_upper: np.ndarray

    @classmethod
    def from_multipliers(cls, z: np.ndarray, n_in: int, rel_tol: float = 1e-12) -> ActiveSet:
        """The active set of a solution from its inequality multipliers z = (z_C, z_box).

        A multiplier counts as nonzero above ``rel_tol``·(1 + max |z|): an iterative solver leaves
        vanishing values (1e-60 and less) on constraints it has just released.
        """
        tiny = rel_tol * (1.0 + np.abs(z).max(initial=0.0))
        return cls(z[:n_in] < -tiny, z[:n_in] > tiny, z[n_in:] < -tiny, z[n_in:] > tiny)

    @property
    def size(self) -> int:
        """Number of active rows and bounds."""
        return int(self.rows_lower.sum() + self.rows_upper.sum() + self.box_lower.sum() + self.box_upper.sum())


@dataclass
class KKTPoint:
    """A verified optimum: primal x, equality multipliers y, inequality multipliers z = (z_C, z_box)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray


class _InverseFactor:
    """L⁻¹ for H = L Lᵀ = blockdiag(H₁, diag(d)) (H₁ dense k×k, d > 0): the inverse of H₁'s Cholesky
    factor (LAPACK dpotrf + dtrtri) and 1/√d, so that every later step is a matrix product."""

    def __init__(self, inv1: np.ndarray, inv_sqrt_d: np.ndarray) -> None:
        self.inv1 = inv1
        self.k = inv1.shape[0]
        self.inv_sqrt_d = inv_sqrt_d

    @classmethod
    def of(cls, H1: np.ndarray, d: np.ndarray) -> _InverseFactor | None:
        """The factor, or None if H is not positive definite."""
        if d.size and d.min() <= 0.0:
            return None
        inv1 = _inverse_cholesky(H1)
        return None if inv1 is None else cls(inv1, 1.0 / np.sqrt(d))

    def lower(self, V: np.ndarray) -> np.ndarray:
        """L⁻¹ V for V of shape (n,) or (n, m)."""
        k = self.k
        head = self.inv1 @ V[:k]
        tail = V[k:] * (self.inv_sqrt_d if V.ndim == 1 else self.inv_sqrt_d[:, None])
        return np.concatenate([head, tail])

    def upper(self, v: np.ndarray) -> np.ndarray:
        """L⁻ᵀ v for v of shape (n,)."""
        k = self.k
        return np.concatenate([self.inv1.T @ v[:k], v[k:] * self.inv_sqrt_d])


def _inverse_cholesky(S: np.ndarray) -> np.ndarray | None:
    """L⁻¹ of the lower Cholesky factor of a symmetric positive-definite S, or None."""
    if not S.shape[0]:
        return np.zeros((0, 0))
    L, info = lapack.dpotrf(S, lower=1, clean=1)
    if info != 0:
        return None
    inv, info = lapack.dtrtri(L, lower=1)
    return inv if info == 0 else None


def _range_space(L: _InverseFactor, inv_LS: np.ndarray, Y: np.ndarray, g: np.ndarray,
                 e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, λ) of min ½xᵀHx + gᵀx s.t. E x = e, with H = L Lᵀ, Y = L⁻¹ Eᵀ and Yᵀ Y = LS LSᵀ.

    From H x + g + Eᵀ λ = 0: (E H⁻¹ Eᵀ) λ = −e − Yᵀ L⁻¹ g and x = −L⁻ᵀ (L⁻¹ g + Y λ).
    """
    w = L.lower(g)
    lam = -(inv_LS.T @ (inv_LS @ (e + Y.T @ w)))
    return -L.upper(w + Y @ lam), lam


def solve_on_active_set(problem: QPProblem, active: ActiveSet, tol: float = 1e-7,
                        compiled: bool = True) -> KKTPoint | None:
    """The QP's optimum if ``active`` is its active set, else None (see :func:`_solve_on_active_set`).

    ``compiled`` runs the same steps in the compiled kernel (:mod:`mcret._native`; Cholesky factors and
    triangular solves instead of the explicit inverses used here); False runs this module's numpy form.
    """
    if compiled:
        k = problem.g.size if problem.diagonal_from is None else problem.diagonal_from
        out = _native.solve_on_active_set(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l,
                                          problem.u, problem.lb, problem.ub, active.rows_lower, active.rows_upper,
                                          active.box_lower, active.box_upper, k, tol)
        return None if out is None else KKTPoint(*out)
    with np.errstate(all="ignore"):  # a singular guess yields inf/NaN, which the checks reject
        return _solve_on_active_set(problem, active, tol)


def _solve_on_active_set(problem: QPProblem, active: ActiveSet, tol: float) -> KKTPoint | None:
    """The QP's optimum if ``active`` is its active set, else None.

    Uses ``problem.diagonal_from`` (H block-diagonal with a diagonal tail) when the builder sets it.

    Args:
        problem: the QP (H must be positive definite on the free variables).
        active: the guessed active set (from the previous tick).
        tol: feasibility and multiplier-sign tolerance (absolute).

    Returns:
        the optimum with its multipliers, or None when the guess fails a KKT condition or the reduced
        system is singular.
    """
    H, g, A, b, C = problem.H, problem.g, problem.A, problem.b, problem.C
    n, n_eq, n_in = g.size, A.shape[0], C.shape[0]
    k = n if problem.diagonal_from is None else problem.diagonal_from
    rows = active.rows_lower | active.rows_upper
    fixed = active.box_lower | active.box_upper
    any_fixed = bool(fixed.any())
    any_rows = bool(rows.any())
    E = np.vstack([A, C[rows]]) if any_rows else A
    e = np.concatenate([b, np.where(active.rows_lower, problem.l, problem.u)[rows]]) if any_rows else b
    H1, d, g_f = H[:k, :k], np.diagonal(H)[k:], g
    if any_fixed:
        free = ~fixed
        free1, fixed1 = free[:k], fixed[:k]
        x_fixed = np.where(active.box_lower, problem.lb, problem.ub)[fixed]
        g_f = g[free]
        if fixed1.any():
            g_f[: int(free1.sum())] += H1[np.ix_(free1, fixed1)] @ x_fixed[: int(fixed1.sum())]
            H1 = H1[np.ix_(free1, free1)]
        d = d[free[k:]]
        e = e - E[:, fixed] @ x_fixed
        E = E[:, free]
    if E.shape[0] > E.shape[1]:
        return None
    L = _InverseFactor.of(H1, d)
    if L is None:
        return None
    Y = L.lower(E.T)
    inv_LS = _inverse_cholesky(Y.T @ Y)
    if inv_LS is None:  # dependent active rows
        return None
    x_f, lam = _range_space(L, inv_LS, Y, g_f, e)
    # one step of iterative refinement on both residuals, when they are not negligible already
    r_stat = np.concatenate([H1 @ x_f[:H1.shape[0]], d * x_f[H1.shape[0]:]]) + g_f + E.T @ lam
    r_eq = e - E @ x_f
    if max(np.abs(r_stat).max(initial=0.0), np.abs(r_eq).max(initial=0.0)) > 1e-3 * tol:
        dx, dlam = _range_space(L, inv_LS, Y, r_stat, r_eq)
        x_f += dx
        lam += dlam
    if any_fixed:
        x = np.empty(n)
        x[fixed] = x_fixed
        x[~fixed] = x_f
    else:
        x = x_f
    # primal feasibility of every constraint (written so that a NaN fails it)
    worst = max((problem.lb - x).max(), (x - problem.ub).max())
    if n_eq:
        worst = max(worst, np.abs(A @ x - b).max())
    if n_in:
        cx = C @ x
        worst = max(worst, (problem.l - cx).max(), (cx - problem.u).max())
    if not worst <= tol:
        return None
    # multiplier signs of the active set
    y = lam[:n_eq]
    z = np.zeros(n_in + n)
    if any_rows:
        z[:n_in][rows] = lam[n_eq:]
        if np.any(z[:n_in][active.rows_lower] > tol) or np.any(z[:n_in][active.rows_upper] < -tol):
            return None
    if any_fixed:
        gradient = H @ x + g + A.T @ y + C.T @ z[:n_in]
        z[n_in:][fixed] = -gradient[fixed]
        if np.any(z[n_in:][active.box_lower] > tol) or np.any(z[n_in:][active.box_upper] < -tol):
            return None
    return KKTPoint(x, y, z)

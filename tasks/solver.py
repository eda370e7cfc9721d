"""QP solvers: proxsuite's native dense API (box bounds, warm start), or any qpsolvers backend by name."""

from __future__ import annotations

from typing import Any

import numpy as np

from mcret.errors import RunFailed
from mcret.tasks.kkt import ActiveSet, KKTPoint, solve_on_active_set
from mcret.tasks.problem import QPProblem

_BIG = 1e20  # proxsuite's "no bound"


class QPError(RunFailed):
    """The QP could not be solved (infeasible, not converged, or not finite).

    Attributes:
        problem: the problem that failed.
        status: the solver's status text.
    """

    def __init__(self, message: str, problem: QPProblem, status: str) -> None:
        super().__init__(message)
        self.problem = problem
        self.status = status


def _finite(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(a, -_BIG), _BIG)  # np.clip's wrapper costs more than the work here


class ProxsuiteSolver:
    """proxsuite ``proxqp.dense.QP`` with box constraints, reused and warm-started across ticks.

    The solver object is rebuilt only when the problem's dimensions change (a contact added or removed).

    With ``hot_start`` (default), each tick first tries the previous tick's active set: the
    equality-constrained problem it defines is solved directly and accepted only if it passes the KKT
    conditions (:mod:`mcret.tasks.kkt`), which makes it the QP's exact optimum; otherwise proxsuite
    solves the tick, warm-started from the last optimum. ``shortcut_solves`` and ``solver_solves``
    (proxsuite) count the two paths.

    Args:
        eps_abs: absolute primal/dual tolerance.
        max_iter: iteration cap.
        accept_dual: at the iteration cap, a primal-feasible point (residual ≤ 10·eps_abs, and at most
            1e-3 on the unscaled problem) whose dual residual is below this is accepted as an inexact
            optimum (counted in ``inexact``).
        hot_start: try the previous tick's active set before proxsuite.
    """

    name = "proxsuite"

    def __init__(self, eps_abs: float = 1e-7, max_iter: int = 200, accept_dual: float = 1e-3,
                 hot_start: bool = True) -> None:
        import proxsuite

        self._proxsuite = proxsuite
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self.accept_dual = accept_dual
        self._qp: Any = None
        self._shape: tuple[int, int, int] | None = None
        self.hot_start = hot_start
        self.iterations = 0
        self.inexact = 0
        self.shortcut_solves = 0
        self.solver_solves = 0
        self._last: KKTPoint | None = None  # the last optimum (warm start and active-set guess)
        self._active: ActiveSet | None = None
        self._stale = False  # proxsuite's own result is older than the last optimum

    def reset(self) -> None:
        """Forget the warm start."""
        self._qp = None
        self._shape = None
        self._last = None
        self._active = None
        self._stale = False

    def solve(self, problem: QPProblem) -> np.ndarray:
        """Solve ``problem``; raise :class:`QPError` unless the result is solved and finite."""
        shape = problem.shape
        if self._shape != shape:
            self.reset()
        if self.hot_start and self._active is not None:
            point = solve_on_active_set(problem, self._active, self.eps_abs)
            if point is not None:
                self.shortcut_solves += 1
                self.iterations = 0
                self._last = point
                self._stale = True
                return point.x.copy()
        x = self._proxsuite_solve(problem)
        self.solver_solves += 1
        return x

    def _proxsuite_solve(self, problem: QPProblem) -> np.ndarray:
        px = self._proxsuite.proxqp
        n, n_eq, n_in = problem.shape
        A = problem.A if n_eq else None
        b = problem.b if n_eq else None
        C = problem.C if n_in else None
        lo = _finite(problem.l) if n_in else None
        up = _finite(problem.u) if n_in else None
        lb, ub = _finite(problem.lb), _finite(problem.ub)
        if self._qp is None:
            qp = px.dense.QP(n, n_eq, n_in, True)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.max_iter
            qp.settings.max_iter_in = 100
            qp.settings.verbose = False
            qp.settings.initial_guess = px.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
            qp.init(problem.H, problem.g, A, b, C, lo, up, lb, ub)
            qp.solve()
            # warm start only once a previous result exists (asking for it earlier crashes proxsuite)
            qp.settings.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp, self._shape = qp, (n, n_eq, n_in)
        else:
            qp = self._qp
            qp.update(problem.H, problem.g, A, b, C, lo, up, lb, ub, update_preconditioner=False)
            if self._stale:  # the last optimum came from the shortcut: start proxsuite there
                assert self._last is not None
                # (in place: proxsuite 0.8's solve(x, y, z) overruns its buffers with box constraints)
                qp.results.x[:] = self._last.x
                qp.results.y[:] = self._last.y
                qp.results.z[:] = self._last.z
            qp.solve()
        self._stale = False
        info = qp.results.info
        self.iterations = int(info.iter)
        x = np.array(qp.results.x)
        self._last = KKTPoint(x.copy(), np.array(qp.results.y), np.array(qp.results.z))
        self._active = ActiveSet.from_multipliers(self._last.z, n_in)
        if (info.status == px.QPSolverOutput.PROXQP_MAX_ITER_REACHED and np.all(np.isfinite(x))
                and info.pri_res <= 10 * self.eps_abs and info.dua_res <= self.accept_dual
                and problem.violation(x) <= 1e-3):  # proxsuite's residuals are on its scaled problem
            self.inexact += 1
            return x
        if info.status != px.QPSolverOutput.PROXQP_SOLVED or not np.all(np.isfinite(x)):
            self.reset()
            raise QPError(f"proxsuite: {info.status.name} after {info.iter} iterations "
                          f"(primal residual {info.pri_res:.3g}, dual residual {info.dua_res:.3g})",
                          problem, info.status.name)
        return x


class QpsolversSolver:
    """Any solver of the ``qpsolvers`` package, by name (``daqp``, ``osqp``, ``quadprog``, ...)."""

    def __init__(self, name: str) -> None:
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            from mcret.errors import InputError

            raise InputError(f"QP solver {name!r} is not available here; installed: "
                             f"{', '.join(qpsolvers.available_solvers)} (pip install qpsolvers[{name}])")
        self._qpsolvers = qpsolvers
        self.name = name
        self.iterations = 0
        self.shortcut_solves = 0  # (no active-set shortcut here; kept for the same run summary)
        self.solver_solves = 0

    def reset(self) -> None:
        """No state to forget."""

    def solve(self, problem: QPProblem) -> np.ndarray:
        """Solve through ``qpsolvers.solve_problem``; inequality rows become two-sided G x ≤ h."""
        qs = self._qpsolvers
        rows_G, rows_h = [], []
        if problem.C.shape[0]:
            up_ok, lo_ok = np.isfinite(problem.u), np.isfinite(problem.l)
            rows_G += [problem.C[up_ok], -problem.C[lo_ok]]
            rows_h += [problem.u[up_ok], -problem.l[lo_ok]]
        G = np.vstack(rows_G) if rows_G else None
        h = np.concatenate(rows_h) if rows_h else None
        qp = qs.Problem(problem.H, problem.g, G, h, problem.A if problem.A.shape[0] else None,
                        problem.b if problem.A.shape[0] else None,
                        np.where(np.isfinite(problem.lb), problem.lb, -_BIG),
                        np.where(np.isfinite(problem.ub), problem.ub, _BIG))
        sol = qs.solve_problem(qp, solver=self.name)
        self.solver_solves += 1
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            raise QPError(f"{self.name}: no solution found", problem, "not found")
        return np.asarray(sol.x)


def make_solver(name: str = "proxsuite") -> ProxsuiteSolver | QpsolversSolver:
    """``"proxsuite"`` (native dense API, the default) or any qpsolvers solver name."""
    return ProxsuiteSolver() if name == "proxsuite" else QpsolversSolver(name)

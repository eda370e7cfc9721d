"""The shared task stack: tasks, contacts and constraints assembled into one QP per tick.

Modes (paper, section II–III):

- ``kinematic`` (12): variables q̈; constraints (6)–(8). Active contacts, if any, are held by (3) alone.
- ``dynamic`` (13)/(16): variables q̈, u, f; constraints (2)–(8).

Dynamic formulations:

- ``reduced`` (default): u is eliminated. Only the 6 floating-base rows of (2) stay as equalities;
  u = M_a q̈ + N_a − (J_Cᵀ Λ f)_a is recovered from the actuated rows and (5) becomes rows on (q̈, f).
- ``full``: x = (q̈, u, f) with all nv rows of (2) as equalities and (5) as box bounds.
- ``nullspace``: as ``reduced``, with the contact constraints (3) eliminated too: q̈ = q̈_p + Z z, where
  q̈_p solves (3) and Z spans the null space of the stacked contact Jacobians (from an SVD), so the
  variables are (z, f) and only the 6 floating-base rows of (2) remain as equalities; (6)–(7) become
  rows on z. Same solution as ``reduced`` (up to solver tolerance), a smaller QP: faster on the open-loop
  benchmark, but slower than ``reduced`` in closed loop on PyBullet, where many joint-limit rows are
  active (measured: solve median 0.64 ms vs 0.30 ms on the table scenario), so ``reduced`` is the default.

Collision rows (8) are hard. Where they conflict with the torque or joint limits (the QP is infeasible),
the tick is solved again with a non-negative slack on each collision row, weighted ``slack_weight`` in
the cost: the smallest violation of the damper that the limits allow. If that is still infeasible (a
measured state the model cannot follow, e.g. a contact slipping in simulation), every row except the
floating-base dynamics is softened the same way, the box bounds staying hard, which is always feasible;
should the solver still not converge on it, the contact rows go into the cost and the other rows are
dropped (the backend clips torques to their limits).
Such ticks are counted (``relaxed_ticks``, ``softened_ticks``) and flagged in the solution, so a run
reports them.

Force-rate regularisation: in dynamic mode the cost holds ρ‖f − f₋₁‖² (ρ = 1e-6 by default), f₋₁ being
the previous tick's force coefficients on the same contacts. The internal contact forces are fixed only
by the weak ‖f‖² regularisation (1e-5), so without this term the exact optimum may redistribute them from
one tick to the next; a warm-started proxsuite carries a similar pull toward its last iterate in its
proximal term, and the exact active-set shortcut (:mod:`mcret.tasks.kkt`) does not. Measured on the table
scenario with the shortcut and without the term, 3 of 8 runs fell just after the first hand contact. The
same term on q̈ as well fixed those (18 of 18) but stalled the final approach of a hand in
``table_low_left_first`` (6 of 6 runs, and with ρ = 1e-7), so it is kept on the forces only. Writing it
into the cost makes every solver path optimise the same problem.

The non-sliding constraint (3) is used in the velocity-stabilised form
``J_C q̈ + J̇_C q̇ = −γ J_C q̇`` with γ = 1/Δt by default, which removes any measured contact velocity in one
control period instead of letting it drift.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from scipy.linalg import lapack

from mcret import _native
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.tasks.base import Task
from mcret.tasks.collision import CollisionAvoidance
from mcret.tasks.contact import Contact
from mcret.tasks.limits import joint_acceleration_bounds
from mcret.tasks.problem import QPProblem, Solution, VariableLayout
from mcret.tasks.solver import ProxsuiteSolver, QPError, QpsolversSolver, make_solver

Mode = Literal["kinematic", "dynamic"]
_EMPTY = np.zeros(0)
_EMPTY_2D = np.zeros((0, 0))


@dataclass
class _Ingredients:
    """What every formulation is assembled from, computed once per tick."""

    state: RobotState
    contacts: list[Contact]
    Hqq: np.ndarray  # task cost on q̈ (with its regularisation)
    gq: np.ndarray
    lb: np.ndarray  # bounds on q̈ from (6)-(7) (and the fixed base)
    ub: np.ndarray
    Jc: np.ndarray  # stacked contact Jacobians and right-hand side of (3)
    bc: np.ndarray
    JtW: np.ndarray  # J_Cᵀ Λ_C (dynamic mode)
    f_ub: np.ndarray  # force-coefficient upper bounds (hand-offs)
    Jd: np.ndarray  # damper rows (8): Jd q̈ ≥ d_lower
    d_lower: np.ndarray
T = TypeVar("T", bound=Task)


class TaskStack:
    """Tasks, contacts and constraints of the controller, turned into a QP at every tick.

    Args:
        robot: the robot model.
        dt: control period Δt [s].
        mode: ``"kinematic"`` or ``"dynamic"``.
        formulation: ``"nullspace"`` (torques and contact constraints eliminated), ``"reduced"``
            (torques eliminated) or ``"full"``.
        solver: ``"proxsuite"`` or any qpsolvers name.
        contact_gain: γ of the stabilised contact constraint [1/s] (default 1/Δt).
        qdd_regularization: weight of ‖q̈‖² added to the cost.
        force_regularization: weight of ‖f‖² added to the cost [1/N²].
        rate_regularization: weight ρ of ‖f − f₋₁‖² added to the cost [1/N²], f₋₁ the previous tick's
            force coefficients (same contacts; not in the null-space formulation). See the module docstring.
        slack_weight: weight of the collision-row slacks of a relaxed tick.
    """

    def __init__(self, robot: RobotModel, *, dt: float = 0.005, mode: Mode = "kinematic",
                 formulation: Literal["reduced", "full", "nullspace"] = "reduced", solver: str = "proxsuite",
                 contact_gain: float | None = None, qdd_regularization: float = 1e-6,
                 force_regularization: float = 1e-5, rate_regularization: float = 1e-6,
                 slack_weight: float = 1e8) -> None:
        if dt <= 0:
            raise ValueError("dt must be > 0")
        self.robot = robot
        self.dt = dt
        self.mode: Mode = mode
        self.formulation = formulation
        self.solver: ProxsuiteSolver | QpsolversSolver = make_solver(solver)
        self.contact_gain = 1.0 / dt if contact_gain is None else contact_gain
        self.qdd_regularization = qdd_regularization
        self.force_regularization = force_regularization
        self.slack_weight = slack_weight
        self.relaxed_ticks = 0
        self.softened_ticks = 0
        # the fallback problems: their own solver (other dimensions, no warm start to disturb)
        self._relaxed_solver: ProxsuiteSolver | QpsolversSolver = (
            ProxsuiteSolver(max_iter=200) if solver == "proxsuite" else make_solver(solver))
        self.fixed_base = False
        self.tasks: dict[str, Task] = {}
        self.contacts: dict[str, Contact] = {}
        self.collisions: CollisionAvoidance | None = None
        self.last_forces: dict[str, np.ndarray] = {}
        self._wrench_maps: dict[str, np.ndarray] = {}  # this tick's W of each contact (world axes)
        self._all_wrench_maps: np.ndarray | None = None  # or all of them side by side (compiled assembly)
        self.last_problem: QPProblem | None = None
        self.rate_regularization = rate_regularization
        self._last_x: np.ndarray | None = None  # the previous tick's solution and its layout (size, contacts)
        self._last_layout: tuple[int, tuple[str, ...]] = (0, ())
        self.compiled = True  # the compiled task cost for the tasks of a kind it knows (False: Python only)
        self._tasks_version = 0
        self._stop: tuple[object, np.ndarray] | None = None
        self._contact_cache: tuple[str, object, list[Contact], VariableLayout, _native.ContactSet] | None = None
        self._native_cost: tuple[object, int, _native.TaskCost, list[Task]] | None = None

    # ------------------------------------------------------------------------------ configuration
    def set_mode(self, mode: Mode) -> None:
        """Switch between the kinematic and dynamic QP."""
        if mode != self.mode:
            self.mode = mode
            self.solver.reset()
            self._last_x = None

    def set_fixed_base(self, fixed: bool) -> None:
        """Hold the floating base still (the robot hangs on its lifter): q̈_base = −q̇_base/Δt."""
        self.fixed_base = fixed

    def add_task(self, task: T) -> T:
        """Add a task (its name must be new)."""
        if task.name in self.tasks:
            raise ValueError(f"the stack already has a task named {task.name!r}")
        self.tasks[task.name] = task
        self._tasks_version += 1
        return task

    def remove_task(self, name: str) -> Task:
        """Remove a task by name and return it."""
        try:
            task = self.tasks.pop(name)
            self._tasks_version += 1
            return task
        except KeyError:
            raise KeyError(f"no task named {name!r}; tasks: {', '.join(self.tasks)}") from None

    def add_contact(self, contact: Contact, engage: float = 0.0) -> Contact:
        """Add a contact to the active set C (takes effect at the next build); with ``engage`` > 0 [s] its
        forces ramp in from zero to the robot's weight over that time (see :meth:`Contact.start_engage`)."""
        if contact.name in self.contacts:
            raise ValueError(f"the stack already has a contact named {contact.name!r}")
        self.contacts[contact.name] = contact
        if engage > 0:
            weight = self.robot.mass * float(np.linalg.norm(self.robot.model.gravity.linear))
            contact.start_engage(math.ceil(engage / self.dt - 1e-9), weight)
        return contact

    def remove_contact(self, name: str, handoff: float = 0.0) -> None:
        """Remove a contact now, or after ramping its forces to zero over ``handoff`` seconds.

        While the hand-off runs the contact still holds its surface fixed; it leaves C when its forces
        have reached zero.
        """
        if name not in self.contacts:
            raise KeyError(f"no contact named {name!r}; contacts: {', '.join(self.contacts)}")
        if handoff <= 0:
            del self.contacts[name]
            self.last_forces.pop(name, None)
            return
        ticks = math.ceil(handoff / self.dt - 1e-9)  # 0.05 s at 5 ms is 10 ticks, not 11
        self.contacts[name].start_release(ticks, self.last_forces.get(name))

    def set_collisions(self, collisions: CollisionAvoidance | None) -> None:
        """Set the collision pairs kept apart by constraint (8)."""
        self.collisions = collisions

    # ------------------------------------------------------------------------------------ building
    def _stop_reserve(self) -> np.ndarray | None:
        """The robot's limit deceleration, one per actuated joint (None: the one-tick bound)."""
        stop = self.robot.limit_deceleration
        if stop is None:
            return None
        if self._stop is None or self._stop[0] is not stop:
            self._stop = (stop, np.ascontiguousarray(np.broadcast_to(np.asarray(stop, dtype=float), (self.robot.na,))))
        return self._stop[1]

    def _compiled_cost(self, state: RobotState) -> tuple[_native.TaskCost, list[Task]] | None:
        """The compiled cost of the tasks it knows and the list of the others, rebuilt when the task set or
        the state changes; None when the state has no compiled kinematics."""
        kin = state.kinematics
        if kin is None or not self.compiled:
            return None
        cached = self._native_cost
        if cached is None or cached[0] is not kin or cached[1] != self._tasks_version:
            cost = _native.TaskCost(kin)
            known = [t for t in self.tasks.values() if t.kind is not None]
            cost.set_tasks([(t.kind, t.dim, *t.frames, t.params) for t in known])
            cached = self._native_cost = (kin, self._tasks_version, cost,
                                          [t for t in self.tasks.values() if t.kind is None])
        return cached[2], cached[3]

    def _task_cost(self, state: RobotState, nv: int) -> tuple[np.ndarray, np.ndarray]:
        """H = Σ AᵀA + ε I, g = −Σ Aᵀr (ε the q̈ regularisation): the compiled cost of the tasks it knows, or
        one product over the stacked rows of the tasks that use the base-class cost; then the tasks with their
        own accumulation (sparse Jacobians) add in place."""
        compiled = self._compiled_cost(state)
        others: list[Task] = list(self.tasks.values())
        H0: np.ndarray | None = None
        if compiled is not None:
            H0, g0 = np.empty((nv, nv)), np.empty(nv)
            compiled[0].compute(state.q, state.v, H0, g0, self.qdd_regularization)
            others = compiled[1]
            if not others:
                return H0, g0
        rows, rhs, own = [], [], []
        for task in others:
            if type(task).add_to_cost is Task.add_to_cost:
                A, r = task.least_squares(state)
                rows.append(A)
                rhs.append(r)
            else:
                own.append(task)
        if rows:
            A = np.concatenate(rows)
            H = A.T @ A
            g = -(A.T @ np.concatenate(rhs))
        else:
            H, g = np.zeros((nv, nv)), np.zeros(nv)
        if H0 is not None:
            H += H0
            g += g0
        else:
            H.flat[::nv + 1] += self.qdd_regularization
        for task in own:
            task.add_to_cost(state, H, g)
        return H, g

    def build(self, state: RobotState) -> QPProblem:
        """Assemble the QP at ``state`` (the caller has run ``state.update``)."""
        if (self.compiled and state.kinematics is not None
                and (self.mode == "kinematic" or self.formulation == "reduced")):
            return self._assemble_compiled(state)
        parts = self._ingredients(state)
        if self.mode == "dynamic" and self.formulation == "nullspace" and parts.Jc.shape[0]:
            return self._assemble_nullspace(parts)
        return self._assemble(parts)

    def _cost_and_bounds(self, state: RobotState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Task cost (with the q̈ regularisation) and the bounds on q̈ from (6)-(7) and the fixed base."""
        robot, nv, dt = self.robot, self.robot.nv, self.dt
        Hqq, gq = self._task_cost(state, nv)  # (with the regularisation)
        lb = np.empty(nv)
        ub = np.empty(nv)
        if self.fixed_base:
            lb[:6] = ub[:6] = -state.v[:6] / dt
        else:
            lb[:6], ub[:6] = -np.inf, np.inf
        if self.compiled:
            _native.joint_acceleration_bounds(state.q[7:], state.v[6:], robot.q_min[7:], robot.q_max[7:],
                                              robot.v_max[6:], dt, self._stop_reserve(), lb[6:], ub[6:])
        else:
            lb[6:], ub[6:] = joint_acceleration_bounds(state.q[7:], state.v[6:], robot.q_min[7:], robot.q_max[7:],
                                                       robot.v_max[6:], dt, robot.limit_deceleration)
        return Hqq, gq, lb, ub

    def _collision_rows(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """Rows (8) of the collision pairs: Jd q̈ ≥ d_lower."""
        if self.collisions is not None and len(self.collisions):
            self.collisions.update(state)
            return self.collisions.rows(state, self.dt)
        return np.zeros((0, self.robot.nv)), np.zeros(0)

    def _compiled_contacts(self, state: RobotState) -> tuple[VariableLayout, _native.ContactSet]:
        """The variable layout and the compiled contact set, rebuilt when the contact set or the mode changes."""
        contacts = list(self.contacts.values())
        cached = self._contact_cache
        # the cache holds the contact objects themselves (compared by identity), the mode and the kinematics
        if (cached is None or cached[0] != self.mode or cached[1] is not state.kinematics
                or len(cached[2]) != len(contacts)
                or any(a is not b for a, b in zip(cached[2], contacts, strict=True))):
            layout = self._layout(contacts, self.robot.nv, 0)
            blocks = _native.ContactSet(state.kinematics, [(c.frame_id, c.W_local) for c in contacts])
            cached = self._contact_cache = (self.mode, state.kinematics, contacts, layout, blocks)
        return cached[3], cached[4]

    def _assemble_compiled(self, state: RobotState) -> QPProblem:
        """The ``kinematic`` and ``reduced`` problems assembled by the compiled kernel (same as :meth:`_assemble`)."""
        robot, nv = self.robot, self.robot.nv
        dynamic = self.mode == "dynamic"
        Hqq, gq, lbq, ubq = self._cost_and_bounds(state)
        Jd, d_lower = self._collision_rows(state)
        layout, contact_set = self._compiled_contacts(state)
        n = layout.n if dynamic else nv
        last = self._last_x
        last_f = (last[nv:] if dynamic and self.rate_regularization and last is not None
                  and self._last_layout == (n, tuple(layout.forces)) else _EMPTY)
        M, N = (state.mass_matrix, state.nonlinear_effects) if dynamic else (_EMPTY_2D, _EMPTY)
        f_ub = np.array([c.force_upper_bound() for c in self.contacts.values()])
        H, g, A, b, C, lo, up, lb, ub, JtW, W = _native.assemble(
            state.kinematics, dynamic, Hqq, gq, lbq, ubq, contact_set, f_ub, state.v, self.contact_gain,
            M, N, Jd, d_lower, robot.tau_max if dynamic else _EMPTY, self.force_regularization,
            self.rate_regularization, last_f)
        self._wrench_maps = {}
        self._all_wrench_maps = W if dynamic else None  # every contact's map, columns as the forces in x
        return QPProblem(H, g, A, b, C, lo, up, lb, ub, layout, self.mode, JtW if dynamic else None,
                         diagonal_from=nv)

    def _ingredients(self, state: RobotState) -> _Ingredients:
        """Everything the formulations share: task cost, q̈ bounds, contact rows, J_Cᵀ Λ, damper rows."""
        nv = self.robot.nv
        dynamic = self.mode == "dynamic"
        contacts = list(self.contacts.values())
        self._wrench_maps = {}
        self._all_wrench_maps = None
        Hqq, gq, lb, ub = self._cost_and_bounds(state)
        nc = len(contacts)
        Jc = np.empty((6 * nc, nv))
        bc = np.empty(6 * nc)
        nf = sum(c.n_forces for c in contacts) if dynamic else 0
        JtW = np.empty((nv, nf))
        f_ub = np.empty(nf)
        col = 0
        for i, c in enumerate(contacts):  # non-sliding contacts (3), stabilised
            J = state.frame_jacobian(c.frame_id)
            Jc[6 * i:6 * i + 6] = J
            bc[6 * i:6 * i + 6] = state.frame_drift(c.frame_id)
            if dynamic:
                W = self._wrench_maps[c.name] = c.wrench_matrix(state)
                np.matmul(J.T, W, out=JtW[:, col:col + c.n_forces])
                f_ub[col:col + c.n_forces] = c.force_upper_bound()
                col += c.n_forces
        if nc:  # bc = −J̇q̇ − γ J q̇ (the world-aligned frame velocity is J q̇)
            bc *= -1.0
            bc -= self.contact_gain * (Jc @ state.v)
        Jd, d_lower = self._collision_rows(state)
        return _Ingredients(state, contacts, Hqq, gq, lb, ub, Jc, bc, JtW, f_ub, Jd, d_lower)

    def _layout(self, contacts: list[Contact], first: int, n_torque: int) -> VariableLayout:
        layout = VariableLayout(nv=self.robot.nv, n_torque=n_torque)
        offset = first + n_torque
        if self.mode == "dynamic":
            for c in contacts:
                layout.forces[c.name] = slice(offset, offset + c.n_forces)
                offset += c.n_forces
        return layout

    def _assemble(self, p: _Ingredients) -> QPProblem:
        """The ``kinematic``, ``reduced`` and ``full`` problems over x = (q̈[, u][, f])."""
        robot, nv, na = self.robot, self.robot.nv, self.robot.na
        dynamic = self.mode == "dynamic"
        full = dynamic and self.formulation == "full"
        layout = self._layout(p.contacts, nv, na if full else 0)
        f0 = nv + layout.n_torque
        nf = p.JtW.shape[1]
        n = f0 + nf
        n_dyn = (nv if full else 6) if dynamic else 0
        n_tau = na if dynamic and not full else 0
        n_coll = p.Jd.shape[0]

        if n == nv:  # kinematic mode: the q̈ block is the whole problem
            H, g, lb, ub = p.Hqq, p.gq, p.lb, p.ub
        else:
            H = np.zeros((n, n))
            H[:nv, :nv] = p.Hqq
            H.flat[f0 * (n + 1)::n + 1] = self.force_regularization  # diagonal of the force block
            g = np.zeros(n)
            g[:nv] = p.gq
            lb = np.empty(n)
            ub = np.empty(n)
            lb[:nv], ub[:nv] = p.lb, p.ub
            lb[nv:f0], ub[nv:f0] = -np.inf, np.inf
            lb[f0:], ub[f0:] = 0.0, p.f_ub

        A = np.zeros((n_dyn + p.Jc.shape[0], n))
        b = np.empty(A.shape[0])
        A[n_dyn:, :nv] = p.Jc
        b[n_dyn:] = p.bc
        C = np.zeros((n_tau + n_coll, n))
        lo = np.empty(C.shape[0])
        up = np.empty(C.shape[0])
        if dynamic:
            M, N = p.state.mass_matrix, p.state.nonlinear_effects
            if full:
                A[:nv, :nv] = M
                A[6:nv, layout.torque] = -np.eye(na)
                A[:nv, f0:] = -p.JtW
                b[:nv] = -N
                lb[layout.torque], ub[layout.torque] = -robot.tau_max, robot.tau_max
            else:
                A[:6, :nv] = M[:6]
                A[:6, f0:] = -p.JtW[:6]
                b[:6] = -N[:6]
                C[:na, :nv] = M[6:]
                C[:na, f0:] = -p.JtW[6:]
                lo[:na] = -robot.tau_max - N[6:]
                up[:na] = robot.tau_max - N[6:]
        C[n_tau:, :nv] = p.Jd
        lo[n_tau:] = p.d_lower
        up[n_tau:] = np.inf
        last = self._last_x
        if self.rate_regularization and last is not None and self._last_layout == (n, tuple(layout.forces)):
            # on the force coefficients (H, g are this tick's own arrays)
            H.flat[f0 * (n + 1)::n + 1] += self.rate_regularization
            g[f0:] -= self.rate_regularization * last[f0:]
        return QPProblem(H, g, A, b, C, lo, up, lb, ub, layout, self.mode, p.JtW if dynamic else None,
                         diagonal_from=None if full else f0)

    def _assemble_nullspace(self, p: _Ingredients) -> QPProblem:
        """The ``nullspace`` problem over x = (z, f), q̈ = q̈_p + Z z (see the module docstring)."""
        robot, na = self.robot, self.robot.na
        qp, Z = contact_null_space(p.Jc, p.bc)
        nz = Z.shape[1]
        nf = p.JtW.shape[1]
        n = nz + nf
        layout = self._layout(p.contacts, nz, 0)
        layout.nv = nz
        M, N = p.state.mass_matrix, p.state.nonlinear_effects
        H = np.zeros((n, n))
        HZ = p.Hqq @ Z
        H[:nz, :nz] = Z.T @ HZ
        H[np.arange(nz, n), np.arange(nz, n)] = self.force_regularization
        g = np.zeros(n)
        g[:nz] = Z.T @ (p.Hqq @ qp + p.gq)
        A = np.empty((6, n))
        A[:, :nz] = M[:6] @ Z
        A[:, nz:] = -p.JtW[:6]
        b = -N[:6] - M[:6] @ qp
        n_coll = p.Jd.shape[0]
        C = np.zeros((2 * na + n_coll, n))
        lo = np.empty(C.shape[0])
        up = np.empty(C.shape[0])
        C[:na, :nz] = M[6:] @ Z  # torque limits (5)
        C[:na, nz:] = -p.JtW[6:]
        tau_p = M[6:] @ qp + N[6:]
        lo[:na], up[:na] = -robot.tau_max - tau_p, robot.tau_max - tau_p
        C[na:2 * na, :nz] = Z[6:]  # joint limits (6)-(7)
        lo[na:2 * na], up[na:2 * na] = p.lb[6:] - qp[6:], p.ub[6:] - qp[6:]
        C[2 * na:, :nz] = p.Jd @ Z  # collision rows stay last (the relaxed fallback relies on it)
        lo[2 * na:] = p.d_lower - p.Jd @ qp
        up[2 * na:] = np.inf
        lb = np.full(n, -np.inf)
        ub = np.full(n, np.inf)
        lb[nz:], ub[nz:] = 0.0, p.f_ub
        return QPProblem(H, g, A, b, C, lo, up, lb, ub, layout, self.mode, p.JtW, Z=Z, qdd_offset=qp,
                         diagonal_from=nz)

    # ------------------------------------------------------------------------------------- solving
    def solve(self, state: RobotState) -> Solution:
        """Build and solve the QP at ``state``; advance contact hand-offs.

        Raises:
            QPError: the QP is infeasible or the solver failed (the error carries the problem).
        """
        t0 = time.perf_counter()
        problem = self.build(state)
        t1 = time.perf_counter()
        relaxed = False
        try:
            x = self.solver.solve(problem)
        except QPError:
            if self.mode != "dynamic":
                n_coll = len(self.collisions) if self.collisions is not None else 0
                if not n_coll:
                    raise
                x = self._relaxed_solver.solve(relaxed_problem(problem, n_coll, self.slack_weight))[: problem.shape[0]]
                self.relaxed_ticks += 1
            else:
                n_coll = len(self.collisions) if self.collisions is not None else 0
                try:
                    if not n_coll:
                        raise
                    x = self._relaxed_solver.solve(relaxed_problem(problem, n_coll, self.slack_weight))
                    self.relaxed_ticks += 1
                except QPError:
                    try:
                        x = self._relaxed_solver.solve(softened_problem(problem, 1e5))
                    except QPError:  # last resort: contacts in the cost, only the base dynamics hard
                        x = self._relaxed_solver.solve(minimal_problem(problem, 1e4))
                    self.softened_ticks += 1
                x = x[: problem.shape[0]]
            relaxed = True
        t2 = time.perf_counter()
        self.last_problem = problem
        layout = problem.layout
        nv = layout.nv
        qdd = problem.accelerations(x)
        nacc = problem.Z.shape[1] if problem.Z is not None else nv
        tau = None
        forces: dict[str, np.ndarray] = {}
        wrenches: dict[str, np.ndarray] = {}
        if self.mode == "dynamic":
            # project the solver's ~eps_abs negative coefficients onto f ≥ 0 before recovering u from them
            f = np.maximum(x[nacc + layout.n_torque:], 0.0)
            x[nacc + layout.n_torque:] = f
            if self.formulation == "full":
                tau = x[layout.torque].copy()
            else:
                assert problem.JtW is not None
                if problem.Z is None and state.kinematics is not None and self.compiled:
                    tau = _native.torques(state.mass_matrix, state.nonlinear_effects, problem.JtW, qdd, f)
                else:
                    tau = state.mass_matrix[6:] @ qdd + state.nonlinear_effects[6:] - problem.JtW[6:] @ f
            shift = nv - nacc
            all_maps = self._all_wrench_maps
            for name, sl in layout.forces.items():
                forces[name] = x[sl.start - shift:sl.stop - shift].copy()
                W = all_maps[:, sl.start - nv:sl.stop - nv] if all_maps is not None else self._wrench_maps[name]
                wrenches[name] = W @ forces[name]
        self.last_forces = dict(forces)
        for c in list(self.contacts.values()):
            c.advance()
            if c.releasing:
                if c.release_ticks_left <= 0:
                    del self.contacts[c.name]
                    self.last_forces.pop(c.name, None)
                else:
                    c.release_ticks_left -= 1
        if problem.Z is None:  # the solution as returned (f ≥ 0), for the rate regularisation
            self._last_x = x.copy()
            self._last_layout = (x.size, tuple(layout.forces))
        x_full = np.concatenate([qdd, x[nacc:]]) if problem.Z is not None else x
        return Solution(qdd.copy(), tau, forces, wrenches, x_full, build_time=t1 - t0, solve_time=t2 - t1,
                        iterations=self.solver.iterations, relaxed=relaxed)


def contact_null_space(Jc: np.ndarray, bc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q̈_p, Z): a solution of Jc q̈ = bc and an orthonormal basis of Jc's null space.

    A complete QR of Jcᵀ when the contact rows are independent (the usual case); an SVD otherwise.
    """
    k, nv = Jc.shape
    if k < nv:
        # Jcᵀ = Q R by Householder reflections (LAPACK geqrf); Q's last nv − k columns span the null space
        qr, tau, _, info = lapack.dgeqrf(Jc.T)
        diag = np.abs(qr.diagonal())
        if info == 0 and diag.min() > 1e-9 * diag.max():
            padded = np.zeros((nv, nv), order="F")
            padded[:, :k] = qr
            Q, _, info = lapack.dorgqr(padded, tau)
            if info == 0:
                y, info = lapack.dtrtrs(qr[:k], bc, lower=0, trans=1)  # R₁ᵀ y = bc (R₁ upper triangular)
                if info == 0:
                    return Q[:, :k] @ y, Q[:, k:]
    U, S, Vt = np.linalg.svd(Jc)
    rank = int(np.sum(1e-9 * S[0] < S))
    return Vt[:rank].T @ ((U[:, :rank].T @ bc) / S[:rank]), Vt[rank:].T


def softened_problem(problem: QPProblem, weight: float) -> QPProblem:
    """Every row but the 6 floating-base dynamics rows made soft: l − s ≤ C x ≤ u + s, |A_c x − b_c| ≤ s,
    with s ≥ 0 weighted ``weight``; box bounds stay hard. Feasible for any state (the base acceleration
    is free in the 6 dynamics rows)."""
    n, n_eq, n_in = problem.shape
    n_soft_eq = n_eq - 6
    k = n_in + n_soft_eq
    m = n + k
    H = np.zeros((m, m))
    H[:n, :n] = problem.H
    H[np.arange(n, m), np.arange(n, m)] = weight
    g = np.concatenate([problem.g, np.zeros(k)])
    A = np.zeros((6, m))
    A[:, :n] = problem.A[:6]
    rows = 2 * k
    C = np.zeros((rows, m))
    lo = np.full(rows, -np.inf)
    up = np.full(rows, np.inf)
    S = np.eye(k)
    Cs = np.vstack([problem.C, problem.A[6:]])
    ls = np.concatenate([problem.l, problem.b[6:]])
    us = np.concatenate([problem.u, problem.b[6:]])
    C[:k, :n], C[:k, n:], lo[:k] = Cs, S, ls  # C x + s ≥ l
    C[k:, :n], C[k:, n:], up[k:] = Cs, -S, us  # C x − s ≤ u
    lb = np.concatenate([problem.lb, np.zeros(k)])
    ub = np.concatenate([problem.ub, np.full(k, np.inf)])
    return QPProblem(H, g, A, problem.b[:6], C, lo, up, lb, ub, problem.layout, problem.mode, problem.JtW,
                     problem.Z, problem.qdd_offset)


def minimal_problem(problem: QPProblem, contact_weight: float) -> QPProblem:
    """The 6 floating-base dynamics rows and the box bounds kept; the contact rows as a cost term
    ``contact_weight·‖A_c x − b_c‖²``; every inequality row dropped (the backend clips torques). Always
    feasible and well conditioned: the last resort of a tick."""
    n = problem.H.shape[0]
    Ac, bc = problem.A[6:], problem.b[6:]
    H = problem.H + contact_weight * (Ac.T @ Ac)
    g = problem.g - contact_weight * (Ac.T @ bc)
    return QPProblem(H, g, problem.A[:6], problem.b[:6], np.zeros((0, n)), np.zeros(0), np.zeros(0),
                     problem.lb, problem.ub, problem.layout, problem.mode, problem.JtW, problem.Z,
                     problem.qdd_offset)


def relaxed_problem(problem: QPProblem, n_coll: int, weight: float) -> QPProblem:
    """The problem with a slack s ≥ 0 on each of its last ``n_coll`` inequality rows, cost weight·‖s‖²."""
    n, n_eq, n_in = problem.shape
    m = n + n_coll
    H = np.zeros((m, m))
    H[:n, :n] = problem.H
    H[np.arange(n, m), np.arange(n, m)] = weight
    A = np.zeros((n_eq, m))
    A[:, :n] = problem.A
    C = np.zeros((n_in, m))
    C[:, :n] = problem.C
    C[n_in - n_coll:, n:] = np.eye(n_coll)
    lb = np.concatenate([problem.lb, np.zeros(n_coll)])
    ub = np.concatenate([problem.ub, np.full(n_coll, np.inf)])
    return QPProblem(H, np.concatenate([problem.g, np.zeros(n_coll)]), A, problem.b, C, problem.l, problem.u,
                     lb, ub, problem.layout, problem.mode, problem.JtW, problem.Z, problem.qdd_offset)

"""The shared task stack: tasks, contacts and constraints assembled into one QP per tick.

Modes (paper, section II–III):

- ``kinematic`` (12): variables q̈; constraints (6)–(8). Active contacts, if any, are held by (3) alone.
- ``dynamic`` (13)/(16): variables q̈, u, f; constraints (2)–(8).

Dynamic formulations:

- ``reduced`` (default): u is eliminated. Only the 6 floating-base rows of (2) stay as equalities;
  u = M_a q̈ + N_a − (J_Cᵀ Λ f)_a is recovered from the actuated rows and (5) becomes rows on (q̈, f).
- ``full``: x = (q̈, u, f) with all nv rows of (2) as equalities and (5) as box bounds.

Collision rows (8) are hard. Where they conflict with the torque or joint limits (the QP is infeasible),
the tick is solved again with a non-negative slack on each collision row, weighted ``slack_weight`` in
the cost: the smallest violation of the damper that the limits allow. Such ticks are counted
(``relaxed_ticks``) and flagged in the solution, so a run reports them.

The non-sliding constraint (3) is used in the velocity-stabilised form
``J_C q̈ + J̇_C q̇ = −γ J_C q̇`` with γ = 1/Δt by default, which removes any measured contact velocity in one
control period instead of letting it drift.
"""

from __future__ import annotations

import math
import time
from typing import Literal, TypeVar

import numpy as np
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.tasks.base import Task
from mcret.tasks.collision import CollisionAvoidance
from mcret.tasks.contact import Contact
from mcret.tasks.limits import joint_acceleration_bounds
from mcret.tasks.problem import QPProblem, Solution, VariableLayout
from mcret.tasks.solver import ProxsuiteSolver, QPError, QpsolversSolver, make_solver

Mode = Literal["kinematic", "dynamic"]
T = TypeVar("T", bound=Task)


class TaskStack:
    """Tasks, contacts and constraints of the controller, turned into a QP at every tick.

    Args:
        robot: the robot model.
        dt: control period Δt [s].
        mode: ``"kinematic"`` or ``"dynamic"``.
        formulation: ``"reduced"`` (torques eliminated) or ``"full"``.
        solver: ``"proxsuite"`` or any qpsolvers name.
        contact_gain: γ of the stabilised contact constraint [1/s] (default 1/Δt).
        qdd_regularization: weight of ‖q̈‖² added to the cost.
        force_regularization: weight of ‖f‖² added to the cost [1/N²].
        slack_weight: weight of the collision-row slacks of a relaxed tick.
    """

    def __init__(self, robot: RobotModel, *, dt: float = 0.005, mode: Mode = "kinematic",
                 formulation: Literal["reduced", "full"] = "reduced", solver: str = "proxsuite",
                 contact_gain: float | None = None, qdd_regularization: float = 1e-6,
                 force_regularization: float = 1e-5, slack_weight: float = 1e8) -> None:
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
        self._relaxed_solver: ProxsuiteSolver | QpsolversSolver = make_solver(solver)
        self.fixed_base = False
        self.tasks: dict[str, Task] = {}
        self.contacts: dict[str, Contact] = {}
        self.collisions: CollisionAvoidance | None = None
        self.last_forces: dict[str, np.ndarray] = {}
        self.last_problem: QPProblem | None = None

    # ------------------------------------------------------------------------------ configuration
    def set_mode(self, mode: Mode) -> None:
        """Switch between the kinematic and dynamic QP."""
        if mode != self.mode:
            self.mode = mode
            self.solver.reset()

    def set_fixed_base(self, fixed: bool) -> None:
        """Hold the floating base still (the robot hangs on its lifter): q̈_base = −q̇_base/Δt."""
        self.fixed_base = fixed

    def add_task(self, task: T) -> T:
        """Add a task (its name must be new)."""
        if task.name in self.tasks:
            raise ValueError(f"the stack already has a task named {task.name!r}")
        self.tasks[task.name] = task
        return task

    def remove_task(self, name: str) -> Task:
        """Remove a task by name and return it."""
        try:
            return self.tasks.pop(name)
        except KeyError:
            raise KeyError(f"no task named {name!r}; tasks: {', '.join(self.tasks)}") from None

    def add_contact(self, contact: Contact) -> Contact:
        """Add a contact to the active set C (takes effect at the next build)."""
        if contact.name in self.contacts:
            raise ValueError(f"the stack already has a contact named {contact.name!r}")
        self.contacts[contact.name] = contact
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
    def _task_cost(self, state: RobotState, nv: int) -> tuple[np.ndarray, np.ndarray]:
        if not self.tasks:
            return np.zeros((nv, nv)), np.zeros(nv)
        parts = [t.least_squares(state) for t in self.tasks.values()]
        A = np.vstack([p[0] for p in parts])
        r = np.concatenate([p[1] for p in parts])
        return A.T @ A, -(A.T @ r)

    def build(self, state: RobotState) -> QPProblem:
        """Assemble the QP at ``state`` (the caller has run ``state.update``)."""
        robot, nv, na, dt = self.robot, self.robot.nv, self.robot.na, self.dt
        dynamic = self.mode == "dynamic"
        full = dynamic and self.formulation == "full"
        contacts = list(self.contacts.values())
        layout = VariableLayout(nv=nv, n_torque=na if full else 0)
        offset = nv + layout.n_torque
        if dynamic:
            for c in contacts:
                layout.forces[c.name] = slice(offset, offset + c.n_forces)
                offset += c.n_forces
        n = offset
        f0 = nv + layout.n_torque  # first force column
        nf = n - f0
        n_coll = len(self.collisions) if self.collisions is not None else 0
        n_dyn = (nv if full else 6) if dynamic else 0
        n_eq = n_dyn + 6 * len(contacts)
        n_tau = na if dynamic and not full else 0
        n_in = n_tau + n_coll

        H = np.zeros((n, n))
        g = np.zeros(n)
        Hqq, gq = self._task_cost(state, nv)
        H[:nv, :nv] = Hqq
        g[:nv] = gq
        diag = np.einsum("ii->i", H)  # a writable view of the diagonal
        diag[:nv] += self.qdd_regularization
        diag[f0:] += self.force_regularization

        lb = np.full(n, -np.inf)
        ub = np.full(n, np.inf)
        if self.fixed_base:
            lb[:6] = ub[:6] = -state.v[:6] / dt
        lb[6:nv], ub[6:nv] = joint_acceleration_bounds(state.q[7:], state.v[6:], robot.q_min[7:],
                                                       robot.q_max[7:], robot.v_max[6:], dt)

        A = np.zeros((n_eq, n))
        b = np.empty(n_eq)
        JtW = np.empty((nv, nf))
        row = n_dyn
        for c in contacts:  # non-sliding contacts (3), stabilised
            Jc = state.frame_jacobian(c.frame_id)
            A[row:row + 6, :nv] = Jc
            b[row:row + 6] = -state.frame_drift(c.frame_id) - self.contact_gain * state.frame_velocity(c.frame_id)
            row += 6
            if dynamic:
                sl = layout.forces[c.name]
                np.matmul(Jc.T, c.wrench_matrix(state), out=JtW[:, sl.start - f0:sl.stop - f0])
                lb[sl] = 0.0
                ub[sl] = c.force_upper_bound()

        C = np.zeros((n_in, n))
        lo = np.empty(n_in)
        up = np.empty(n_in)
        if dynamic:
            M, N = state.mass_matrix, state.nonlinear_effects
            if full:
                A[:nv, :nv] = M
                A[6:nv, layout.torque] = -np.eye(na)
                A[:nv, f0:] = -JtW
                b[:nv] = -N
                lb[layout.torque], ub[layout.torque] = -robot.tau_max, robot.tau_max
            else:
                A[:6, :nv] = M[:6]
                A[:6, f0:] = -JtW[:6]
                b[:6] = -N[:6]
                C[:na, :nv] = M[6:]
                C[:na, f0:] = -JtW[6:]
                lo[:na] = -robot.tau_max - N[6:]
                up[:na] = robot.tau_max - N[6:]
        if n_coll:
            assert self.collisions is not None
            self.collisions.update(state)
            Jd, lower = self.collisions.rows(state, dt)
            C[n_tau:, :nv] = Jd
            lo[n_tau:] = lower
            up[n_tau:] = np.inf
        return QPProblem(H, g, A, b, C, lo, up, lb, ub, layout, self.mode, JtW if dynamic else None)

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
            n_coll = len(self.collisions) if self.collisions is not None else 0
            if not n_coll:
                raise
            x = self._relaxed_solver.solve(relaxed_problem(problem, n_coll, self.slack_weight))[: problem.shape[0]]
            relaxed = True
            self.relaxed_ticks += 1
        t2 = time.perf_counter()
        self.last_problem = problem
        layout = problem.layout
        nv = layout.nv
        qdd = x[:nv]
        tau = None
        forces: dict[str, np.ndarray] = {}
        wrenches: dict[str, np.ndarray] = {}
        if self.mode == "dynamic":
            # project the solver's ~eps_abs negative coefficients onto f ≥ 0 before recovering u from them
            f = np.maximum(x[nv + layout.n_torque:], 0.0)
            x[nv + layout.n_torque:] = f
            if self.formulation == "full":
                tau = x[layout.torque].copy()
            else:
                assert problem.JtW is not None
                tau = state.mass_matrix[6:] @ qdd + state.nonlinear_effects[6:] - problem.JtW[6:] @ f
            for name, sl in layout.forces.items():
                forces[name] = x[sl].copy()
                wrenches[name] = self.contacts[name].wrench_matrix(state) @ forces[name]
        self.last_forces = dict(forces)
        for c in list(self.contacts.values()):
            if c.releasing:
                if c.release_ticks_left <= 0:
                    del self.contacts[c.name]
                    self.last_forces.pop(c.name, None)
                else:
                    c.release_ticks_left -= 1
        return Solution(qdd.copy(), tau, forces, wrenches, x, build_time=t1 - t0, solve_time=t2 - t1,
                        iterations=self.solver.iterations, relaxed=relaxed)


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
                     lb, ub, problem.layout, problem.mode, problem.JtW)

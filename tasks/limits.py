"""Joint position (6) and velocity (7) limits as bounds on q̈, with room left to stop before a limit."""

from __future__ import annotations

import numpy as np


def _stoppable_upper(gap: np.ndarray, v: np.ndarray, stop: np.ndarray, dt: float) -> np.ndarray:
    """The largest q̈ after which a joint ``gap`` short of its upper limit, moving at ``v`` towards it, can
    still stop at the limit decelerating at ``stop``: v₊² ≤ 2·stop·(gap − v Δt − ½ q̈ Δt²), v₊ = v + q̈ Δt.

    The condition is a quadratic in q̈ (Δt² q̈² + Δt (2v + stop Δt) q̈ + v² − 2 stop (gap − v Δt) ≤ 0); its
    larger root is the bound. Where that root is below −stop or there is none (the joint is already too
    fast to stop in time), the bound is −stop: brake as hard as the reserve allows, never more (a one-tick
    stop could ask for more torque than the joint has, and make the whole QP infeasible).
    """
    b = dt * (2.0 * v + stop * dt)
    c = v * v - 2.0 * stop * (gap - v * dt)
    disc = b * b - 4.0 * dt * dt * c
    root = (-b + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * dt * dt)
    return np.where(disc >= 0.0, np.maximum(root, -stop), -stop)


def joint_acceleration_bounds(q: np.ndarray, v: np.ndarray, q_min: np.ndarray, q_max: np.ndarray,
                              v_max: np.ndarray, dt: float,
                              stop: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the actuated q̈ from constraints (6) and (7).

    (6): (q_min − q − q̇Δt)/(½Δt²) ≤ q̈ ≤ (q_max − q − q̇Δt)/(½Δt²) keeps q_{k+1} = q + q̇Δt + ½q̈Δt² inside the
    joint range; (7): (−q̇_max − q̇)/Δt ≤ q̈ ≤ (q̇_max − q̇)/Δt keeps q̇_{k+1} inside the velocity range.
    With ``stop``, (6) is replaced by its viable form: after the tick the joint must still be able to stop
    before the limit with a deceleration of at most ``stop`` (see :func:`_stoppable_upper`), so a joint
    is slowed down as it nears a limit instead of being stopped in one tick when it reaches it.
    Where a measured state lies outside the range (simulation drift), the bounds can conflict; the
    velocity bound then wins, so the QP stays feasible and the joint is brought back as fast as allowed.

    Args:
        q: actuated joint positions (na,) [rad].
        v: actuated joint velocities (na,) [rad/s].
        q_min, q_max: position limits (na,) [rad].
        v_max: velocity limits (na,) [rad/s].
        dt: control period Δt [s].
        stop: the deceleration kept in reserve to stop before a limit [rad/s²], scalar or (na,); None for
            the one-tick bound (6) alone.

    Returns:
        (lower, upper) bounds on the actuated q̈ [rad/s²].
    """
    h = 0.5 * dt * dt
    lo_pos = (q_min - q - v * dt) / h
    hi_pos = (q_max - q - v * dt) / h
    if stop is not None:
        a = np.broadcast_to(np.asarray(stop, dtype=float), q.shape)
        inside = (q <= q_max) & (q >= q_min)
        hi_pos = np.where(inside, _stoppable_upper(q_max - q, v, a, dt), hi_pos)
        lo_pos = np.where(inside, -_stoppable_upper(q - q_min, -v, a, dt), lo_pos)
    lo_vel = (-v_max - v) / dt
    hi_vel = (v_max - v) / dt
    lower = np.maximum(lo_pos, lo_vel)
    upper = np.minimum(hi_pos, hi_vel)
    bad = lower > upper
    if bad.any():
        # outside the position range: keep the velocity-limit side that brings the joint back
        above = bad & (q + v * dt > q_max)
        below = bad & ~above
        upper[above] = lower[above] = np.maximum(hi_pos[above], lo_vel[above])
        lower[below] = upper[below] = np.minimum(lo_pos[below], hi_vel[below])
    return lower, upper

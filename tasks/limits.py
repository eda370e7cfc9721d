"""Joint position (6) and velocity (7) limits as bounds on q̈."""

from __future__ import annotations

import numpy as np


def joint_acceleration_bounds(q: np.ndarray, v: np.ndarray, q_min: np.ndarray, q_max: np.ndarray,
                              v_max: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the actuated q̈ from constraints (6) and (7).

    (6): (q_min − q − q̇Δt)/(½Δt²) ≤ q̈ ≤ (q_max − q − q̇Δt)/(½Δt²) keeps q_{k+1} = q + q̇Δt + ½q̈Δt² inside the
    joint range; (7): (−q̇_max − q̇)/Δt ≤ q̈ ≤ (q̇_max − q̇)/Δt keeps q̇_{k+1} inside the velocity range.
    Where a measured state lies outside the range (simulation drift), the two can conflict; the velocity
    bound then wins, so the QP stays feasible and the joint is brought back as fast as allowed.

    Args:
        q: actuated joint positions (na,) [rad].
        v: actuated joint velocities (na,) [rad/s].
        q_min, q_max: position limits (na,) [rad].
        v_max: velocity limits (na,) [rad/s].
        dt: control period Δt [s].

    Returns:
        (lower, upper) bounds on the actuated q̈ [rad/s²].
    """
    h = 0.5 * dt * dt
    lo_pos = (q_min - q - v * dt) / h
    hi_pos = (q_max - q - v * dt) / h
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

"""The safety layer every hardware backend puts between the controller and the robot.

- A command is never NaN: a non-finite command is refused (the run fails, nothing is sent).
- Joint positions are clamped to the joint limits, and each period's step to what the velocity limits
  allow (|Δq| ≤ v_max Δt); velocities to ±v_max.
- Soft start: over the first ``soft_start`` seconds the command moves from the encoders measured at
  connection to the controller's command along a minimum-jerk blend, so the first command never jumps.
- The watchdog (in the backend's receive loop) stops commanding when the sensors go silent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mcret.errors import RunFailed


@dataclass
class SafetyStats:
    """What the safety layer did during a run."""

    commands: int = 0
    position_clamped: int = 0  # commands with at least one joint clamped to its limits
    step_clamped: int = 0  # commands with at least one joint step limited by its velocity limit
    worst_limit_excess: float = 0.0  # largest requested excursion beyond a joint limit [rad]

    def as_dict(self) -> dict[str, float | int]:
        """For the run summary."""
        return dict(self.__dict__)


@dataclass
class CommandSafety:
    """Clamp, rate-limit and soft-start joint commands (hardware joint order).

    Args:
        names: joint names, in the order of the vectors.
        q_min, q_max: position limits [rad].
        v_max: velocity limits [rad/s].
        dt: control period [s].
        soft_start: blend duration [s] (0: none).
    """

    names: list[str]
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    dt: float
    soft_start: float = 2.0
    stats: SafetyStats = field(default_factory=SafetyStats)

    def __post_init__(self) -> None:
        self._start: np.ndarray | None = None
        self._last: np.ndarray | None = None
        self._elapsed = 0.0

    def begin(self, measured: np.ndarray) -> None:
        """Start from the measured encoders."""
        self._start = np.clip(np.asarray(measured, dtype=float), self.q_min, self.q_max)
        self._last = self._start.copy()
        self._elapsed = 0.0

    def filter(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The command actually sent for the controller's (q, v).

        Raises:
            RunFailed: the command is not finite (nothing may be sent).
        """
        if self._start is None or self._last is None:
            raise RuntimeError("CommandSafety.begin must be called with the measured encoders first")
        q = np.asarray(q, dtype=float)
        v = np.zeros_like(q) if v is None else np.asarray(v, dtype=float)
        bad = np.flatnonzero(~np.isfinite(q) | ~np.isfinite(v))
        if bad.size:
            raise RunFailed(f"refusing a non-finite command for joint {self.names[int(bad[0])]} "
                            f"(q = {q[bad[0]]}, v = {v[bad[0]]}); nothing was sent")
        self._elapsed += self.dt
        if self.soft_start > 0 and self._elapsed < self.soft_start:
            s = self._elapsed / self.soft_start
            blend = 10 * s**3 - 15 * s**4 + 6 * s**5
            q = self._start + blend * (q - self._start)
            v = blend * v
        clamped = np.clip(q, self.q_min, self.q_max)
        excess = float(np.max(np.abs(clamped - q))) if q.size else 0.0
        if excess > 0:
            self.stats.position_clamped += 1
            self.stats.worst_limit_excess = max(self.stats.worst_limit_excess, excess)
        step = self.v_max * self.dt
        limited = np.clip(clamped, self._last - step, self._last + step)
        if np.any(limited != clamped):
            self.stats.step_clamped += 1
        self._last = limited
        self.stats.commands += 1
        return limited, np.clip(v, -self.v_max, self.v_max)

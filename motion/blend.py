"""A reference that starts where a link is, at rest, and blends into the human reference (minimum jerk).

Tracking starts from the posture Init reached, which differs from the first human reference wherever that
reference was out of reach, and from a robot standing still, while a recording may start in the middle
of a movement. For a link at p₀ whose reference is r(t), the blended reference is the moving average

    x(t) = p₀ + s(t / T) · (r(t) − p₀),    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵  (s = 1 for τ ≥ 1)

so x(0) = p₀, ẋ(0) = 0 and ẍ(0) = 0 (s'(0) = s''(0) = 0) whatever the recording does at t = 0, x stays
between where the link was and where the person's is, and x = r from t = T on. Its velocity and
acceleration are differentiated exactly, so the feed-forward stays consistent.
"""

from __future__ import annotations

import numpy as np

from mcret.motion.references import References


def fade(tau: float) -> tuple[float, float, float]:
    """Minimum-jerk fade w(τ) from 1 to 0 on τ ∈ [0, 1], and its first and second derivatives in τ."""
    if tau >= 1.0:
        return 0.0, 0.0, 0.0
    tau = max(tau, 0.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = 30 * tau**2 - 60 * tau**3 + 30 * tau**4
    dds = 60 * tau - 180 * tau**2 + 120 * tau**3
    return 1.0 - s, -ds, -dds


class BlendedReferences:
    """Wrap link references so that the given tracks start from given positions.

    Args:
        inner: the references to blend into.
        start: track name → world position [m] where the track starts at t = 0.
        duration: blend time T [s] (0: no blend).
    """

    def __init__(self, inner: References, start: dict[str, np.ndarray], duration: float) -> None:
        self.inner = inner
        self.end = inner.end
        self.duration = float(duration)
        self.start = {name: np.asarray(p, dtype=float).copy() for name, p in start.items()}
        self.offsets = {name: p - inner.sample(name, 0.0)[0] for name, p in self.start.items()}

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track at time t [s]."""
        p, v, a = self.inner.sample(name, t)
        p0 = self.start.get(name)
        if p0 is None or self.duration <= 0.0 or t >= self.duration:
            return p, v, a
        w, dw, ddw = fade(t / self.duration)
        T = self.duration
        s, ds, dds = 1.0 - w, -dw / T, -ddw / T**2  # s(t/T) and its time derivatives
        gap = p - p0
        return p0 + s * gap, ds * gap + s * v, dds * gap + 2.0 * ds * v + s * a

    def offset(self, name: str) -> float:
        """Distance [m] between where the track starts and its reference at t = 0."""
        offset = self.offsets.get(name)
        return 0.0 if offset is None else float(np.linalg.norm(offset))

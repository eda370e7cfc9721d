"""A reference that starts where a link is, at rest, and blends into the human reference (minimum jerk).

Tracking starts from the posture Init reached, which differs from the first human reference wherever that
reference was out of reach, and from a robot standing still, while a recording may start in the middle
of a movement. For a link at p₀ whose reference is r(t), the blended reference is

    x(t) = r(t) + c(t) · w(t / T),   c(t) = p₀ − r(0) − ṙ(0) t − r̈(0) t²/2,   w(τ) = 1 − (10τ³ − 15τ⁴ + 6τ⁵)

(w = 0 for τ ≥ 1): x(0) = p₀, ẋ(0) = 0 and ẍ(0) = 0, since w'(0) = w''(0) = 0. Its velocity and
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
        self.offsets: dict[str, np.ndarray] = {}
        self._rates: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, p in start.items():
            r0, v0, a0 = inner.sample(name, 0.0)
            self.offsets[name] = np.asarray(p, dtype=float) - r0
            self._rates[name] = (np.asarray(v0, dtype=float), np.asarray(a0, dtype=float))

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track at time t [s]."""
        p, v, a = self.inner.sample(name, t)
        offset = self.offsets.get(name)
        if offset is None or self.duration <= 0.0 or t >= self.duration:
            return p, v, a
        w, dw, ddw = fade(t / self.duration)
        T = self.duration
        v0, a0 = self._rates[name]
        c = offset - v0 * t - 0.5 * a0 * t**2  # c(t), ċ(t), c̈
        dc = -v0 - a0 * t
        dw, ddw = dw / T, ddw / T**2
        return p + c * w, v + dc * w + c * dw, a - a0 * w + 2.0 * dc * dw + c * ddw

    def offset(self, name: str) -> float:
        """Distance [m] between where the track starts and its reference at t = 0."""
        offset = self.offsets.get(name)
        return 0.0 if offset is None else float(np.linalg.norm(offset))

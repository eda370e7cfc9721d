"""A reference that starts where a link is and blends into the human reference (minimum jerk).

Tracking starts from the posture Init reached, which differs from the first human reference wherever that
reference was out of reach. For a link at p₀ whose reference is r(t), the blended reference is

    x(t) = r(t) + (p₀ − r(0)) · w(t / T),    w(τ) = 1 − (10τ³ − 15τ⁴ + 6τ⁵)  (w = 0 for τ ≥ 1)

with its velocity and acceleration differentiated exactly, so the feed-forward stays consistent.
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
        self.offsets = {name: np.asarray(p, dtype=float) - inner.sample(name, 0.0)[0] for name, p in start.items()}

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track at time t [s]."""
        p, v, a = self.inner.sample(name, t)
        offset = self.offsets.get(name)
        if offset is None or self.duration <= 0.0 or t >= self.duration:
            return p, v, a
        w, dw, ddw = fade(t / self.duration)
        T = self.duration
        return p + offset * w, v + offset * (dw / T), a + offset * (ddw / T**2)

    def offset(self, name: str) -> float:
        """Distance [m] between where the track starts and its reference at t = 0."""
        offset = self.offsets.get(name)
        return 0.0 if offset is None else float(np.linalg.norm(offset))

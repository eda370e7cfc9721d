"""Online contact-event detection: the offline extractor's cues, causally, with a short confirmation delay.

Per (link, surface) pair and per sample (no look-ahead): the raw distance of the human contact point to
the surface and its speed (a line through the last 0.1 s). A contact starts when the point has stayed
closer than ``enter_distance`` and slower than ``max_speed`` for ``delay`` seconds, and ends when it has
stayed farther than ``leave_distance`` for ``delay`` seconds. Each event is reported at detection with an
estimate of when it happened: the offline hinge fit (:mod:`mcret.motion.events`) over the buffered past
samples.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from mcret.environment.scene import SceneSurface
from mcret.motion.events import ContactEvent, DetectionParams, _boundary_time, surface_distance


@dataclass
class _Pair:
    inside: bool = False
    since: float | None = None  # when the current candidate change started
    pending_time: float = 0.0  # when the last confirmed change's candidate began [s]
    buffer: deque[tuple[float, float, np.ndarray]] = field(default_factory=lambda: deque(maxlen=512))


@dataclass
class DetectedEvent:
    """An online event: the η it adds, and when it was detected [s]."""

    event: ContactEvent
    detected_at: float


class OnlineDetector:
    """Feed samples with :meth:`update`; it returns the contact changes confirmed by that sample.

    Args:
        surfaces: surface name → surface in the recording frame.
        params: the offline extractor's thresholds.
        delay: confirmation delay [s] (the only look-behind the decision needs).
        initial: link → surface it touches at the start (known contacts).

    An event is returned as soon as it is confirmed (its ``t`` is then the detection time: the controller
    acts on it at once); its estimated time is computed ``delay`` seconds later, once samples on both
    sides of the change are buffered, and recorded in :attr:`detected`.
    """

    def __init__(self, surfaces: dict[str, SceneSurface], params: DetectionParams | None = None,
                 delay: float = 0.1, initial: dict[str, str] | None = None) -> None:
        self.surfaces = surfaces
        self.params = params or DetectionParams()
        self.delay = delay
        self._pending: list[tuple[_Pair, str, str, str, float]] = []  # events waiting for their time estimate
        self.pairs: dict[tuple[str, str], _Pair] = {}
        self.initial = dict(initial or {})
        self.detected: list[DetectedEvent] = []

    def _pair(self, link: str, surface: str) -> _Pair:
        key = (link, surface)
        if key not in self.pairs:
            self.pairs[key] = _Pair(inside=self.initial.get(link) == surface)
        return self.pairs[key]

    def update(self, t: float, points: dict[str, np.ndarray]) -> list[ContactEvent]:
        """One sample at time t [s]: link → contact point (recording frame) [m]."""
        out = []
        p = self.params
        for link, point in points.items():
            for name, surface in self.surfaces.items():
                pair = self._pair(link, name)
                d = float(surface_distance(point[None, :], surface, p.edge_margin)[0])
                pair.buffer.append((t, d, np.asarray(point, dtype=float).copy()))
                speed = self._speed(pair)
                # free: close and slow; in contact: far
                candidate = (d > p.leave_distance) if pair.inside else (d < p.enter_distance and speed < p.max_speed)
                if not candidate:
                    pair.since = None
                    continue
                if pair.since is None:
                    pair.since = t
                if t - pair.since + 1e-9 >= self.delay:
                    pair.inside = not pair.inside
                    kind = "enter" if pair.inside else "leave"
                    self._pending.append((pair, link, name, kind, t))
                    pair.pending_time = pair.since
                    pair.since = None
                    out.append(ContactEvent(link, name, t, kind))
        self._estimate(t)
        return out

    def _estimate(self, now: float, final: bool = False) -> None:
        keep = []
        for pair, link, name, kind, detected in self._pending:
            if final or now - detected + 1e-9 >= self.delay:
                self.detected.append(DetectedEvent(ContactEvent(link, name, self._when(pair, kind), kind), detected))
            else:
                keep.append((pair, link, name, kind, detected))
        self._pending = keep

    def finish(self) -> list[DetectedEvent]:
        """Estimate the events still waiting (end of the data) and return every detected event."""
        self._estimate(0.0, final=True)
        return self.detected

    @staticmethod
    def _speed(pair: _Pair, window: float = 0.1) -> float:
        buf = pair.buffer
        t_end = buf[-1][0]
        recent = [(t, x) for t, _, x in buf if t_end - t <= window]
        if len(recent) < 3:
            return 0.0
        t = np.array([r[0] for r in recent])
        x = np.array([r[1] for r in recent])
        A = np.column_stack([np.ones_like(t), t - t[-1]])
        coef, *_ = np.linalg.lstsq(A, x, rcond=None)
        return float(np.linalg.norm(coef[1]))

    def _when(self, pair: _Pair, kind: str) -> float:
        """The offline hinge fit (:func:`mcret.motion.events._boundary_time`) on the buffered samples."""
        times = np.array([b[0] for b in pair.buffer])
        raw = np.array([b[1] for b in pair.buffer])
        index = int(np.clip(np.searchsorted(times, pair.pending_time), 0, times.size - 1))
        if times.size < 5:
            return float(times[index])
        near = raw < 0.5 * self.params.enter_distance
        side = near[index:] if kind == "enter" else near[:index]
        values = raw[index:][side] if kind == "enter" else raw[:index][side]
        level = float(np.median(values[:30] if kind == "enter" else values[-30:])) if values.size >= 3 else 0.0
        return _boundary_time(times, raw, raw, level, index, -1 if kind == "enter" else +1, self.params)


def compare(online: list[ContactEvent], offline: list[ContactEvent], tolerance: float = 0.15) -> dict[str, object]:
    """Precision, recall and per-event timing error of online events against the offline ones.

    An online event matches the first unmatched offline event of the same link, surface and type within
    ``tolerance`` seconds.
    """
    used: set[int] = set()
    pairs = []
    for e in online:
        best = None
        for j, o in enumerate(offline):
            if j in used or (o.link, o.surface, o.type) != (e.link, e.surface, e.type):
                continue
            if abs(o.t - e.t) <= tolerance and (best is None or abs(o.t - e.t) < abs(offline[best].t - e.t)):
                best = j
        if best is not None:
            used.add(best)
            pairs.append((e, offline[best]))
    matched = len(pairs)
    return {"online": len(online), "offline": len(offline), "matched": matched,
            "precision": matched / len(online) if online else 1.0,
            "recall": matched / len(offline) if offline else 1.0,
            "timing_errors_s": [round(e.t - o.t, 4) for e, o in pairs],
            "events": [{"link": e.link, "surface": e.surface, "type": e.type, "online_t": round(e.t, 3),
                        "offline_t": round(o.t, 3)} for e, o in pairs]}

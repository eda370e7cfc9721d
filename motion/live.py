"""Live link references from the MVN network stream (the controller's ``References`` for a live motion).

The mapping is the offline one (:mod:`mcret.motion.mapping`): contact points relative to the pelvis pose
of the first sample received, scaled (``auto``: pelvis heights), placed at the robot's nominal base.
Velocities come from a causal least-squares line through the last ``velocity_window`` seconds of samples
(no look-ahead: the feed-forward of eq. 9 without the future).

Stalls: when no sample has arrived for ``silence`` seconds the targets freeze (zero velocity) and the robot
holds; when samples come back, the targets blend from where they froze to the live ones over ``resume``
seconds (minimum-jerk), so tracking resumes smoothly.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from mcret.errors import InputError, RunFailed
from mcret.motion.mapping import SegmentPoint, _rotation
from mcret.motion.mvn_stream import MVN_SEGMENTS, MvnReceiver, Sample


class LiveReferences:
    """References that follow the newest streamed sample.

    Args:
        receiver: a started :class:`MvnReceiver`.
        points: track name → human contact point (MVN segment names, offsets in the segment frame).
        robot_base: robot base position at its nominal pose [m].
        robot_base_height: robot base height above its soles, for ``scale="auto"`` [m].
        scale: ``"auto"`` or a number.
        pelvis: the pelvis segment.
        floor: floor height in the recording frame [m].
        silence: stall threshold [s].
        resume: blend time after a stall [s].
        velocity_window: span of the causal velocity fit [s].
        clock: wall-clock time source, the receiver's arrival times' clock (tests inject one).
    """

    end = math.inf

    def __init__(self, receiver: MvnReceiver, points: dict[str, SegmentPoint], robot_base: np.ndarray,
                 robot_base_height: float, scale: float | str = "auto", pelvis: str = "Pelvis", floor: float = 0.0,
                 silence: float = 0.2, resume: float = 0.5, velocity_window: float = 0.1,
                 clock: Callable[[], float] = time.time) -> None:
        for name, point in points.items():
            if point.segment not in MVN_SEGMENTS:
                raise InputError(f"link {name}: {point.segment!r} is not an MVN segment")
        self.receiver = receiver
        self.points = points
        self.base = np.asarray(robot_base, dtype=float)
        self.base_height = robot_base_height
        self.scale_option = scale
        self.pelvis = MVN_SEGMENTS.index(pelvis)
        self.floor = floor
        self.silence, self.resume, self.window = silence, resume, velocity_window
        self.clock = clock
        self.names = list(points)
        self.scale = float("nan")
        self._origin: tuple[np.ndarray, float] | None = None
        self._origin_targets: dict[str, np.ndarray] = {}
        self._history: dict[str, deque[tuple[float, np.ndarray]]] = {n: deque() for n in points}
        self._counter = -1
        self._frozen: dict[str, np.ndarray] = {}
        self._resume_start: float | None = None
        self.stalled = False
        self.stalls = 0
        self.last_arrival: float | None = None  # arrival time of the sample behind the latest targets

    def wait_first(self, timeout: float) -> None:
        """Block until the first sample (the mapping's origin) arrives.

        Raises:
            RunFailed: nothing arrived in time.
        """
        first = self.receiver.wait(timeout)
        if first is None:
            raise RunFailed(f"no MVN data on udp://{self.receiver.host}:{self.receiver.port} within {timeout} s "
                            f"(is the streamer sending to this port, character {self.receiver.character}?)")
        self._set_origin(first)

    def _set_origin(self, sample: Sample) -> None:
        pelvis = sample.positions[self.pelvis]
        R = _rotation(sample.quaternions[self.pelvis])
        self._origin = (pelvis.copy(), float(math.atan2(R[1, 0], R[0, 0])))
        self.last_arrival = sample.arrival
        height = float(pelvis[2]) - self.floor
        if self.scale_option == "auto":
            if height <= 0.05:
                raise InputError(f"the first streamed sample has the pelvis {height:.3f} m above the floor: "
                                 "scale: auto needs a standing person (or give a number)")
            self.scale = self.base_height / height
        else:
            self.scale = float(self.scale_option)
        self._origin_targets = {name: self._map(sample, point) for name, point in self.points.items()}

    def human_points(self, sample: Sample) -> dict[str, np.ndarray]:
        """Each track's human contact point in the recording frame [m] (for online contact detection)."""
        out = {}
        for name, point in self.points.items():
            k = MVN_SEGMENTS.index(point.segment)
            out[name] = sample.positions[k] + _rotation(sample.quaternions[k]) @ point.offset
        return out

    def _map(self, sample: Sample, point: SegmentPoint) -> np.ndarray:
        assert self._origin is not None
        k = MVN_SEGMENTS.index(point.segment)
        c = sample.positions[k] + _rotation(sample.quaternions[k]) @ point.offset
        P, psi = self._origin
        d = c - P
        cz, sz = math.cos(-psi), math.sin(-psi)
        local = np.array([cz * d[0] - sz * d[1], sz * d[0] + cz * d[1], d[2]])
        return self.base + self.scale * local

    def _update(self) -> None:
        sample = self.receiver.latest()
        now = self.clock()
        if sample is None:
            return
        if self._origin is None:
            self._set_origin(sample)
        if sample.counter != self._counter:
            if self.stalled:  # data is back: blend from the frozen targets
                self.stalled = False
                self._resume_start = now
                for h in self._history.values():
                    h.clear()
            self._counter = sample.counter
            self.last_arrival = sample.arrival
            for name, point in self.points.items():
                h = self._history[name]
                h.append((sample.time_code / 1000.0, self._map(sample, point)))
                while len(h) > 2 and h[-1][0] - h[0][0] > self.window:
                    h.popleft()
        elif not self.stalled and now - sample.arrival > self.silence:
            self.stalled = True
            self.stalls += 1
            self._frozen = {name: self._live(name)[0] for name in self.points}

    def _live(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        h = self._history[name]
        if not h:
            return self._frozen.get(name, self.base.copy()), np.zeros(3)
        if len(h) < 3:
            return h[-1][1].copy(), np.zeros(3)
        t = np.array([x[0] for x in h])
        p = np.array([x[1] for x in h])
        tc = t - t[-1]
        A = np.column_stack([np.ones_like(tc), tc])
        coef, *_ = np.linalg.lstsq(A, p, rcond=None)
        return h[-1][1].copy(), coef[1]

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track: at t ≤ 0 (before tracking starts: initialisation)
        the reference pose of the first sample; afterwards the newest data (``t`` is otherwise ignored)."""
        if t <= 0.0 and self._origin_targets:
            return self._origin_targets[name].copy(), np.zeros(3), np.zeros(3)
        self._update()
        if self.stalled:
            return self._frozen[name].copy(), np.zeros(3), np.zeros(3)
        p, v = self._live(name)
        if self._resume_start is not None and name in self._frozen:
            s = min(1.0, (self.clock() - self._resume_start) / self.resume) if self.resume > 0 else 1.0
            if s >= 1.0:
                self._resume_start = None
            else:
                blend = 10 * s**3 - 15 * s**4 + 6 * s**5
                return self._frozen[name] + blend * (p - self._frozen[name]), blend * v, np.zeros(3)
        return p, v, np.zeros(3)

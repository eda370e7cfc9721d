"""Whole-body segment references from a human skeleton: torso and head frames, upper-arm and forearm directions.

Every quantity is built from joint positions only, through the skeleton roles of
:mod:`mcret.motion.conventions`, so that any skeleton (MVN, Xsens BVH, CMU) gives the same targets for the same
posture whatever its segment axes and rest pose (``docs/whole_body.md``):

- a *frame* segment (torso: pelvis → neck, head: neck → head) has its z axis along that segment, its y axis
  along the shoulder line (left shoulder − right shoulder, made normal to z) and x = y × z: the identity for
  a person standing upright facing +x;
- a *direction* segment (an upper arm: shoulder → elbow, a forearm: elbow → wrist) is the unit vector along it.

Both are turned by the person's heading (the yaw the link references are aligned with) into the robot's world.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from mcret.motion.conventions import find_role
from mcret.motion.mapping import SmoothingSpec, smooth
from mcret.motion.model import Motion

FRAMES: dict[str, tuple[str, str]] = {"torso": ("pelvis", "neck"), "head": ("neck", "head")}
DIRECTIONS: dict[str, tuple[str, str]] = {
    "right_upper_arm": ("right_shoulder", "right_elbow"), "right_forearm": ("right_elbow", "right_wrist"),
    "left_upper_arm": ("left_shoulder", "left_elbow"), "left_forearm": ("left_elbow", "left_wrist"),
}
SEGMENTS: tuple[str, ...] = (*FRAMES, *DIRECTIONS)
ROBOT_FRAMES = {"torso": "chest", "head": "head"}  # frame segment → the robot skeleton role of its link


def roles_needed(segments: Iterable[str]) -> list[str]:
    """The robot skeleton roles (``skeleton:`` keys of a robot module) the given segments need."""
    roles: list[str] = []
    for name in segments:
        for role in (ROBOT_FRAMES[name],) if name in FRAMES else DIRECTIONS[name]:
            if role not in roles:
                roles.append(role)
    return roles
SegmentKind = Literal["frame", "direction"]


def kind_of(segment: str) -> SegmentKind:
    """``frame`` (an orientation) or ``direction`` (a unit vector)."""
    return "frame" if segment in FRAMES else "direction"


def upright_frames(up: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations with z along ``up`` (T, 3) and y along ``lateral`` (T, 3) made normal to it."""
    z = up / np.linalg.norm(up, axis=1, keepdims=True)
    y = lateral - z * np.sum(lateral * z, axis=1, keepdims=True)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=2)


@dataclass
class SegmentTrack:
    """One segment's reference: values (T, 3, 3) rotations or (T, 3) unit vectors, and their rates (T, 3):
    the angular velocity [rad/s] of a frame, the time derivative [1/s] of a direction."""

    kind: SegmentKind
    values: np.ndarray
    rates: np.ndarray
    steps: np.ndarray | None = None  # frames: log₃(R_iᵀ R_{i+1}) of each interval (T−1, 3), computed once


class SegmentReferences:
    """Segment references of a recording, in the robot's world, sampled at tracking time t.

    Args:
        motion: the recording (z up, metres).
        yaw: (T,) the person's heading [rad] the references are turned by (−yaw about z).
        smoothing: the Savitzky–Golay settings of the link references.
        segments: which of :data:`SEGMENTS` to build (those whose roles the skeleton lacks are left out).
    """

    def __init__(self, motion: Motion, yaw: np.ndarray, smoothing: SmoothingSpec,
                 segments: tuple[str, ...] = SEGMENTS) -> None:
        self.times = motion.times
        self.end = motion.duration
        c, s = np.cos(-np.asarray(yaw, dtype=float)), np.sin(-np.asarray(yaw, dtype=float))

        def turned(v: np.ndarray) -> np.ndarray:
            return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)

        def position(role: str) -> np.ndarray | None:
            name = find_role(motion.segments, role)
            return None if name is None else motion.positions[:, motion.index(name)]

        def between(a: str, b: str) -> np.ndarray | None:
            pa, pb = position(a), position(b)
            return None if pa is None or pb is None else turned(smooth(pb - pa, motion.rate, smoothing)[0])

        self.tracks: dict[str, SegmentTrack] = {}
        self._bracket_t = float("nan")
        self._bracket = (0, 0.0)
        shoulders = between("right_shoulder", "left_shoulder")
        for name in segments:
            if name in FRAMES:
                up = between(*FRAMES[name])
                if up is None or shoulders is None:
                    continue
                R = upright_frames(up, shoulders)
                steps = np.array([pin.log3(R[k].T @ R[k + 1]) for k in range(R.shape[0] - 1)]).reshape(-1, 3)
                self.tracks[name] = SegmentTrack("frame", R, _angular_rates(R, self.times), steps)
            else:
                d = between(*DIRECTIONS[name])
                if d is None:
                    continue
                u = d / np.linalg.norm(d, axis=1, keepdims=True)
                self.tracks[name] = SegmentTrack("direction", u, np.gradient(u, self.times, axis=0))

    @property
    def names(self) -> list[str]:
        """The segments this recording gives."""
        return list(self.tracks)

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(value, rate) of a segment at time t [s] (held outside the recording)."""
        track = self.tracks[name]
        times = self.times
        if t <= times[0] or t >= times[-1]:
            k = 0 if t <= times[0] else times.size - 1
            return track.values[k].copy(), np.zeros(3)
        if self._bracket_t != t:  # the same t for every segment of a tick: one search
            i = min(int(np.searchsorted(times, t, side="right")) - 1, times.size - 2)
            self._bracket = (i, float((t - times[i]) / (times[i + 1] - times[i])))
            self._bracket_t = t
        i, w = self._bracket
        if w < 1e-9:  # on a frame (a batch controlled at the motion's own rate)
            return track.values[i].copy(), track.rates[i].copy()
        rate = (1 - w) * track.rates[i] + w * track.rates[i + 1]
        if track.kind == "frame":
            Ri = track.values[i]
            step = track.steps[i] if track.steps is not None else pin.log3(Ri.T @ track.values[i + 1])
            return Ri @ pin.exp3(w * step), rate
        u = (1 - w) * track.values[i] + w * track.values[i + 1]
        return u / np.linalg.norm(u), rate


def _exp3_many(w: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of (N, 3) rotation vectors (Rodrigues' formula, series near zero)."""
    theta = np.linalg.norm(w, axis=1)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(theta) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(theta)) / safe**2)
    K = np.zeros((w.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def sample_values(refs: SegmentReferences, name: str, ts: np.ndarray) -> np.ndarray:
    """The values of :meth:`SegmentReferences.sample` at many times at once: (N, 3, 3) or (N, 3)."""
    track, times = refs.tracks[name], refs.times
    t = np.clip(np.asarray(ts, dtype=float), times[0], times[-1])
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    w = np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)
    if track.kind == "frame":
        steps = track.steps if track.steps is not None else np.array(
            [pin.log3(track.values[k].T @ track.values[k + 1]) for k in range(times.size - 1)])
        return track.values[i] @ _exp3_many(w[:, None] * steps[i])
    u = (1 - w)[:, None] * track.values[i] + w[:, None] * track.values[i + 1]
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def segment_errors_deg(kind: SegmentKind, values: np.ndarray, references: np.ndarray) -> np.ndarray:
    """:func:`segment_error_deg` of many (value, reference) pairs at once."""
    if kind == "frame":
        trace = np.einsum("nij,nij->n", references, values)  # tr(ref · valueᵀ)
        return np.degrees(np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0)))
    return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", values, references), -1.0, 1.0)))


def _angular_rates(R: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(T, 3) world angular velocity [rad/s] of a rotation sequence, by central differences."""
    out = np.zeros((R.shape[0], 3))
    for k in range(R.shape[0]):
        a, b = max(k - 1, 0), min(k + 1, R.shape[0] - 1)
        if b > a:
            out[k] = pin.log3(R[b] @ R[a].T) / (times[b] - times[a])
    return out


def segment_error_deg(kind: SegmentKind, value: np.ndarray, reference: np.ndarray) -> float:
    """Angle [deg] between a robot segment's value and its reference (rotations or unit vectors)."""
    if kind == "frame":
        return float(np.degrees(np.linalg.norm(pin.log3(reference @ value.T))))
    return float(np.degrees(np.arccos(np.clip(float(value @ reference), -1.0, 1.0))))

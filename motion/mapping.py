"""Human → robot mapping: contact points of human segments, scaled and placed in the robot's world, with
Savitzky–Golay reference velocities and accelerations (the feed-forward of the paper's eq. 9).

For a link of interest driven by human segment h with contact point c (a named MVNX point or an offset in
the segment frame: palm centre, sole centre), the target of the robot's contact-surface centre is

    x(t) = B + s · R_z(−ψ) (c(t) − P)

with P, ψ the human pelvis position and heading — of the first frame (``relative_to: initial_pelvis``,
the default: the pelvis's own sway is not mistaken for hand motion) or of the current frame
(``relative_to: pelvis``) — B the robot base at its nominal (half-sitting) pose, and s the scale. With
``scale: auto``, s is the ratio of the standing pelvis heights above the floor (robot base at
half-sitting over the human pelvis in the first frame): the ratio of leg lengths, which maps the human's
floor onto the robot's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mcret.errors import InputError
from mcret.motion.model import Motion


def _rotation(q: np.ndarray) -> np.ndarray:
    """(…, 3, 3) rotation matrices of (…, 4) unit quaternions w, x, y, z."""
    w, x, y, z = (q[..., i] for i in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


@dataclass(frozen=True)
class SegmentPoint:
    """A point fixed on a human segment: ``offset`` [m] in the segment's frame."""

    segment: str
    offset: np.ndarray


def resolve_point(motion: Motion, segment: str, point: str | None = None,
                  offset: np.ndarray | list[float] | None = None) -> SegmentPoint:
    """A segment's contact point: a named MVNX point, an explicit offset, or the segment origin.

    Raises:
        InputError: unknown segment or point (with the closest names).
    """
    motion.index(segment)
    if point is not None:
        points = motion.points.get(segment, {})
        if not points:
            raise InputError(f"{motion.source or 'the motion'}: segment {segment} has no named points (BVH files "
                             f"have none): give human_offset [x, y, z] in the segment frame instead of "
                             f"human_point {point!r}")
        if point not in points:
            from mcret.errors import UnknownNameError

            raise UnknownNameError(f"point of segment {segment} in {motion.source or 'the motion'}", point,
                                   list(points))
        return SegmentPoint(segment, np.asarray(points[point], dtype=float))
    return SegmentPoint(segment, np.zeros(3) if offset is None else np.asarray(offset, dtype=float))


def point_trajectory(motion: Motion, point: SegmentPoint) -> np.ndarray:
    """(T, 3) world positions of a segment point in the recording frame [m]."""
    k = motion.index(point.segment)
    R = _rotation(motion.orientations[:, k])
    return motion.positions[:, k] + R @ point.offset


def heading(motion: Motion, segment: str) -> np.ndarray:
    """(T,) yaw [rad] of a segment's x axis projected on the ground."""
    R = _rotation(motion.orientations[:, motion.index(segment)])
    return np.arctan2(R[:, 1, 0], R[:, 0, 0])


def auto_scale(motion: Motion, pelvis: str, robot_base_height: float, floor: float = 0.0) -> float:
    """s = robot base height above its soles at half-sitting / human pelvis height above the floor (frame 0).

    Raises:
        InputError: the pelvis is not above the floor.
    """
    height = float(motion.positions[0, motion.index(pelvis), 2]) - floor
    if height <= 0.05:
        raise InputError(f"{motion.source or 'the motion'}: frame 0: segment {pelvis} is {height:.3f} m above the "
                         f"floor at z = {floor} m; `scale: auto` needs a standing person (or give a number)")
    return robot_base_height / height


@dataclass(frozen=True)
class SmoothingSpec:
    """Savitzky–Golay smoothing: window [s] and polynomial order."""

    window: float = 0.25
    order: int = 3

    def frames(self, rate: float) -> int:
        """Odd window length in frames (at least order + 2)."""
        n = max(round(self.window * rate), self.order + 2)
        return n if n % 2 else n + 1


def smooth(values: np.ndarray, rate: float, spec: SmoothingSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, acceleration) of (T, 3) samples by Savitzky–Golay smoothing/differentiation.

    Motions shorter than the window are fitted with the longest odd window they have.
    """
    T = values.shape[0]
    n = spec.frames(rate)
    if n > T:
        n = T if T % 2 else T - 1
    if n <= spec.order:
        zeros = np.zeros_like(values)
        return values.copy(), zeros, zeros.copy()
    dt = 1.0 / rate
    return tuple(savitzky_golay(values, n, spec.order, d, dt) for d in range(3))  # type: ignore[return-value]


def savitzky_golay(values: np.ndarray, n: int, order: int, deriv: int, dt: float) -> np.ndarray:
    """Savitzky–Golay smoothing (``deriv`` 0) or derivative of (T, ...) samples along axis 0.

    Each output is the ``deriv``-th derivative, at the window's centre, of the degree-``order`` polynomial
    fitted by least squares to the ``n`` samples (n odd) around it; the first and last n // 2 outputs are
    those of the polynomial fitted to the first and last n samples (no padding).

    Args:
        values: samples (T ≥ n, ...).
        n: odd window length [samples].
        order: polynomial degree (< n).
        deriv: derivative order.
        dt: sample period [s].
    """
    half = n // 2
    x = np.arange(-half, half + 1, dtype=float)
    fit = np.linalg.pinv(np.vander(x, order + 1, increasing=True))  # (order + 1, n): coefficients of y
    # d-th derivative of Σ c_k x^k at x: Σ_{k≥d} k!/(k−d)! c_k x^(k−d)
    k = np.arange(order + 1)
    falling = np.array([math.perm(int(j), deriv) if j >= deriv else 0 for j in k], dtype=float)

    def derivative_rows(at: np.ndarray) -> np.ndarray:  # (len(at), n): output = rows @ window
        powers = np.where(k >= deriv, np.power.outer(at, np.maximum(k - deriv, 0)), 0.0)
        return (powers * falling) @ fit / dt**deriv

    T = values.shape[0]
    flat = values.reshape(T, -1)
    out = np.empty_like(flat)
    centre = derivative_rows(np.zeros(1))[0]
    windows = np.lib.stride_tricks.sliding_window_view(flat, n, axis=0)  # (T − n + 1, m, n)
    out[half:T - half] = windows @ centre
    edge = derivative_rows(x[:half])
    out[:half] = edge @ flat[:n]
    out[T - half:] = derivative_rows(x[half + 1:]) @ flat[T - n:]
    return out.reshape(values.shape)


@dataclass(frozen=True)
class Chain:
    """How one link's human point c maps into the robot's world (per-chain scaling).

    With d(X) the position of a human point X relative to the pelvis frame (initial or current, see
    :class:`HumanReferences`), B the robot base at its nominal pose and A the segment the limb hangs from
    (the shoulder for an arm, the pelvis otherwise), the link target is

        x(t) = B + (A_robot − B) + s_A (d(A)(t) − d(A)(0)) + s (d(c)(t) − d(A)(t))

    so the limb's own extent is scaled by its length ratio s and hangs from the robot's joint A_robot, while
    A moves with the person's torso scaled by s_A. With A the pelvis and s_A = s this is the global mapping
    x = B + s d(c).

    Attributes:
        anchor: the human segment the limb hangs from (None: the pelvis).
        anchor_robot: the robot's world position of that joint at the nominal posture (None: B).
        anchor_scale: s_A, for the anchor's own motion.
        scale: s, for the limb from the anchor to the point.
    """

    anchor: str | None
    anchor_robot: np.ndarray | None
    anchor_scale: float
    scale: float


@dataclass(frozen=True)
class KeepOut:
    """A box [m] (robot world) that arm targets are pushed out of: the robot's pelvis, legs and lower torso,
    inflated by the hand's half thickness. A target inside goes to the nearest of the box's front face, its
    back face and its face on the arm's own side (a hanging arm maps to a hanging arm beside the thigh; a
    hand passing from the front to behind the back goes around the body on its own side)."""

    lower: np.ndarray
    upper: np.ndarray

    def push(self, points: np.ndarray, side: str) -> np.ndarray:
        """(T, 3) points moved out of the box (right arm: to −y, +x or −x; left arm: to +y, +x or −x)."""
        out = points.copy()
        inside = np.all((points > self.lower) & (points < self.upper), axis=1)
        if not inside.any():
            return out
        p = points[inside]
        wall = self.lower[1] if side == "right" else self.upper[1]
        exits = np.stack([self.upper[0] - p[:, 0], p[:, 0] - self.lower[0], np.abs(p[:, 1] - wall)], axis=1)
        nearest = np.argmin(exits, axis=1)
        q = p.copy()
        q[nearest == 0, 0] = self.upper[0]
        q[nearest == 1, 0] = self.lower[0]
        q[nearest == 2, 1] = wall
        out[inside] = q
        return out


def hip_heading(motion: Motion, right_hip: str, left_hip: str) -> np.ndarray:
    """(T,) yaw [rad] of the person's forward direction (left hip − right hip) × up: the same for every
    skeleton, whatever its segment axes."""
    lateral = motion.positions[:, motion.index(left_hip)] - motion.positions[:, motion.index(right_hip)]
    return np.arctan2(-lateral[:, 0], lateral[:, 1])


class HumanReferences:
    """Link references from a human motion (the controller's ``References``): sampled by linear
    interpolation of the smoothed, mapped trajectories and their derivatives.

    Args:
        motion: the recording.
        points: track name → the human contact point that drives it.
        robot_base: robot base position at its nominal pose (world) [m].
        scale: s of the global mapping (links without a chain).
        pelvis: the human pelvis segment.
        relative_to: ``initial_pelvis`` or ``pelvis``.
        smoothing: the Savitzky–Golay settings.
        chains: track name → its :class:`Chain` (default: the global mapping with ``scale``).
        heading: (T,) person's yaw [rad] (default: the pelvis x axis, :func:`heading`).
        keep_out: box the arm targets are pushed out of, with each arm track's side.
    """

    def __init__(self, motion: Motion, points: dict[str, SegmentPoint], robot_base: np.ndarray, scale: float,
                 pelvis: str = "Pelvis", relative_to: str = "initial_pelvis",
                 smoothing: SmoothingSpec | None = None, chains: dict[str, Chain] | None = None,
                 heading_yaw: np.ndarray | None = None,
                 keep_out: tuple[KeepOut, dict[str, str]] | None = None) -> None:
        self.motion = motion
        self.scale = float(scale)
        self.smoothing = smoothing or SmoothingSpec()
        self.end = motion.duration
        self.times = motion.times
        self._bracket_t = float("nan")  # the last sample time and its (frame, weight)
        self._bracket = (0, 0.0)
        k = motion.index(pelvis)
        yaw = heading(motion, pelvis) if heading_yaw is None else np.asarray(heading_yaw, dtype=float)
        T = motion.times.size
        if relative_to == "pelvis":
            P, psi = motion.positions[:, k], yaw
        else:
            P, psi = np.broadcast_to(motion.positions[0, k], (T, 3)), np.full(T, yaw[0])
        self.yaw = np.asarray(psi, dtype=float)  # (T,) the heading the references are turned by [rad]
        c, s = np.cos(-psi), np.sin(-psi)

        def local(x: np.ndarray) -> np.ndarray:
            d = x - P
            return np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)

        base = np.asarray(robot_base, dtype=float)
        self.tracks: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.chains = dict(chains or {})
        for name, point in points.items():
            chain = self.chains.get(name, Chain(None, None, self.scale, self.scale))
            dc = local(point_trajectory(motion, point))
            if chain.anchor is None:
                da = np.zeros_like(dc) if relative_to == "pelvis" else local(
                    np.broadcast_to(motion.positions[:, k], (T, 3)))
            else:
                da = local(motion.positions[:, motion.index(chain.anchor)])
            anchor = base if chain.anchor_robot is None else np.asarray(chain.anchor_robot, dtype=float)
            mapped = anchor + chain.anchor_scale * (da - da[0]) + chain.scale * (dc - da)
            if keep_out is not None and name in keep_out[1]:
                mapped = keep_out[0].push(mapped, keep_out[1][name])
            self.tracks[name] = smooth(mapped, motion.rate, self.smoothing)

    @property
    def names(self) -> list[str]:
        """Track names."""
        return list(self.tracks)

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track at time t [s], robot world (held outside; at the
        first frame itself, the recording's own velocity and acceleration)."""
        p, v, a = self.tracks[name]
        times = self.times
        if t < times[0]:
            return p[0].copy(), np.zeros(3), np.zeros(3)
        if t >= times[-1]:
            return p[-1].copy(), np.zeros(3), np.zeros(3)
        if self._bracket_t != t:  # one search per tick for every track
            i = min(int(np.searchsorted(times, t, side="right")) - 1, times.size - 2)
            self._bracket = (i, float((t - times[i]) / (times[i + 1] - times[i])))
            self._bracket_t = t
        i, w = self._bracket
        if w < 1e-9:  # on a frame (a batch controlled at the motion's own rate)
            return p[i].copy(), v[i].copy(), a[i].copy()
        return ((1 - w) * p[i] + w * p[i + 1], (1 - w) * v[i] + w * v[i + 1], (1 - w) * a[i] + w * a[i + 1])


"""Demo human motions for the paper's experiments, written as MVNX and BVH (``mcret motion demo``).

An adult-sized skeleton with Xsens MVN's 23 segments and conventions (segment frames aligned with the
world in the T-pose identity posture, Z up, metres) stands still, feet fixed, while its hands follow
minimum-jerk paths; the arms are solved by two-link inverse kinematics (elbow on a pole direction, wrist
neutral), the trunk flexes forward as a hand reaches out and sways a little all the time.

- ``table``: the paper's table experiment — right hand on the table, off, on again; left hand on, off;
  right hand off. A hand touches the table top with a finite downward speed (as people do), rests still
  while in contact and leaves it with a finite upward speed, so every contact change has a sharp
  ground-truth time (:attr:`DemoMotion.events`).
- ``hands_free``: standing, both arms moving, no contact (the online experiment).

The hand paths are planned in the robot's world (the waypoints the robot should reach, in metres) and
mapped into the human's recording frame by the inverse of mcret's human→robot mapping with ``scale:
auto`` (see :mod:`mcret.motion.mapping`), so the demo's table, mapped back, is where the robot's table is.
Everything is deterministic.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mcret.motion.keyframes import KeyframeTrack
from mcret.motion.skeleton import Skeleton, axis_rotation
from mcret.motion.writers import write_bvh, write_mvnx

RATE = 60.0  # [Hz], an Xsens recording rate
PELVIS_HEIGHT = 0.95  # [m] pHipOrigin above the floor
UPPER_ARM, FOREARM, PALM = 0.32, 0.27, 0.08  # [m] shoulder→elbow, elbow→wrist, wrist→palm centre
TOUCH_DEPTH = 0.03  # [m] how far below the surface a touching hand would have gone (sets the touch speed)
FLEXION = math.radians(30.0)  # trunk flexion when a hand is at the table

_SEGMENTS: list[tuple[str, str | None, tuple[float, float, float], tuple[float, float, float]]] = [
    # name, parent, offset in the parent's frame [m], end site [m]
    ("Pelvis", None, (0.0, 0.0, 0.0), (0, 0, 0)),
    ("L5", "Pelvis", (0.0, 0.0, 0.10), (0, 0, 0)),
    ("L3", "L5", (0.0, 0.0, 0.10), (0, 0, 0)),
    ("T12", "L3", (0.0, 0.0, 0.09), (0, 0, 0)),
    ("T8", "T12", (0.0, 0.0, 0.09), (0, 0, 0)),
    ("Neck", "T8", (0.0, 0.0, 0.20), (0, 0, 0)),
    ("Head", "Neck", (0.0, 0.0, 0.10), (0.0, 0.0, 0.15)),
    ("RightShoulder", "T8", (0.0, -0.03, 0.10), (0, 0, 0)),
    ("RightUpperArm", "RightShoulder", (0.0, -0.15, -0.02), (0, 0, 0)),
    ("RightForeArm", "RightUpperArm", (0.0, -UPPER_ARM, 0.0), (0, 0, 0)),
    ("RightHand", "RightForeArm", (0.0, -FOREARM, 0.0), (0.0, -0.18, 0.0)),
    ("LeftShoulder", "T8", (0.0, 0.03, 0.10), (0, 0, 0)),
    ("LeftUpperArm", "LeftShoulder", (0.0, 0.15, -0.02), (0, 0, 0)),
    ("LeftForeArm", "LeftUpperArm", (0.0, UPPER_ARM, 0.0), (0, 0, 0)),
    ("LeftHand", "LeftForeArm", (0.0, FOREARM, 0.0), (0.0, 0.18, 0.0)),
    ("RightUpperLeg", "Pelvis", (0.0, -0.09, 0.0), (0, 0, 0)),
    ("RightLowerLeg", "RightUpperLeg", (0.0, 0.0, -0.44), (0, 0, 0)),
    ("RightFoot", "RightLowerLeg", (0.0, 0.0, -0.43), (0, 0, 0)),
    ("RightToe", "RightFoot", (0.15, 0.0, -0.06), (0.05, 0.0, 0.0)),
    ("LeftUpperLeg", "Pelvis", (0.0, 0.09, 0.0), (0, 0, 0)),
    ("LeftLowerLeg", "LeftUpperLeg", (0.0, 0.0, -0.44), (0, 0, 0)),
    ("LeftFoot", "LeftLowerLeg", (0.0, 0.0, -0.43), (0, 0, 0)),
    ("LeftToe", "LeftFoot", (0.15, 0.0, -0.06), (0.05, 0.0, 0.0)),
]

POINTS = {  # named points in segment frames, as MVNX <points> (pos_b)
    "Pelvis": {"pHipOrigin": (0.0, 0.0, 0.0)},
    "RightHand": {"jRightWrist": (0.0, 0.0, 0.0), "pRightHandPalm": (0.0, -PALM, 0.0)},
    "LeftHand": {"jLeftWrist": (0.0, 0.0, 0.0), "pLeftHandPalm": (0.0, PALM, 0.0)},
    "RightFoot": {"jRightAnkle": (0.0, 0.0, 0.0), "pRightHeelFoot": (-0.05, 0.0, -0.08)},
    "LeftFoot": {"jLeftAnkle": (0.0, 0.0, 0.0), "pLeftHeelFoot": (-0.05, 0.0, -0.08)},
}


def human_skeleton() -> Skeleton:
    """The demo's adult skeleton (about 1.78 m tall, arms 0.67 m from shoulder to palm centre)."""
    names = tuple(s[0] for s in _SEGMENTS)
    parents = tuple(-1 if s[1] is None else names.index(s[1]) for s in _SEGMENTS)
    return Skeleton(names, parents, np.array([s[2] for s in _SEGMENTS], dtype=float),
                    np.array([s[3] for s in _SEGMENTS], dtype=float))


@dataclass
class Waypoint:
    """A hand waypoint in the robot's world: reached at ``t`` [s]; ``touch``/``lift`` mark contact changes."""

    t: float
    xyz: tuple[float, float, float]
    kind: str = "move"  # "move", "touch" (arrives on the surface), "lift" (leaves it)


@dataclass
class DemoMotion:
    """A generated motion and what is true about it by construction."""

    name: str
    skeleton: Skeleton
    rate: float
    root_positions: np.ndarray  # (T, 3)
    local_rotations: np.ndarray  # (T, S, 3, 3)
    positions: np.ndarray  # (T, S, 3) world
    rotations: np.ndarray  # (T, S, 3, 3) world
    events: list[dict[str, object]] = field(default_factory=list)  # ground truth, human segment names
    recording: dict[str, object] = field(default_factory=dict)  # environment in the recording frame

    @property
    def times(self) -> np.ndarray:
        """Frame times [s]."""
        return np.arange(self.root_positions.shape[0]) / self.rate


@dataclass(frozen=True)
class Placement:
    """The human→robot mapping the demo is planned with (``scale: auto``, the first frame's pelvis)."""

    scale: float
    robot_base: np.ndarray  # robot base position at half-sitting (world) [m]
    pelvis: np.ndarray  # human pelvis in the first frame [m]

    def to_human(self, robot_point: np.ndarray) -> np.ndarray:
        """Inverse mapping of a robot-world point into the human recording frame."""
        return self.pelvis + (np.asarray(robot_point, dtype=float) - self.robot_base) / self.scale


def placement(robot_base: np.ndarray, sole_height: float = 0.0) -> Placement:
    """The mapping for a robot whose base stands at ``robot_base`` with its soles at ``sole_height``."""
    scale = (float(robot_base[2]) - sole_height) / PELVIS_HEIGHT
    return Placement(scale, np.asarray(robot_base, dtype=float), np.array([0.0, 0.0, PELVIS_HEIGHT]))


# ------------------------------------------------------------------------------------------ hand paths
def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _crossing(fraction: float) -> float:
    """s in (0, 1) where the minimum-jerk profile reaches ``fraction``."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _min_jerk(np.array(mid)) < fraction else (lo, mid)
    return 0.5 * (lo + hi)


def hand_path(waypoints: list[Waypoint], times: np.ndarray, surface_z: float) -> np.ndarray:
    """(T, 3) hand positions through waypoints (human frame): minimum-jerk moves; a ``touch`` waypoint is
    reached moving down at finite speed (the profile aims ``TOUCH_DEPTH`` below the surface and is cut
    there), a ``lift`` waypoint is left moving up the same way. Touch/lift moves are vertical."""
    out = np.empty((times.size, 3))
    first = np.asarray(waypoints[0].xyz, dtype=float)
    out[:] = first
    for a, b in itertools.pairwise(waypoints):
        pa, pb = np.asarray(a.xyz, dtype=float), np.asarray(b.xyz, dtype=float)
        mask = (times > a.t) & (times <= b.t)
        t = times[mask]
        if b.kind == "touch":  # from above down through the surface, cut at it; arrives at b.t
            depth = surface_z - TOUCH_DEPTH
            s_star = _crossing((pa[2] - surface_z) / (pa[2] - depth))
            span = (b.t - a.t) / s_star
            s = np.clip((t - a.t) / span, 0.0, 1.0)
            z = pa[2] + _min_jerk(s) * (depth - pa[2])
            seg = np.tile(pa, (t.size, 1))
            seg[:, 2] = np.maximum(z, surface_z)
        elif a.kind == "lift":  # from a virtual start below the surface, leaving it at a.t
            depth = surface_z - TOUCH_DEPTH
            s_star = _crossing((surface_z - depth) / (pb[2] - depth))
            start = (a.t - s_star * b.t) / (1.0 - s_star)
            s = np.clip((t - start) / (b.t - start), 0.0, 1.0)
            z = depth + _min_jerk(s) * (pb[2] - depth)
            seg = np.tile(pa, (t.size, 1))
            seg[:, 2] = np.maximum(z, surface_z)
        else:
            track = KeyframeTrack([a.t, b.t], [pa, pb])
            seg = np.array([track.sample(float(x))[0] for x in t])
        out[mask] = seg
    last = np.asarray(waypoints[-1].xyz, dtype=float)
    out[times > waypoints[-1].t] = last
    return out


# ---------------------------------------------------------------------------------------- kinematics
def _frame(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation whose y and z axes are (orthonormalised) y and z."""
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def arm_ik(shoulder: np.ndarray, palm: np.ndarray, pole: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (upper arm, forearm) putting the palm centre at ``palm`` (wrist neutral).

    Args:
        shoulder: shoulder joint position [m].
        palm: palm-centre target [m].
        pole: direction the elbow points to.
        side: −1 right arm (segments along −y in the T-pose), +1 left arm.

    Raises:
        ValueError: the target is out of reach.
    """
    reach = UPPER_ARM + FOREARM + PALM
    d = palm - shoulder
    dist = float(np.linalg.norm(d))
    if dist > reach - 1e-3:
        raise ValueError(f"palm target {palm.round(3)} is {dist:.3f} m from the shoulder, beyond the arm's reach")
    dh = d / dist
    perp = pole - (pole @ dh) * dh
    perp /= np.linalg.norm(perp)
    lower = FOREARM + PALM
    cos_a = (UPPER_ARM**2 + dist**2 - lower**2) / (2 * UPPER_ARM * dist)
    u = cos_a * dh + math.sqrt(max(0.0, 1.0 - cos_a**2)) * perp
    f = palm - (shoulder + UPPER_ARM * u)
    f /= np.linalg.norm(f)
    hinge = np.cross(perp, dh)
    hinge /= np.linalg.norm(hinge)
    z = hinge if side < 0 else -hinge
    return _frame(side * u, z), _frame(side * f, z)


def _animate(name: str, hands: dict[str, np.ndarray], times: np.ndarray,
             reach: dict[str, tuple[float, float]]) -> DemoMotion:
    """Solve the whole body for palm-centre paths (human frame) of ``RightHand``/``LeftHand``.

    ``reach`` maps a hand to (rest x, contact x) for the trunk-flexion schedule.
    """
    sk = human_skeleton()
    T, S = times.size, len(sk.names)
    local = np.tile(np.eye(3), (T, S, 1, 1))
    root = np.tile([0.0, 0.0, PELVIS_HEIGHT], (T, 1))
    spine = [sk.index(n) for n in ("L5", "L3", "T12", "T8")]
    poles = {"RightHand": np.array([-0.55, -0.8, -0.25]), "LeftHand": np.array([-0.55, 0.8, -0.25])}
    arm = {"RightHand": ("RightShoulder", "RightUpperArm", "RightForeArm", -1),
           "LeftHand": ("LeftShoulder", "LeftUpperArm", "LeftForeArm", 1)}
    positions = np.empty((T, S, 3))
    rotations = np.empty((T, S, 3, 3))
    for k, t in enumerate(times):
        lean = max((float(np.clip((hands[h][k, 0] - x0) / (x1 - x0), 0.0, 1.0)) for h, (x0, x1) in reach.items()),
                   default=0.0)
        flexion = FLEXION * lean * lean * (3 - 2 * lean)  # smoothstep of the reach
        sway_roll = math.radians(0.6) * math.sin(2 * math.pi * 0.23 * t)
        sway_pitch = math.radians(0.4) * math.sin(2 * math.pi * 0.17 * t + 0.7)
        for j in spine:
            local[k, j] = axis_rotation("y", flexion / 4 + sway_pitch / 4) @ axis_rotation("x", sway_roll / 4)
        local[k, sk.index("Neck")] = axis_rotation("y", -0.5 * flexion)
        p, R = sk.forward(root[k], local[k])
        for hand, (clav, upper, fore, side) in arm.items():
            R_upper, R_fore = arm_ik(p[sk.index(upper)], hands[hand][k], poles[hand], side)
            local[k, sk.index(upper)] = R[sk.index(clav)].T @ R_upper
            local[k, sk.index(fore)] = R_upper.T @ R_fore
        positions[k], rotations[k] = sk.forward(root[k], local[k])
    return DemoMotion(name, sk, RATE, root, local, positions, rotations)


# -------------------------------------------------------------------------------------------- motions
REST = {"RightHand": (0.08, -0.34, 0.72), "LeftHand": (0.08, 0.34, 0.72)}  # robot world [m]
TABLE_TOP = 0.72  # robot world [m]
TABLE = {"size": (0.5, 1.0, 0.04), "xyz": (0.53, 0.0, 0.70)}  # robot world: top at 0.72, front edge x = 0.28


def table_motion(where: Placement) -> DemoMotion:
    """The paper's six hand/table contact events (t = 3.5, 5.0, 9.0, 11.5, 13.0, 15.0 s), 18.5 s long."""
    rest_r, rest_l = REST["RightHand"], REST["LeftHand"]
    on_r, up_r = (0.38, -0.22, TABLE_TOP), (0.38, -0.22, 0.80)
    on_l, up_l = (0.38, 0.22, TABLE_TOP), (0.38, 0.22, 0.80)
    plan = {
        "RightHand": [Waypoint(0.0, rest_r), Waypoint(1.0, rest_r), Waypoint(2.5, up_r), Waypoint(3.5, on_r, "touch"),
                      Waypoint(5.0, on_r, "lift"), Waypoint(6.0, up_r), Waypoint(6.8, (0.36, -0.24, 0.84)),
                      Waypoint(8.0, up_r), Waypoint(9.0, on_r, "touch"), Waypoint(15.0, on_r, "lift"),
                      Waypoint(16.0, up_r), Waypoint(17.5, rest_r)],
        "LeftHand": [Waypoint(0.0, rest_l), Waypoint(9.0, rest_l), Waypoint(10.5, up_l), Waypoint(11.5, on_l, "touch"),
                     Waypoint(13.0, on_l, "lift"), Waypoint(14.0, up_l), Waypoint(15.5, rest_l)],
    }
    times = np.arange(round(18.5 * RATE) + 1) / RATE
    surface_z = float(where.to_human(np.array([0.0, 0.0, TABLE_TOP]))[2])
    hands = {h: hand_path([Waypoint(w.t, tuple(where.to_human(np.array(w.xyz))), w.kind) for w in wps],
                          times, surface_z) for h, wps in plan.items()}
    reach = {h: (float(where.to_human(np.array(REST[h]))[0]), float(where.to_human(np.array(on_r))[0]))
             for h in hands}
    motion = _animate("table", hands, times, reach)
    for hand, wps in plan.items():
        for w in wps:
            if w.kind in ("touch", "lift"):
                motion.events.append({"segment": hand, "surface": "table_top", "t": w.t,
                                      "type": "enter" if w.kind == "touch" else "leave"})
    motion.events.sort(key=lambda e: float(e["t"]))  # type: ignore[arg-type]
    centre = where.to_human(np.array(TABLE["xyz"]))
    motion.recording = {"table": {"type": "box", "size": [round(float(x) / where.scale, 4) for x in TABLE["size"]],
                                  "pose": {"xyz": [round(float(x), 4) for x in centre]},
                                  "surfaces": [{"name": "table_top", "face": "+z"}]}}
    return motion


def hands_free_motion(where: Placement) -> DemoMotion:
    """Standing, both arms moving freely (no contact), 12 s: reaches, a circle, a wave."""
    rest_r, rest_l = REST["RightHand"], REST["LeftHand"]
    plan = {
        "RightHand": [Waypoint(0.0, rest_r), Waypoint(1.0, rest_r), Waypoint(2.5, (0.30, -0.28, 0.95)),
                      Waypoint(3.5, (0.32, -0.16, 1.02)), Waypoint(4.5, (0.30, -0.28, 1.08)),
                      Waypoint(5.5, (0.26, -0.38, 0.98)), Waypoint(6.5, (0.30, -0.28, 0.95)),
                      Waypoint(8.0, (0.22, -0.34, 0.85)), Waypoint(10.0, rest_r)],
        "LeftHand": [Waypoint(0.0, rest_l), Waypoint(2.0, rest_l), Waypoint(3.5, (0.22, 0.40, 0.92)),
                     Waypoint(5.0, (0.30, 0.26, 1.00)), Waypoint(6.5, (0.18, 0.42, 1.05)),
                     Waypoint(8.0, (0.26, 0.30, 0.90)), Waypoint(10.5, rest_l)],
    }
    times = np.arange(round(12.0 * RATE) + 1) / RATE
    hands = {h: hand_path([Waypoint(w.t, tuple(where.to_human(np.array(w.xyz))), w.kind) for w in wps],
                          times, -math.inf) for h, wps in plan.items()}
    far = float(where.to_human(np.array([0.38, 0.0, 0.0]))[0])
    reach = {h: (float(where.to_human(np.array(REST[h]))[0]), far) for h in hands}
    return _animate("hands_free", hands, times, reach)


def write_demo(motion: DemoMotion, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``<name>.mvnx`` and ``<name>.bvh`` (centimetres, Y up, as Xsens exports it)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = {seg: {k: np.array(v) for k, v in pts.items()} for seg, pts in POINTS.items()}
    contacts = np.ones((motion.positions.shape[0], 4), dtype=int)
    mvnx = write_mvnx(out / f"{motion.name}.mvnx", motion.skeleton, motion.rate, motion.positions,
                      motion.rotations, points=points, foot_contacts=contacts, label=f"mcret demo: {motion.name}")
    bvh = write_bvh(out / f"{motion.name}.bvh", motion.skeleton, motion.rate, motion.root_positions,
                    motion.local_rotations, units="cm", up="y")
    return mvnx, bvh

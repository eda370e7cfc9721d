"""BVH reader: any skeleton, per-joint Euler channel orders, forward kinematics to world segments.

Units and up axis vary by exporter (Xsens: centimetres, Y up): ``units`` scales lengths to metres and
``up="y"`` turns a Y-up file into mcret's Z-up world (x_new = z, y_new = x, z_new = y, a proper
rotation). ``skip_first`` drops a reference pose in frame 0. A joint's translation is its OFFSET plus its
position channels; rotation channels compose in the order they are listed (intrinsic), in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from mcret.errors import InputError
from mcret.motion.model import Motion

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}
_Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    first_channel: int = 0
    line: int = 0


class _Tokens:
    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.items: list[tuple[str, int]] = []
        for number, line in enumerate(text.splitlines(), start=1):
            self.items += [(tok, number) for tok in line.split()]
        self.i = 0

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.items):
            last = self.items[-1][1] if self.items else 1
            raise InputError(f"{self.path}:{last}: unexpected end of file, expected {what}")
        tok = self.items[self.i]
        self.i += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok.upper() != word.upper():
            raise InputError(f"{self.path}:{line}: expected {word!r}, got {tok!r}")
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            return float(tok)
        except ValueError:
            raise InputError(f"{self.path}:{line}: {what}: expected a number, got {tok!r}") from None


def _parse_joint(tokens: _Tokens, joints: list[_Joint], parent: int, n_channels: list[int]) -> None:
    name, line = tokens.next("a joint name")
    index = len(joints)
    tokens.expect("{")
    tokens.expect("OFFSET")
    offset = np.array([tokens.number("OFFSET x"), tokens.number("OFFSET y"), tokens.number("OFFSET z")])
    joint = _Joint(name, parent, offset, line=line)
    joints.append(joint)
    word, wline = tokens.next("CHANNELS")
    if word.upper() != "CHANNELS":
        raise InputError(f"{tokens.path}:{wline}: joint {name}: expected CHANNELS, got {word!r}")
    count_tok, cline = tokens.next("a channel count")
    if not count_tok.isdigit():
        raise InputError(f"{tokens.path}:{cline}: joint {name}: channel count {count_tok!r} is not a whole number")
    for _ in range(int(count_tok)):
        ch, chline = tokens.next("a channel name")
        if ch not in {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}:
            raise InputError(f"{tokens.path}:{chline}: joint {name}: unknown channel {ch!r}")
        joint.channels.append(ch)
    joint.first_channel = n_channels[0]
    n_channels[0] += len(joint.channels)
    while True:
        word, wline = tokens.next("JOINT, End Site or '}'")
        key = word.upper()
        if key == "}":
            return
        if key == "JOINT":
            _parse_joint(tokens, joints, index, n_channels)
        elif key == "END":
            tokens.expect("Site")
            tokens.expect("{")
            tokens.expect("OFFSET")
            for axis in "xyz":
                tokens.number(f"End Site OFFSET {axis}")
            tokens.expect("}")
        else:
            raise InputError(f"{tokens.path}:{wline}: joint {name}: unexpected {word!r}")


def _axis_rotations(axis: str, angles: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about the x, y or z axis by the angles (T,) [rad]."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((angles.size, 3, 3))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis.upper()]
    k = 3 - i - j
    out[:, k, k] = 1.0
    out[:, i, i] = out[:, j, j] = c
    out[:, i, j], out[:, j, i] = -s, s
    return out


def _quaternions_wxyz(R: np.ndarray) -> np.ndarray:
    """(T, 4) unit quaternions (w, x, y, z) of rotation matrices (T, 3, 3), from the largest of the four
    squared components (numerically robust at every angle), w made non-negative."""
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    squares = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=1)
    best = np.argmax(squares, axis=1)
    q = np.empty((R.shape[0], 4))
    r = np.sqrt(np.maximum(squares[np.arange(R.shape[0]), best], 1e-300))
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s21, s02, s10 = R[:, 2, 1] + R[:, 1, 2], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 0] + R[:, 0, 1]
    cases = [np.stack([r, d21 / r, d02 / r, d10 / r], axis=1),
             np.stack([d21 / r, r, s10 / r, s02 / r], axis=1),
             np.stack([d02 / r, s10 / r, r, s21 / r], axis=1),
             np.stack([d10 / r, s02 / r, s21 / r, r], axis=1)]
    for case in range(4):
        rows = best == case
        q[rows] = 0.5 * cases[case][rows]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1.0
    return q


def read_bvh(path: str | Path, *, units: Literal["m", "cm", "mm", "in"] | float = "cm",
             up: Literal["y", "z"] = "y", skip_first: bool = False) -> Motion:
    """Read a BVH file into world segment positions [m] and orientations (Z up).

    Args:
        path: the file.
        units: the file's length unit (or a scale factor to metres).
        up: the file's up axis.
        skip_first: drop frame 0 (a reference pose in many exports).

    Raises:
        InputError: with the file and line: bad hierarchy, unknown channels, a motion line with the
            wrong number of values, non-numbers, NaN, or no frame.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read: {exc}") from None
    scale = UNITS[units] if isinstance(units, str) else float(units)
    head, sep, motion_text = text.partition("MOTION")
    if not sep:
        raise InputError(f"{p}: no MOTION section")
    tokens = _Tokens(p, head)
    tokens.expect("HIERARCHY")
    tokens.expect("ROOT")
    joints: list[_Joint] = []
    n_channels = [0]
    _parse_joint(tokens, joints, -1, n_channels)
    motion_line = head.count("\n") + 1
    lines = motion_text.splitlines()
    header = [ln.strip() for ln in lines[1:3]]
    try:
        frames = int(header[0].split(":")[1])
        dt = float(header[1].split(":")[1])
    except (IndexError, ValueError):
        raise InputError(f"{p}:{motion_line + 1}: expected 'Frames: N' and 'Frame Time: dt'") from None
    if dt <= 0:
        raise InputError(f"{p}:{motion_line + 2}: Frame Time must be > 0, got {dt}")
    rows: list[np.ndarray] = []
    for k, ln in enumerate(lines[3:]):
        if not ln.strip():
            continue
        number = motion_line + 3 + k
        try:
            values = np.array(ln.split(), dtype=float)
        except ValueError:
            raise InputError(f"{p}:{number}: frame {len(rows)}: not a list of numbers") from None
        if values.size != n_channels[0]:
            raise InputError(f"{p}:{number}: frame {len(rows)}: {values.size} values, expected {n_channels[0]} "
                             f"(the hierarchy's channels)")
        if not np.all(np.isfinite(values)):
            raise InputError(f"{p}:{number}: frame {len(rows)}: NaN or infinite value")
        rows.append(values)
    if len(rows) != frames:
        raise InputError(f"{p}:{motion_line + 1}: 'Frames: {frames}' but {len(rows)} frame lines follow")
    data = np.array(rows).reshape(len(rows), n_channels[0])
    if skip_first:
        data = data[1:]
    if data.shape[0] == 0:
        raise InputError(f"{p}: the motion has no frames")
    C = _Y_UP_TO_Z_UP if up == "y" else np.eye(3)
    T, S = data.shape[0], len(joints)
    positions = np.empty((T, S, 3))
    orientations = np.empty((T, S, 4))
    world_R: list[np.ndarray] = []  # per joint, (T, 3, 3): all frames at once
    world_p: list[np.ndarray] = []
    for j in joints:
        trans = np.broadcast_to(j.offset * scale, (T, 3)).copy()  # position channels add to the OFFSET
        R = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
        for c, ch in enumerate(j.channels):
            v = data[:, j.first_channel + c]
            if ch.endswith("position"):
                trans += _AXES[ch[0]] * (v * scale)[:, None]
            else:  # rotations compose in channel order (intrinsic), degrees
                R = R @ _axis_rotations(ch[0], np.radians(v))
        if j.parent < 0:
            Rw, pw = R, trans
        else:
            Rw = world_R[j.parent] @ R
            pw = world_p[j.parent] + (world_R[j.parent] @ trans[:, :, None])[:, :, 0]
        world_R.append(Rw)
        world_p.append(pw)
        i = len(world_p) - 1
        positions[:, i] = pw @ C.T
        orientations[:, i] = _quaternions_wxyz(C @ Rw @ C.T)
    times = np.arange(T) * dt
    unit = units if isinstance(units, str) else f"×{scale}"
    return Motion([j.name for j in joints], times, positions, orientations, 1.0 / dt, source=p, units=unit)

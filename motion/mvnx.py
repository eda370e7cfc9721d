"""Xsens MVNX reader (versions 3 and 4): segments, ``normal`` frames, positions, orientations, contacts.

Positions are metres in a Z-up world; orientations quaternions w, x, y, z; calibration frames
(``identity``, ``tpose``, ``tpose-isb``, ``npose``) are skipped.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from mcret.errors import InputError
from mcret.motion.model import Motion

NS = "{http://www.xsens.com/mvn/mvnx}"


def _floats(text: str | None, expected: int, where: str, what: str) -> np.ndarray:
    try:
        values = np.array((text or "").split(), dtype=float)
    except ValueError:
        raise InputError(f"{where}: {what}: not a list of numbers") from None
    if values.size != expected:
        raise InputError(f"{where}: {what} has {values.size} values, expected {expected}")
    return values


def read_mvnx(path: str | Path) -> Motion:
    """Read an MVNX file.

    Raises:
        InputError: unreadable or truncated XML (with line and column), no segments, a frame whose
            value counts do not match the segments, non-finite values, or no motion frame.
    """
    p = Path(path)
    try:
        root = ET.parse(p).getroot()
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except ET.ParseError as exc:
        line, col = exc.position
        raise InputError(f"{p}:{line}:{col + 1}: invalid MVNX (XML): {exc}") from None
    ns = NS if root.tag.startswith(NS) else ""
    subject = root.find(f"{ns}subject")
    if subject is None:
        raise InputError(f"{p}: no <subject> element: not an MVNX file")
    try:
        rate = float(subject.get("frameRate", "nan"))
    except ValueError:
        rate = float("nan")
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"{p}: <subject frameRate> must be a positive number, got {subject.get('frameRate')!r}")
    segs = subject.findall(f"{ns}segments/{ns}segment")
    if not segs:
        raise InputError(f"{p}: no <segment> in <segments>")
    names = [s.get("label", f"segment{i}") for i, s in enumerate(segs)]
    S = len(names)
    points: dict[str, dict[str, np.ndarray]] = {}
    for name, seg in zip(names, segs, strict=True):
        for point in seg.findall(f"{ns}points/{ns}point"):
            pos = point.find(f"{ns}pos_b")
            pos = point.find(f"{ns}pos_s") if pos is None else pos  # version 3
            if pos is not None:
                where = f"{p}: segment {name}: point {point.get('label')}"
                points.setdefault(name, {})[point.get("label", "")] = _floats(pos.text, 3, where, "position")
    times: list[float] = []
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
    contacts: list[np.ndarray] = []
    for frame in subject.iter(f"{ns}frame"):
        if frame.get("type") != "normal":
            continue
        where = f"{p}: frame {frame.get('index', len(times))}"
        o = frame.find(f"{ns}orientation")
        x = frame.find(f"{ns}position")
        if o is None or x is None:
            raise InputError(f"{where}: missing <orientation> or <position>")
        orientations.append(_floats(o.text, 4 * S, where, "orientation").reshape(S, 4))
        positions.append(_floats(x.text, 3 * S, where, "position").reshape(S, 3))
        try:
            times.append(float(frame.get("time", "nan")) / 1000.0)
        except ValueError:
            raise InputError(f"{where}: time {frame.get('time')!r} is not a number") from None
        fc = frame.find(f"{ns}footContacts")
        if fc is not None:
            contacts.append(_floats(fc.text, 4, where, "footContacts"))
    if not times:
        raise InputError(f"{p}: no frame of type 'normal' (a motion needs at least one)")
    t = np.array(times)
    t -= t[0]
    foot = np.array(contacts) if len(contacts) == len(times) else None
    return Motion(names, t, np.array(positions), np.array(orientations), rate, source=p, units="m",
                  foot_contacts=foot, points=points)

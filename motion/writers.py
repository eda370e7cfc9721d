"""Writers for the two motion formats mcret reads: Xsens MVNX (version 4) and BVH.

MVNX holds world segment positions and orientations per frame (plus named points in segment frames);
BVH holds a hierarchy with offsets and per-frame local Euler angles. Both are written from a
:class:`~mcret.motion.skeleton.Skeleton` driven by local rotations, so the two files describe the same
motion and read back to the same segment positions.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from mcret.motion.bvh import _Y_UP_TO_Z_UP, UNITS
from mcret.motion.skeleton import Skeleton, euler_zxy, rotation_to_quaternion


def _numbers(values: np.ndarray) -> str:
    return " ".join(f"{v:.6f}" for v in np.asarray(values).reshape(-1))


def write_mvnx(path: str | Path, skeleton: Skeleton, rate: float, positions: np.ndarray, rotations: np.ndarray,
               points: dict[str, dict[str, np.ndarray]] | None = None,
               foot_contacts: np.ndarray | None = None, label: str = "mcret") -> Path:
    """Write an MVNX 4 file.

    Args:
        path: output file.
        skeleton: the segments (labels and order).
        rate: frame rate [Hz].
        positions: (T, S, 3) world segment positions [m], Z up.
        rotations: (T, S, 3, 3) world segment orientations.
        points: named points per segment, in the segment frame [m] (``pos_b``).
        foot_contacts: (T, 4) flags (LeftFoot_Heel, LeftFoot_Toe, RightFoot_Heel, RightFoot_Toe).
        label: the subject label.
    """
    out = Path(path)
    T, S = positions.shape[:2]
    quats = rotation_to_quaternion(rotations)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4">',
             '\t<mvn version="mcret" build="mcret demo generator"/>',
             f'\t<subject label={quoteattr(label)} frameRate="{rate:g}" segmentCount="{S}" configuration="FullBody">',
             "\t\t<segments>"]
    for i, name in enumerate(skeleton.names):
        lines.append(f'\t\t\t<segment label={quoteattr(name)} id="{i + 1}">')
        seg_points = (points or {}).get(name, {})
        if seg_points:
            lines.append("\t\t\t\t<points>")
            for plabel, offset in seg_points.items():
                lines.append(f"\t\t\t\t\t<point label={quoteattr(plabel)}><pos_b>{_numbers(offset)}</pos_b></point>")
            lines.append("\t\t\t\t</points>")
        lines.append("\t\t\t</segment>")
    lines += ["\t\t</segments>", f'\t\t<frames segmentCount="{S}">']
    identity = np.tile([1.0, 0.0, 0.0, 0.0], S)
    lines += [f'\t\t\t<frame time="0" ms="0" type="identity"><orientation>{_numbers(identity)}</orientation>'
              f"<position>{_numbers(positions[0])}</position></frame>"]
    for k in range(T):
        time_ms = round(k * 1000.0 / rate)
        body = [f"<orientation>{_numbers(quats[k])}</orientation>", f"<position>{_numbers(positions[k])}</position>"]
        if foot_contacts is not None:
            body.append("<footContacts>" + " ".join(str(int(v)) for v in foot_contacts[k]) + "</footContacts>")
        lines.append(f'\t\t\t<frame time="{time_ms}" index="{k}" type="normal">{"".join(body)}</frame>')
    lines += ["\t\t</frames>", "\t</subject>", "</mvnx>", ""]
    out.write_text("\n".join(lines), encoding="utf-8")
    return out


def write_bvh(path: str | Path, skeleton: Skeleton, rate: float, root_positions: np.ndarray,
              local_rotations: np.ndarray, units: str = "cm", up: str = "y") -> Path:
    """Write a BVH file: root with 6 channels, every other joint 3 (``Zrotation Xrotation Yrotation``).

    Args:
        path: output file.
        skeleton: hierarchy and offsets (Z-up, metres).
        rate: frame rate [Hz].
        root_positions: (T, 3) root positions [m], Z up.
        local_rotations: (T, S, 3, 3) rotation of each segment relative to its parent (root: world).
        units: the file's length unit (``m``, ``cm``, ``mm``, ``in``).
        up: ``y`` (the usual BVH convention) or ``z``.
    """
    out = Path(path)
    scale = 1.0 / UNITS[units]
    C = _Y_UP_TO_Z_UP if up == "y" else np.eye(3)  # file coordinates → Z-up world: v_world = C v_file

    def vec(v: np.ndarray) -> str:
        return " ".join(f"{x:.6f}" for x in (C.T @ v) * scale)

    lines = ["HIERARCHY"]

    def joint(i: int, depth: int) -> None:
        pad = "\t" * depth
        head = "ROOT" if i == 0 else "JOINT"
        lines.append(f"{pad}{head} {skeleton.names[i]}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {vec(skeleton.offsets[i] if i else np.zeros(3))}")
        channels = "6 Xposition Yposition Zposition" if i == 0 else "3"
        lines.append(f"{pad}\tCHANNELS {channels} Zrotation Xrotation Yrotation")
        kids = skeleton.children(i)
        for k in kids:
            joint(k, depth + 1)
        if not kids:
            site = vec(skeleton.end_sites[i])
            lines.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET {site}", pad + "\t}"])
        lines.append(pad + "}")

    joint(0, 0)
    order = _depth_first(skeleton)
    T = root_positions.shape[0]
    lines += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / rate:.8f}"]
    for k in range(T):
        values = [vec(root_positions[k])]
        for i in order:
            angles = np.degrees(euler_zxy(C.T @ local_rotations[k, i] @ C))
            values.append(" ".join(f"{a:.6f}" for a in angles))
        lines.append(" ".join(values))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def _depth_first(skeleton: Skeleton) -> list[int]:
    """Segment indices in the order a BVH hierarchy lists them (depth first, children in order)."""
    order: list[int] = []

    def visit(i: int) -> None:
        order.append(i)
        for k in skeleton.children(i):
            visit(k)

    visit(0)
    return order

"""Authoring help: what will not work in a valid scenario, said before it runs (``mcret validate`` warnings).

Each warning names the file, line and column of the field it is about. They are not errors: the scenario
may still run (a reach the robot makes by leaning, a contact it positions slowly), but a new user should
know before the simulator tells them.
"""

from __future__ import annotations

import numpy as np

from mcret.motion.conventions import ARM
from mcret.motion.references import References
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.scenario.chains import polyline_length, robot_chain
from mcret.scenario.loader import LoadedScenario, build_scene, motion_references

LEAN = 0.15  # [m] how much farther than its arm a standing robot reaches by bending (waist, ankles)
MIN_DWELL = 0.3  # [s] a contact shorter than this (plus the force hand-off) is over before it is positioned


def _arm_reach(robot: RobotModel, link: str, frame_id: int) -> tuple[np.ndarray, float] | None:
    """(shoulder position at the reference posture, arm length to the link's surface) of an arm link."""
    side = "right" if link.startswith("right") or link.startswith("r_") else (
        "left" if link.startswith("left") or link.startswith("l_") else None)
    if side is None:
        return None
    points = robot_chain(robot, [f"{side}_{j}" for j in ARM], frame_id)
    if points is None:
        return None
    return points[0], polyline_length(points)


def warnings(loaded: LoadedScenario, robot: RobotModel, references: References | None = None) -> list[str]:
    """Every warning for a loaded scenario, each as ``file:line:col: path: message``."""
    s = loaded.scenario
    doc = loaded.document
    out: list[str] = []

    def add(loc: tuple[str | int, ...], message: str) -> None:
        pos = doc.where(loc)
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        out.append(f"{doc.path}:{where}: {'.'.join(str(x) for x in loc)}: warning: {message}")

    scene = build_scene(s)
    refs = references
    if refs is None and s.motion.type != "stream":
        refs = motion_references(loaded, robot)
    arms: dict[str, tuple[np.ndarray, float]] = {}
    for name, link in s.links.items():
        loi = robot.module.links_of_interest[link.robot_link or name]
        reach = _arm_reach(robot, link.robot_link or name, robot.surface(loi.surface).frame_id)
        if reach is not None:
            arms[name] = reach
    events = loaded.events
    base = RobotState(robot).q[:3]
    for i, ev in enumerate(events):
        loc: tuple[str | int, ...] = ("events", i) if isinstance(s.events, list) else ("events",)
        surface = scene.surfaces.get(ev.surface)
        if surface is None:
            continue
        if ev.type == "enter":
            if float((base - surface.center) @ surface.normal) < 0:
                add(loc, f"{ev.link} is to be put on {ev.surface}, whose face points away from the robot "
                    "(the robot stands behind its plane): the link cannot face it")
            if refs is not None and ev.link in arms and s.links[ev.link].track:
                track = ev.link if s.motion.type == "file" else (s.links[ev.link].human or ev.link)
                target = surface.project(refs.sample(track, ev.t)[0])
                shoulder, length = arms[ev.link]
                gap = float(np.linalg.norm(target - shoulder)) - length
                if gap > LEAN:
                    add(loc, f"{ev.link} on {ev.surface} at t = {ev.t} s: the contact point is {gap * 100:.0f} cm "
                        f"beyond the arm's reach from the shoulder ({length:.2f} m) at the reference posture")
        else:
            enter = next((e for e in reversed(events[:i]) if e.link == ev.link and e.type == "enter"), None)
            if enter is not None and ev.t - enter.t < MIN_DWELL + s.stabilize.handoff:
                add(loc, f"{ev.link} stays on {ev.surface} only {ev.t - enter.t:.2f} s: less than a placement needs "
                    f"(about {MIN_DWELL + s.stabilize.handoff:.2f} s with the hand-off); offline the clock waits, "
                    "live the contact is skipped")
    if s.motion.type == "keyframes":
        for track, frames in s.motion.links.items():
            link = next((n for n, lk in s.links.items() if (lk.human or n) == track), None)
            if link is None or link not in arms:
                continue
            shoulder, length = arms[link]
            for k, frame in enumerate(frames):
                gap = float(np.linalg.norm(np.asarray(frame.xyz) - shoulder)) - length
                if gap > LEAN:
                    add(("motion", "links", track, k, "xyz"), f"waypoint {frame.xyz} is {gap * 100:.0f} cm beyond "
                        f"the reach of {link} ({length:.2f} m from its shoulder at the reference posture)")
    return out

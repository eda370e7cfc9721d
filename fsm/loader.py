"""Load a scenario file: YAML with positions → pydantic → cross-checks, every error at once."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcret import config
from mcret.config import Document, Loc
from mcret.errors import InputError, closest_names
from mcret.fsm.scenario import KeyframeMotion, PlaneBody, Scenario
from mcret.motion.keyframes import KeyframeReferences, KeyframeTrack
from mcret.robots import load_robot
from mcret.robots.module import RobotModule
from mcret.scene import Scene


@dataclass
class LoadedScenario:
    """A validated scenario with its source document and robot module."""

    path: Path
    scenario: Scenario
    document: Document
    robot_module: RobotModule

    @property
    def name(self) -> str:
        """The scenario's name (default: the file name without extension)."""
        return self.scenario.name or self.path.stem


class _Problems:
    def __init__(self, doc: Document) -> None:
        self.doc = doc
        self.messages: list[str] = []

    def add(self, loc: Loc, message: str, *, key: bool = False, near: list[str] | None = None,
            among: list[str] | None = None) -> None:
        pos = self.doc.where(loc, key=key)
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        if among is not None:
            hint = closest_names(str(near[0]) if near else "", among) if near else []
            if hint:
                message += f"; closest valid names: {', '.join(hint)}"
            elif among:
                message += f"; valid names: {', '.join(among)}"
        self.messages.append(f"{self.doc.path}:{where}: {config.format_location(loc)}: {message}")


def build_scene(scenario: Scenario) -> Scene:
    """The environment of a scenario as plain geometry."""
    scene = Scene()
    for name, body in scenario.environment.items():
        if isinstance(body, PlaneBody):
            scene.add_plane(name, body.height, body.friction, body.surface)
        else:
            scene.add_box(name, body.size, body.pose.xyz, body.pose.rpy, body.friction,
                          {s.name: s.face for s in body.surfaces})
    return scene


def motion_references(scenario: Scenario) -> KeyframeReferences:
    """The scenario's motion source as link references (keyframes)."""
    motion = scenario.motion
    assert isinstance(motion, KeyframeMotion)
    tracks = {name: KeyframeTrack([k.t for k in frames], [list(k.xyz) for k in frames])
              for name, frames in motion.links.items()}
    return KeyframeReferences(tracks, motion.end)


def _check(s: Scenario, robot: RobotModule, joint_names: list[str], problems: _Problems) -> None:
    add = problems.add
    # environment: surface names unique
    surfaces: dict[str, str] = {}
    for bname, body in s.environment.items():
        names = [body.surface] if isinstance(body, PlaneBody) else [x.name for x in body.surfaces]
        for i, sname in enumerate(names):
            loc: Loc = ("environment", bname, "surface") if isinstance(body, PlaneBody) else (
                "environment", bname, "surfaces", i, "name")
            if sname in surfaces:
                add(loc, f"surface {sname!r} is already defined on {surfaces[sname]!r}")
            surfaces[sname] = bname
    # gains profile
    if isinstance(s.gains, str) and s.gains not in s.gain_profiles:
        add(("gains",), f"unknown gain profile {s.gains!r}", near=[s.gains], among=list(s.gain_profiles))
    # links
    robot_links = list(robot.links_of_interest)
    for lname, link in s.links.items():
        rl = link.robot_link or lname
        if rl not in robot.links_of_interest:
            loc = ("links", lname, "robot_link") if link.robot_link else ("links", lname)
            add(loc, f"robot {robot.name} has no link of interest {rl!r}", key=link.robot_link is None,
                near=[rl], among=robot_links)
        if link.contact is not None and link.contact not in surfaces:
            add(("links", lname, "contact"), f"unknown environment surface {link.contact!r}",
                near=[link.contact], among=list(surfaces))
    if not any(link.contact for link in s.links.values()):
        add(("links",), "no link is in contact at the start: at least one link needs `contact:` (E1)", key=True)
    # motion tracks
    motion = s.motion
    if isinstance(motion, KeyframeMotion):
        for track, frames in motion.links.items():
            if not frames:
                add(("motion", "links", track), "a keyframe track needs at least one waypoint")
            for i in range(1, len(frames)):
                if frames[i].t <= frames[i - 1].t:
                    add(("motion", "links", track, i, "t"), f"waypoint times must increase strictly: t = "
                        f"{frames[i].t} after t = {frames[i - 1].t}")
        for track in motion.links:
            if track not in s.links and track not in {lk.human for lk in s.links.values()}:
                add(("motion", "links", track), f"keyframe track {track!r} drives no link of interest",
                    key=True, near=[track], among=list(s.links))
        for lname, link in s.links.items():
            track = link.human or lname
            if link.track and track not in motion.links:
                add(("links", lname), f"link {lname!r} is tracked but the motion has no track {track!r}",
                    key=True, near=[track], among=list(motion.links))
        end = motion.end if motion.end is not None else max((k[-1].t for k in motion.links.values() if k),
                                                             default=0.0)
    else:  # pragma: no cover - other motion types come with the motion readers
        end = float("inf")
    # events: time order, link / surface exist, enter only when free, leave only when in contact
    in_contact = {lname: link.contact for lname, link in s.links.items() if link.contact}
    last_t = -1.0
    for i, ev in enumerate(s.events):
        loc = ("events", i)
        if ev.t < last_t:
            add((*loc, "t"), f"events must be in time order: t = {ev.t} comes after t = {last_t}")
        last_t = max(last_t, ev.t)
        if ev.t > end:
            add((*loc, "t"), f"event at t = {ev.t} s is after the end of the motion ({end} s)")
        if ev.link not in s.links:
            add((*loc, "link"), f"unknown link {ev.link!r}", near=[ev.link], among=list(s.links))
            continue
        if ev.surface not in surfaces:
            add((*loc, "surface"), f"unknown environment surface {ev.surface!r}", near=[ev.surface],
                among=list(surfaces))
            continue
        if ev.type == "enter":
            if ev.link in in_contact:
                add((*loc, "type"), f"{ev.link} enters {ev.surface} at t = {ev.t} but is already in contact "
                    f"with {in_contact[ev.link]}")
            in_contact[ev.link] = ev.surface
        else:
            if in_contact.get(ev.link) != ev.surface:
                now = in_contact.get(ev.link)
                add((*loc, "type"), f"{ev.link} leaves {ev.surface} at t = {ev.t} but is "
                    + (f"in contact with {now}" if now else "not in contact"))
            in_contact.pop(ev.link, None)
            if not in_contact:
                add((*loc, "type"), f"after this event at t = {ev.t} no link is in contact")
    # collisions
    bodies = set(robot.collision_bodies) | set(s.environment)
    for i, pair in enumerate(s.collisions):
        for field in ("body1", "body2"):
            name = getattr(pair, field)
            valid = robot.collision_bodies if field == "body1" else sorted(bodies)
            if name not in valid:
                add(("collisions", i, field), f"unknown collision body {name!r}", near=[name], among=list(valid))
        if pair.body2 in s.environment and isinstance(s.environment[pair.body2], PlaneBody):
            add(("collisions", i, "body2"), "collision pairs with a floor are not supported (use a box)")
    if isinstance(s.self_collisions, list):
        for i, pair in enumerate(s.self_collisions):
            for field in ("body1", "body2"):
                name = getattr(pair, field)
                if name not in robot.collision_bodies:
                    add(("self_collisions", i, field), f"unknown robot collision body {name!r}", near=[name],
                        among=robot.collision_bodies)
    # backend timing
    backend = s.backend
    if backend.type == "pybullet":
        ratio = s.dt / backend.physics_dt
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            add(("backend", "physics_dt"), f"the control period dt = {s.dt} s must be a whole number of "
                f"physics steps of {backend.physics_dt} s")
    joints = joint_names
    for jname, value in s.torque_limits.items():
        if jname not in joints:
            add(("torque_limits", jname), f"unknown joint {jname!r}", key=True, near=[jname], among=joints)
        elif value <= 0:
            add(("torque_limits", jname), f"torque limit must be > 0 N·m, got {value}")


def load_scenario(path: str | Path) -> LoadedScenario:
    """Read, validate and cross-check a scenario.

    Raises:
        InputError: every problem at once, each as ``file:line:col: path: message``.
    """
    doc = config.load_document(path)
    scenario = config.parse(Scenario, doc)
    try:
        robot = load_robot(scenario.robot)
    except InputError as exc:
        pos = doc.where(("robot",))
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        raise InputError(f"{doc.path}:{where}: robot: {exc}") from None
    module = robot.module
    problems = _Problems(doc)
    _check(scenario, module, robot.joint_names + list(robot.locked_joints), problems)
    if problems.messages:
        raise InputError("\n".join(problems.messages))
    return LoadedScenario(Path(path), scenario, doc, module)

"""Load a scenario file: YAML with positions → pydantic → cross-checks, every error at once."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcret.documents import yaml_source as config
from mcret.documents.yaml_source import Document, Loc
from mcret.environment.scene import Scene
from mcret.errors import InputError, closest_names
from mcret.motion.conventions import find_role, limb_of
from mcret.motion.events import DetectionParams, extract_events
from mcret.motion.files import read_motion
from mcret.motion.keyframes import KeyframeReferences, KeyframeTrack
from mcret.motion.live import LiveReferences
from mcret.motion.mapping import (
    HumanReferences,
    SegmentPoint,
    SmoothingSpec,
    auto_scale,
    hip_heading,
    point_trajectory,
    resolve_point,
)
from mcret.motion.model import Motion
from mcret.motion.segments import SEGMENTS, roles_needed
from mcret.robots import load_robot
from mcret.robots.model import RobotModel
from mcret.robots.module import RobotModule
from mcret.scenario.chains import body_scale, keep_out_box, limb_chains
from mcret.scenario.schema import Body, Event, FileMotion, KeyframeMotion, PlaneBody, Scenario, StreamMotion


@dataclass
class LoadedScenario:
    """A validated scenario with its source document and robot module."""

    path: Path
    scenario: Scenario
    document: Document
    robot_module: RobotModule
    motion: Motion | None = None  # the recorded human motion of a ``type: file`` motion
    events: list[Event] = dataclasses.field(default_factory=list)  # the scenario's events, or those extracted (auto)

    @property
    def name(self) -> str:
        """The scenario's name (default: the file name without extension)."""
        return self.scenario.name or self.path.stem


class Problems:
    """Problems of a document, each as ``file:line:col: path: message`` (with the closest valid names)."""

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
    return scene_of(scenario.environment)


def scene_of(bodies: dict[str, Body]) -> Scene:
    """Plain geometry of environment bodies (the robot's environment, or the recording's)."""
    scene = Scene()
    for name, body in bodies.items():
        if isinstance(body, PlaneBody):
            scene.add_plane(name, body.height, body.friction, body.surface)
        else:
            scene.add_box(name, body.size, body.pose.xyz, body.pose.rpy, body.friction,
                          {s.name: s.face for s in body.surfaces})
    return scene


def human_points(loaded: LoadedScenario) -> dict[str, SegmentPoint]:
    """Link name → the human contact point driving it (links with a ``human`` segment)."""
    assert loaded.motion is not None
    return {name: resolve_point(loaded.motion, link.human, link.human_point, link.human_offset)
            for name, link in loaded.scenario.links.items() if link.human is not None}


def live_references(loaded: LoadedScenario, robot: RobotModel) -> LiveReferences:
    """Listen to the scenario's MVN stream and wait for its first sample (the mapping's reference pose)."""
    from mcret.motion.mvn_stream import MvnReceiver, parse_url

    spec = loaded.scenario.motion
    assert isinstance(spec, StreamMotion)
    host, port = parse_url(spec.url)
    receiver = MvnReceiver(host, port, spec.character).start()
    points = {name: SegmentPoint(link.human, np.asarray(link.human_offset or (0.0, 0.0, 0.0), dtype=float))
              for name, link in loaded.scenario.links.items() if link.human is not None}
    base, sole = robot_base_and_sole(robot)
    refs = LiveReferences(receiver, points, base, base[2] - sole, spec.scale, spec.pelvis, spec.floor, spec.silence,
                          spec.resume, spec.velocity_window)
    try:
        refs.wait_first(spec.wait)
    except Exception:
        receiver.close()
        raise
    return refs


def motion_references(loaded: LoadedScenario, robot: RobotModel
                      ) -> KeyframeReferences | HumanReferences | LiveReferences:
    """The scenario's motion source as link references in the robot's world (track names: for keyframes
    the track names, for a motion file the link names)."""
    motion = loaded.scenario.motion
    if isinstance(motion, KeyframeMotion):
        tracks = {name: KeyframeTrack([k.t for k in frames], [list(k.xyz) for k in frames])
                  for name, frames in motion.links.items()}
        return KeyframeReferences(tracks, motion.end)
    if isinstance(motion, StreamMotion):
        return live_references(loaded, robot)
    assert loaded.motion is not None
    human = loaded.motion
    base, sole = robot_base_and_sole(robot)
    pelvis = pelvis_of(motion, human)
    points = human_points(loaded)
    if motion.scale != "auto" or motion.scaling == "global":
        scale = motion.scale if motion.scale != "auto" else auto_scale(human, pelvis, base[2] - sole, motion.floor)
        return HumanReferences(human, points, base, scale, pelvis, motion.relative_to,
                               SmoothingSpec(motion.filter.window, motion.filter.order))
    height = float(human.positions[0, human.index(pelvis), 2]) - motion.floor
    pelvis_scale = auto_scale(human, pelvis, base[2] - sole, motion.floor) if height > 0.3 else None
    s_body = body_scale(human, robot, pelvis_scale)
    targets = {name: robot.surface(robot.module.links_of_interest[loaded.scenario.links[name].robot_link or name]
                                   .surface).frame_id for name in points}
    chains = limb_chains(human, points, targets, robot, s_body)
    hips = find_role(human.segments, "right_hip"), find_role(human.segments, "left_hip")
    yaw = hip_heading(human, hips[0], hips[1]) if hips[0] and hips[1] else None
    box = keep_out_box(robot)
    arms = {name: side for name, p in points.items() if (limb := limb_of(p.segment)) and limb[0] == "arm"
            for side in (limb[1],)}
    return HumanReferences(human, points, base, s_body, pelvis, motion.relative_to,
                           SmoothingSpec(motion.filter.window, motion.filter.order), chains=chains,
                           heading_yaw=yaw, keep_out=(box, arms) if box is not None else None)


def pelvis_of(spec: FileMotion, motion: Motion) -> str:
    """The human root segment: the scenario's ``pelvis``, or the skeleton's by name (checked at load)."""
    if spec.pelvis is not None:
        return spec.pelvis
    found = find_role(motion.segments, "pelvis")
    return found if found is not None else motion.segments[0]


def robot_base_and_sole(robot: RobotModel) -> tuple[np.ndarray, float]:
    """Robot base position at half-sitting and the lowest sole corner height there [m]."""
    from mcret.robots.state import RobotState

    state = RobotState(robot)
    soles = [s for s in robot.module.surfaces if "sole" in s.lower()] or list(robot.module.surfaces)
    heights = []
    for name in soles:
        surface = robot.surface(name)
        pose = state.frame_pose(surface.frame_id)
        heights.append(float((pose.rotation @ surface.corners.T)[2].min() + pose.translation[2]))
    return state.q[:3].copy(), min(heights)


def extracted_events(loaded: LoadedScenario, motion: Motion | None = None) -> list[Event]:
    """Run the contact-event extraction on the scenario's (or the given) motion."""
    spec = loaded.scenario.motion
    assert isinstance(spec, FileMotion)
    motion = motion or loaded.motion
    assert motion is not None
    points = {name: point_trajectory(motion, point) for name, point in human_points(loaded).items()}
    d = spec.detection
    found, _ = extract_events(motion.times, motion.rate, points, scene_of(spec.recording).surfaces,
                              DetectionParams(d.enter_distance, d.leave_distance, d.max_speed, d.min_dwell),
                              SmoothingSpec(spec.filter.window, spec.filter.order))
    return [Event(link=e.link, surface=e.surface, t=round(e.t, 3), type=e.type) for e in found]


def _check_stream(s: Scenario, spec: StreamMotion, problems: Problems) -> None:
    """A live motion names MVN segments and gives contact points as offsets (the stream has no points)."""
    from mcret.motion.mvn_stream import MVN_SEGMENTS, parse_url

    add = problems.add
    try:
        parse_url(spec.url)
    except InputError as exc:
        add(("motion", "url"), str(exc))
    if spec.pelvis not in MVN_SEGMENTS:
        add(("motion", "pelvis"), f"not an MVN segment: {spec.pelvis!r}", near=[spec.pelvis], among=list(MVN_SEGMENTS))
    for lname, link in s.links.items():
        if link.human is None:
            if link.track:
                add(("links", lname), f"link {lname!r} is tracked but names no human segment (human: ...)", key=True)
        elif link.human not in MVN_SEGMENTS:
            add(("links", lname, "human"), f"not an MVN segment: {link.human!r}", near=[link.human],
                among=list(MVN_SEGMENTS))
        if link.human_point is not None:
            add(("links", lname, "human_point"), "the MVN stream carries no named points: give human_offset "
                "[x, y, z] in the segment frame instead")
    if s.events == "auto":
        add(("events",), "events: auto needs a recording (a motion file); a live stream has none")


def _check_motion_file(s: Scenario, spec: FileMotion, motion: Motion | None, surfaces: dict[str, str],
                       problems: Problems) -> float:
    """Segments, points and recording surfaces named by a file motion exist; returns the motion's end."""
    add = problems.add
    if motion is None:
        return float("inf")
    if spec.pelvis is not None and spec.pelvis not in motion.segments:
        add(("motion", "pelvis"), f"the motion has no segment {spec.pelvis!r}", near=[spec.pelvis],
            among=motion.segments)
    for lname, link in s.links.items():
        if link.human is None:
            if link.track:
                add(("links", lname), f"link {lname!r} is tracked but names no human segment (human: ...)", key=True)
            continue
        if link.human not in motion.segments:
            add(("links", lname, "human"), f"the motion has no segment {link.human!r}", near=[link.human],
                among=motion.segments)
            continue
        if link.human_point is not None and link.human_point not in motion.points.get(link.human, {}):
            add(("links", lname, "human_point"), f"segment {link.human} has no point {link.human_point!r}",
                near=[link.human_point], among=list(motion.points.get(link.human, {})))
        if link.human_point is not None and link.human_offset is not None:
            add(("links", lname, "human_offset"), "give human_point or human_offset, not both")
    _check_recording(spec.recording, surfaces, problems)
    return motion.duration


def _check_recording(recording: dict[str, Body], surfaces: dict[str, str], problems: Problems) -> None:
    """Recording surfaces must be named like the robot environment's (events name those)."""
    for name in scene_of(recording).surfaces:
        if name not in surfaces:
            body = next(b for b, x in recording.items()
                        if name in ([x.surface] if isinstance(x, PlaneBody) else [f.name for f in x.surfaces]))
            problems.add(("motion", "recording", body), f"recording surface {name!r} is not a surface of the robot's "
                         "environment (the events name environment surfaces)", key=True, near=[name],
                         among=list(surfaces))


def _check(s: Scenario, robot: RobotModule, joint_names: list[str], problems: Problems,
           recording_motion: Motion | None = None) -> None:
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
    # whole-body tracking: a recorded skeleton, and the robot links of its segments
    whole_body = s.resolved_whole_body()
    if whole_body is not None:
        if not isinstance(s.motion, FileMotion):
            add(("whole_body",), "whole_body follows a recorded human skeleton: it needs `motion: {type: file}`")
        missing = [r for r in roles_needed([n for n in SEGMENTS if whole_body.gain_of(n) is not None
                                            and whole_body.explicit(n)])
                   if r not in robot.skeleton]
        if missing:
            add(("whole_body",), f"robot {robot.name}'s module names no skeleton frame for {', '.join(missing)} "
                "(its `skeleton:` block)")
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
    elif isinstance(motion, StreamMotion):
        end = math.inf
        _check_stream(s, motion, problems)
        _check_recording(motion.recording, surfaces, problems)
    else:
        end = _check_motion_file(s, motion, recording_motion, surfaces, problems)
    if s.events == "online":
        if not isinstance(motion, StreamMotion):
            add(("events",), "events: online detects the contact changes in a live stream (motion: {type: stream})")
        elif not motion.recording:
            add(("motion", "recording"), "events: online needs the recording environment (where the person touches "
                "what) under motion.recording", key=True)
    elif s.events != "auto":
        check_events(s, s.events, surfaces, end, problems)
    elif not isinstance(motion, FileMotion):
        add(("events",), "events: auto extracts the events from a motion file; this motion has none")
    elif not motion.recording:
        add(("motion", "recording"), "events: auto needs the recording environment (where the person touched "
            "what) under motion.recording", key=True)
    # collisions
    bodies = set(robot.collision_bodies) | set(s.environment)
    explicit = s.collisions if isinstance(s.collisions, list) else []
    for i, pair in enumerate(explicit):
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
    seen: dict[frozenset[str], str] = {}
    if s.self_collisions == "robot":
        seen = {frozenset((p.body1, p.body2)): "the robot module's self-collision list"
                for p in robot.self_collisions}
    listed = [("self_collisions", i, p) for i, p in enumerate(s.self_collisions)] if isinstance(
        s.self_collisions, list) else []
    for section, i, pair in [*listed, *(("collisions", i, p) for i, p in enumerate(explicit))]:
        key = frozenset((pair.body1, pair.body2))
        if key in seen:
            add((section, i), f"the pair {pair.body1} ↔ {pair.body2} is already in {seen[key]}")
        seen.setdefault(key, f"{section}[{i}]")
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


def check_events(s: Scenario, events: list[Event], surfaces: dict[str, str], end: float, problems: Problems) -> None:
    """Events in time order, on known links and surfaces; enter only when free, leave only when in contact."""
    add = problems.add
    in_contact = {lname: link.contact for lname, link in s.links.items() if link.contact}
    last_t = -1.0
    auto = s.events == "auto"
    for i, ev in enumerate(events):

        def at(key: str, i: int = i) -> Loc:  # an extracted event has no line of its own: point at `events`
            return ("events",) if auto else ("events", i, key)

        if ev.t < last_t:
            add(at("t"), ("extracted " if auto else "") + f"events must be in time order: t = {ev.t} comes after "
                f"t = {last_t}")
        last_t = max(last_t, ev.t)
        if ev.t > end:
            add(at("t"), f"event at t = {ev.t} s is after the end of the motion ({end} s)")
        if ev.link not in s.links:
            add(at("link"), f"unknown link {ev.link!r}", near=[ev.link], among=list(s.links))
            continue
        if ev.surface not in surfaces:
            add(at("surface"), f"unknown environment surface {ev.surface!r}", near=[ev.surface],
                among=list(surfaces))
            continue
        if ev.type == "enter":
            if ev.link in in_contact:
                add(at("type"), f"{ev.link} enters {ev.surface} at t = {ev.t} but is already in contact "
                    f"with {in_contact[ev.link]}")
            in_contact[ev.link] = ev.surface
        else:
            if in_contact.get(ev.link) != ev.surface:
                now = in_contact.get(ev.link)
                add(at("type"), f"{ev.link} leaves {ev.surface} at t = {ev.t} but is "
                    + (f"in contact with {now}" if now else "not in contact"))
            in_contact.pop(ev.link, None)
            if not in_contact:
                add(at("type"), f"after this event at t = {ev.t} no link is in contact")


def load_scenario(path: str | Path) -> LoadedScenario:
    """Read, validate and cross-check a scenario.

    Raises:
        InputError: every problem at once, each as ``file:line:col: path: message``.
    """
    suffix = Path(path).suffix.lower()
    if suffix in (".mvnx", ".bvh"):
        raise InputError(f"{path}: this is a motion file ({suffix[1:].upper()}), not a scenario: give a scenario "
                         "YAML file that names it under `motion: {type: file, file: ...}` (e.g. scenarios/table.yaml; "
                         "`mcret batch TEMPLATE.yaml MOTIONS...` runs motion files through a template)")
    doc = config.load_document(path)
    scenario = config.parse(Scenario, doc)
    try:
        robot = load_robot(scenario.robot)
    except InputError as exc:
        pos = doc.where(("robot",))
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        raise InputError(f"{doc.path}:{where}: robot: {exc}") from None
    module = robot.module
    problems = Problems(doc)
    motion = _read_motion(scenario, Path(path), doc)
    _check(scenario, module, robot.joint_names + list(robot.locked_joints), problems, motion)
    if problems.messages:
        raise InputError("\n".join(problems.messages))
    loaded = LoadedScenario(Path(path), scenario, doc, module, motion,
                            list(scenario.events) if isinstance(scenario.events, list) else [])
    if scenario.events == "auto":
        loaded.events = extracted_events(loaded)
        surfaces = set(build_scene(scenario).surfaces)
        check_events(scenario, loaded.events, {n: n for n in surfaces}, motion.duration if motion else math.inf,
                     problems)
        if problems.messages:
            raise InputError("\n".join(problems.messages))
    return loaded


def _read_motion(scenario: Scenario, path: Path, doc: Document) -> Motion | None:
    """Read a ``type: file`` motion (relative to the scenario file); errors name the scenario's line too."""
    spec = scenario.motion
    if not isinstance(spec, FileMotion):
        return None
    options: dict[str, object] = {}
    if spec.units is not None:
        options["units"] = spec.units
    if spec.up is not None:
        options["up"] = spec.up
    if spec.skip_first:
        options["skip_first"] = True
    file = (path.parent / spec.file) if not Path(spec.file).is_absolute() else Path(spec.file)
    try:
        return read_motion(file, **options)
    except InputError as exc:
        pos = doc.where(("motion", "file"))
        where = f"{pos.line}:{pos.column}" if pos else "1:1"
        raise InputError(f"{doc.path}:{where}: motion.file: {exc}") from None

"""``mcret robot check MODULE``: what a robot module gives, and whether its reference posture stands in PyBullet."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mcret.backends.base import Command
from mcret.backends.pybullet import PybulletBackend
from mcret.environment.scene import Scene
from mcret.robots.loader import load_robot
from mcret.robots.model import RobotModel
from mcret.robots.spatial import tilt_deg
from mcret.robots.state import RobotState
from mcret.tasks.support import contact_support_polygon, signed_margin, weight_bearing

STAND_TIME = 2.0  # [s] simulated with the joints servoed at the reference posture
GROUND_TOLERANCE = 0.002  # [m] a downward surface this close to z = 0 at the reference posture stands on the floor
MAX_DRIFT = 0.02  # [m] base drift allowed over STAND_TIME
MAX_TILT = 5.0  # [deg] base tilt allowed over STAND_TIME


@dataclass
class RobotCheck:
    """The figures of one robot module and the verdict of its standing test.

    Attributes:
        name: robot name.
        joints: actuated joints in the QP model; locked: joints locked out of it.
        mass: Pinocchio's total mass [kg]; simulator_mass: PyBullet's, after the module's fixes [kg].
        link_masses: mass of each body [kg] (Pinocchio's inertias, fixed links merged into their joint's).
        surfaces: name → link, size [m] and world centre at the reference posture [m].
        standing: the surfaces the reference posture stands on (facing down at the floor).
        com: CoM at the reference posture [m]; com_margin: its signed distance inside the standing support
            polygon [m].
        drift, tilt, min_margin: over the PyBullet stand: base drift [m], largest base tilt [deg], smallest CoM
            margin [m].
        other_contacts: robot links other than the standing ones that touched the floor.
        problems: what failed; empty when the module passes.
    """

    name: str
    joints: int
    locked: int
    mass: float
    simulator_mass: float = 0.0
    link_masses: dict[str, float] = field(default_factory=dict)
    surfaces: dict[str, dict[str, object]] = field(default_factory=dict)
    standing: list[str] = field(default_factory=list)
    com: list[float] = field(default_factory=list)
    com_margin: float = float("nan")
    drift: float = float("nan")
    tilt: float = float("nan")
    min_margin: float = float("nan")
    other_contacts: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def _standing_surfaces(robot: RobotModel, state: RobotState) -> list[tuple[str, pin.SE3]]:
    out = []
    for name, surface in robot.surfaces.items():
        pose = state.frame_pose(surface.frame_id)
        if weight_bearing(pose) and abs(pose.translation[2]) <= GROUND_TOLERANCE:
            out.append((name, pose))
    return out


def check_robot(name_or_path: str) -> RobotCheck:
    """Load a robot module and check it (raises InputError for a module with an error)."""
    robot = load_robot(name_or_path)
    report = RobotCheck(robot.name, robot.na, len(robot.locked_joints), robot.mass)
    model = robot.model
    body_of: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY:
            body_of.setdefault(frame.parentJoint, frame.name)
    report.link_masses = {body_of.get(j, model.names[j]): float(model.inertias[j].mass)
                          for j in range(1, model.njoints)}
    state = RobotState(robot)
    q0 = robot.half_sitting()
    state.update(q0, np.zeros(robot.nv))
    for name, surface in robot.surfaces.items():
        centre = state.frame_pose(surface.frame_id).translation
        report.surfaces[name] = {"link": surface.link, "size": list(surface.size),
                                 "centre": [round(float(c), 4) for c in centre]}
    standing = _standing_surfaces(robot, state)
    report.standing = [n for n, _ in standing]
    com = state.com
    report.com = [float(c) for c in com]
    if len(standing) == 0:
        report.problems.append(f"no contact surface faces down at z = 0 (within {GROUND_TOLERANCE * 1000:.0f} mm) "
                               "in the reference posture: half_sitting.base.xyz[2] does not put the soles on the floor")
        return report
    polygon = contact_support_polygon([(robot.surface(n), pose) for n, pose in standing])
    report.com_margin = signed_margin(com, polygon)
    if report.com_margin <= 0:
        report.problems.append(f"the reference posture's CoM lies {-report.com_margin * 1000:.1f} mm outside its "
                               "support polygon")
    _stand_in_pybullet(robot, q0, report, {robot.surface(n).link for n in report.standing})
    return report


def _stand_in_pybullet(robot: RobotModel, q0: np.ndarray, report: RobotCheck, feet: set[str]) -> None:
    scene = Scene()
    scene.add_plane("floor", 0.0, 1.0, "ground")
    backend = PybulletBackend(physics_dt=0.001, control="position")
    dt = 0.005
    try:
        backend.connect(robot, scene, q0, dt)
        p = backend.p
        report.simulator_mass = float(sum(p.getDynamicsInfo(backend.body, link, physicsClientId=backend.client)[0]
                                          for link in range(-1, p.getNumJoints(backend.body,
                                                                               physicsClientId=backend.client))))
        backend.lower(q0)
        start = backend.read().q.copy()
        state = RobotState(robot)
        hold = Command(np.zeros(robot.nv), None, q0, np.zeros(robot.nv))
        tilt, margin, others = 0.0, np.inf, set()
        for _ in range(round(STAND_TIME / dt)):
            backend.write(hold)
            reading = backend.read()
            state.update(reading.q, reading.v)
            tilt = max(tilt, tilt_deg(pin.XYZQUATToSE3(reading.q[:7]).rotation))
            placed = [(robot.surface(n), state.frame_pose(robot.surface(n).frame_id)) for n in report.standing]
            margin = min(margin, signed_margin(state.com, contact_support_polygon(placed)))
            others |= {c.link for c in reading.contacts if c.link not in feet}
        report.drift = float(np.linalg.norm(reading.q[:2] - start[:2]))
        report.tilt, report.min_margin, report.other_contacts = tilt, float(margin), sorted(others)
    finally:
        backend.close()
    if report.drift > MAX_DRIFT or report.tilt > MAX_TILT:
        report.problems.append(f"the reference posture does not stand in PyBullet: the base drifted "
                               f"{report.drift * 1000:.1f} mm and tilted {report.tilt:.1f}° in {STAND_TIME:.0f} s "
                               f"(allowed {MAX_DRIFT * 1000:.0f} mm, {MAX_TILT:.0f}°)")
    if report.other_contacts:
        report.problems.append("links other than the standing ones touched the floor: "
                               + ", ".join(report.other_contacts))


def format_check(report: RobotCheck) -> str:
    """The check as text lines."""
    lines = [f"robot {report.name}: {report.joints} actuated joints ({report.locked} locked), "
             f"mass {report.mass:.2f} kg (PyBullet {report.simulator_mass:.2f} kg)"]
    heavy = sorted(report.link_masses.items(), key=lambda kv: -kv[1])[:6]
    lines.append("  heaviest bodies: " + ", ".join(f"{n} {m:.2f} kg" for n, m in heavy))
    for name, s in report.surfaces.items():
        size = "x".join(f"{v * 1000:.0f}" for v in s["size"])  # type: ignore[attr-defined]
        lines.append(f"  surface {name}: on {s['link']}, {size} mm, centre {s['centre']} m at the reference posture")
    lines.append(f"  stands on {', '.join(report.standing) or 'nothing'}; CoM {np.round(report.com, 3).tolist()} m, "
                 f"margin in the support polygon {report.com_margin * 1000:.1f} mm")
    if not np.isnan(report.drift):
        lines.append(f"  PyBullet, {STAND_TIME:.0f} s servoed at the reference posture: "
                     f"drift {report.drift * 1000:.1f} mm, "
                     f"tilt {report.tilt:.2f}°, smallest CoM margin {report.min_margin * 1000:.1f} mm, other links on "
                     f"the floor: {', '.join(report.other_contacts) or 'none'}")
    lines.append("  " + ("; ".join(report.problems) if report.problems else "ok"))
    return "\n".join(lines)

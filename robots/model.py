"""The Pinocchio model of a robot module: names, limits, surfaces, collision hulls, postures."""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from mcret.errors import InputError, UnknownNameError
from mcret.robots.module import RobotModule, SurfaceSpec

SURFACE_TOLERANCE = 0.005  # [m] how far a contact surface's centre may lie off its link's collision hull


def find_mesh(uri: str, urdf: Path, package_dirs: list[Path]) -> Path | None:
    """The file a URDF mesh ``filename`` names (``package://NAME/...`` in the first package folder holding it,
    ``file://`` or a path, relative to the URDF's folder), or None when it is not there."""
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        return next((d / rest for d in package_dirs if (d / rest).is_file()), None)
    path = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
    path = path if path.is_absolute() else urdf.parent / path
    return path if path.is_file() else None


def _check_meshes(urdf: Path, package_dirs: list[Path]) -> None:
    """Every mesh file the URDF names exists (a clear error instead of Pinocchio's)."""
    root = ET.parse(urdf).getroot()
    for link in root.findall("link"):
        for mesh in link.iter("mesh"):
            uri = mesh.get("filename", "")
            if find_mesh(uri, urdf, package_dirs) is None:
                raise InputError(f"{urdf}: link {link.get('name')!r} names the mesh {uri}, which is not there "
                                 f"(looked under {', '.join(str(d) for d in package_dirs)})")


def _circle(radius: float, n: int = 16) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a)])


def _shape_points(geom: pin.GeometryObject, body: str) -> np.ndarray:
    """Points whose convex hull is the collision shape (meshes: their vertices; spheres, cylinders, capsules,
    boxes: sampled on their surface with 16 points per circle, within 2 % of the radius) [m], shape frame."""
    shape = geom.geometry
    if hasattr(shape, "vertices"):
        return np.asarray(shape.vertices(), dtype=float) * np.asarray(geom.meshScale, dtype=float)
    if isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide, dtype=float)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    if isinstance(shape, coal.Sphere):
        rings = [(shape.radius * np.cos(t), shape.radius * np.sin(t)) for t in np.linspace(-np.pi / 2, np.pi / 2, 9)]
        return np.vstack([np.column_stack([_circle(r), np.full(16, z)]) for r, z in rings])
    if isinstance(shape, coal.Cylinder | coal.Capsule):
        h = shape.halfLength
        ends = [np.column_stack([_circle(shape.radius), np.full(16, z)]) for z in (-h, h)]
        if isinstance(shape, coal.Capsule):
            ends += [np.array([[0.0, 0.0, -h - shape.radius], [0.0, 0.0, h + shape.radius]])]
        return np.vstack(ends)
    raise InputError(f"collision geometry of {body} is a {type(shape).__name__}; meshes, boxes, spheres, "
                     "cylinders and capsules are supported")


@dataclass(frozen=True)
class Surface:
    """A rectangular contact surface, registered as a Pinocchio frame whose z axis is the outward normal.

    Attributes:
        name: surface name.
        link: the link frame it is fixed to.
        frame_id: Pinocchio id of the surface frame (origin at the rectangle centre).
        size: side lengths along the frame's x and y axes [m].
        corners: (4, 3) corner positions in the surface frame [m] (z = 0).
    """

    name: str
    link: str
    frame_id: int
    size: tuple[float, float]
    corners: np.ndarray

    def world_corners(self, pose: pin.SE3) -> np.ndarray:
        """(4, 3) corner positions in the world [m] with the surface frame at ``pose``."""
        return (pose.rotation @ self.corners.T).T + pose.translation


def _surface_placement(spec: SurfaceSpec) -> pin.SE3:
    z = np.asarray(spec.normal, dtype=float)
    z /= np.linalg.norm(z)
    x = np.asarray(spec.tangent, dtype=float)
    x -= z * (x @ z)
    if np.linalg.norm(x) < 1e-9:
        raise InputError(f"surface tangent {spec.tangent} is parallel to its normal {spec.normal}")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return pin.SE3(np.column_stack([x, y, z]), np.asarray(spec.center, dtype=float))


def urdf_joint_order(urdf: Path) -> list[str]:
    """Names of the URDF's movable joints in file order (the usual hardware/PyBullet order)."""
    root = ET.parse(urdf).getroot()
    return [j.get("name", "") for j in root.findall("joint") if j.get("type") not in ("fixed", "floating")]


class RobotModel:
    """A robot module turned into a Pinocchio model with a free-flyer.

    Locked joints are removed (``pin.buildReducedModel``); everything is looked up by name, since
    Pinocchio orders joints differently from the URDF.

    Attributes:
        module: the robot module it was built from.
        model: the Pinocchio model used by the controller (free-flyer, locked joints removed).
        collision_model: convex hulls of the module's collision bodies.
        joint_names: actuated joint names in Pinocchio order (index i ↔ q[7+i], v[6+i], u[i]).
        q_min, q_max: configuration bounds (nq,), ±inf on the free-flyer.
        v_max: velocity bounds (nv,) [rad/s], inf on the free-flyer.
        tau_max: torque bounds (na,) [N·m].
        limit_deceleration: the braking reserve of the joint-limit bounds [rad/s²].
    """

    def __init__(self, module: RobotModule, source_dir: Path | None = None) -> None:
        self.module = module
        self.name = module.name
        self.urdf_path, package_dirs = module.urdf.resolve(source_dir)
        self.package_dirs = package_dirs
        _check_meshes(self.urdf_path, package_dirs)
        full, full_collision, full_visual = pin.buildModelsFromUrdf(
            str(self.urdf_path),
            package_dirs=[str(d) for d in package_dirs],
            root_joint=pin.JointModelFreeFlyer(),
        )
        self.full_model = full
        full_names = list(full.names)[2:]
        for jname in module.locked_joints:
            if jname not in full_names:
                raise UnknownNameError("joint", jname, full_names)
        q_lock = pin.neutral(full)
        lock_ids = []
        for jname, value in module.locked_joints.items():
            jid = full.getJointId(jname)
            q_lock[full.joints[jid].idx_q] = value
            lock_ids.append(jid)
        if lock_ids:
            model, geoms = pin.buildReducedModel(full, [full_collision, full_visual], lock_ids, q_lock)
            collision_full, visual_full = geoms
        else:
            model, collision_full, visual_full = full, full_collision, full_visual
        self.model: pin.Model = model
        self.nq, self.nv = model.nq, model.nv
        self.na = self.nv - 6
        self.joint_names: list[str] = list(model.names)[2:]
        self._joint_index = {n: i for i, n in enumerate(self.joint_names)}
        self.locked_joints = dict(module.locked_joints)

        self.urdf_order = urdf_joint_order(self.urdf_path)
        if module.reference_joint_order == "urdf":
            self.reference_order = [n for n in self.urdf_order if n in self._joint_index]
        else:
            for n in module.reference_joint_order:
                self.joint_index(n)
            self.reference_order = list(module.reference_joint_order)

        self.q_min = np.full(self.nq, -np.inf)
        self.q_max = np.full(self.nq, np.inf)
        self.q_min[7:] = model.lowerPositionLimit[7:]
        self.q_max[7:] = model.upperPositionLimit[7:]
        self.v_max = np.full(self.nv, np.inf)
        self.v_max[6:] = model.velocityLimit[6:]
        self.tau_max = np.array(model.effortLimit[6:], dtype=float)
        self.limit_deceleration = module.limit_deceleration
        if module.torque_limits is not None:
            self.tau_max[:] = module.torque_limits.default
            self.set_torque_limits(module.torque_limits.joints)

        self.frame_names = [f.name for f in model.frames]
        self.base_frame = module.base_frame
        self.base_frame_id = self.frame_id(module.base_frame)
        self.surfaces: dict[str, Surface] = {}
        for sname, spec in module.surfaces.items():
            self._add_surface(sname, spec)
        for lname, link in module.links_of_interest.items():
            self.frame_id(link.frame)
            if link.surface not in self.surfaces:
                raise UnknownNameError(f"surface (links_of_interest.{lname})", link.surface, list(self.surfaces))
        from mcret.motion.conventions import ROLES

        for role, frame in module.skeleton.items():
            if role not in ROLES or role == "pelvis":
                raise UnknownNameError("skeleton role", role, [r for r in ROLES if r != "pelvis"])
            self.frame_id(frame)
        self._add_visual_collisions(collision_full, visual_full, module.collision_from_visual)
        self.collision_model = self._build_hulls(collision_full, module.collision_bodies)
        self.collision_body_names = [g.name for g in self.collision_model.geometryObjects]
        self._check_surfaces_on_links()
        for pair in module.self_collisions:
            for body in (pair.body1, pair.body2):
                if body not in self.collision_body_names:
                    raise UnknownNameError("collision body", body, self.collision_body_names)
        for body in module.environment_collisions.bodies:
            if body not in self.collision_body_names:
                raise UnknownNameError("collision body (environment_collisions.bodies)", body,
                                       self.collision_body_names)
        self.mass = float(sum(i.mass for i in model.inertias))

    # ----------------------------------------------------------------------------------------- names
    @functools.cached_property
    def compiled_kinematics(self) -> bool:
        """True when the compiled tree kinematics covers the model's joints (:mod:`mcret.robots.tree`)."""
        from mcret.robots.tree import compiled_kinematics_covers

        return compiled_kinematics_covers(self.model)

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in u (and in q[7:], v[6:])."""
        try:
            return self._joint_index[name]
        except KeyError:
            raise UnknownNameError("joint", name, self.joint_names) from None

    def frame_id(self, name: str) -> int:
        """Pinocchio id of a frame (link, sensor or surface frame)."""
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, self.frame_names)
        return int(self.model.getFrameId(name))

    def surface(self, name: str) -> Surface:
        """A contact surface by name."""
        try:
            return self.surfaces[name]
        except KeyError:
            raise UnknownNameError("surface", name, list(self.surfaces)) from None

    def bodies_moving_with(self, frame: str) -> list[str]:
        """The collision bodies on the joint that carries ``frame`` (a link of interest's own hull: on G1 the
        rubber hand's frame has no hull of its own, its mesh is part of the wrist-yaw link's)."""
        joint = self.model.frames[self.frame_id(frame)].parentJoint
        return [b for b in self.collision_body_names if self.model.frames[self.frame_id(b)].parentJoint == joint]

    def collision_body(self, name: str) -> int:
        """Index of a robot collision body (convex hull) in ``collision_model``."""
        if name not in self.collision_body_names:
            raise UnknownNameError("collision body", name, self.collision_body_names)
        return self.collision_body_names.index(name)

    # --------------------------------------------------------------------------------------- limits
    def set_torque_limits(self, limits: dict[str, float]) -> None:
        """Override torque limits [N·m] by joint name (locked joints are ignored)."""
        for jname, value in limits.items():
            if jname in self.locked_joints:
                continue
            if value <= 0:
                raise InputError(f"torque limit of {jname} must be > 0, got {value}")
            self.tau_max[self.joint_index(jname)] = value

    # ------------------------------------------------------------------------------------- postures
    def configuration(self, base_xyz: tuple[float, float, float], base_rpy: tuple[float, float, float],
                      joints: dict[str, float]) -> np.ndarray:
        """A configuration vector q (nq,) from a base pose and joint values by name (others 0)."""
        q = pin.neutral(self.model)
        q[:3] = base_xyz
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(np.asarray(base_rpy, dtype=float))).coeffs()
        for jname, value in joints.items():
            if jname in self.locked_joints:
                continue
            q[7 + self.joint_index(jname)] = value
        return q

    def half_sitting(self) -> np.ndarray:
        """The module's half-sitting configuration (nq,)."""
        hs = self.module.half_sitting
        return self.configuration(hs.base.xyz, hs.base.rpy, hs.joints)

    def joint_map(self, q: np.ndarray) -> dict[str, float]:
        """Actuated joint values of q by name."""
        return {n: float(q[7 + i]) for i, n in enumerate(self.joint_names)}

    # ------------------------------------------------------------------------------------- building
    def _add_surface(self, name: str, spec: SurfaceSpec) -> None:
        parent = self.frame_id(spec.frame)
        frame = self.model.frames[parent]
        placement = frame.placement * _surface_placement(spec)
        fid = self.model.addFrame(
            pin.Frame(name, frame.parentJoint, parent, placement, pin.FrameType.OP_FRAME)
        )
        self.frame_names.append(name)
        hx, hy = spec.size[0] / 2, spec.size[1] / 2
        corners = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
        self.surfaces[name] = Surface(name, spec.frame, int(fid), (spec.size[0], spec.size[1]), corners)

    def _check_surfaces_on_links(self) -> None:
        """Every surface on a collision body lies on that body's hull (within :data:`SURFACE_TOLERANCE`)."""
        for name, surface in self.surfaces.items():
            frame = self.model.frames[surface.frame_id]
            clouds = [self.hull_points[b] for b in self.bodies_moving_with(name)]
            if not clouds:
                continue
            hull = ConvexHull(np.vstack(clouds))
            distance = float((hull.equations[:, :3] @ frame.placement.translation + hull.equations[:, 3]).max())
            if abs(distance) > SURFACE_TOLERANCE:
                where = "outside" if distance > 0 else "inside"
                raise InputError(f"robot module {self.name}: surfaces.{name}.center lies {abs(distance) * 1000:.1f} mm "
                                 f"{where} the collision shapes of its link {surface.link} (expected on them, within "
                                 f"{SURFACE_TOLERANCE * 1000:.0f} mm)")

    def _add_visual_collisions(self, collision: pin.GeometryModel, visual: pin.GeometryModel,
                               links: list[str]) -> None:
        """Add the visual meshes of ``links`` (module field ``collision_from_visual``) to ``collision``."""
        with_visual = sorted({self.model.frames[g.parentFrame].name for g in visual.geometryObjects})
        for link in links:
            if link not in with_visual:
                raise UnknownNameError("link with a visual mesh (collision_from_visual)", link, with_visual)
            for geom in visual.geometryObjects:
                if self.model.frames[geom.parentFrame].name == link:
                    collision.addGeometryObject(geom.copy())

    def _build_hulls(self, source: pin.GeometryModel, bodies: list[str]) -> pin.GeometryModel:
        """One convex hull per collision body: every mesh rigidly attached to the body's joint.

        With locked joints (fingers) removed, their meshes are rigid parts of the parent body and are
        merged into its hull, so the damper keeps whole hands, fingers included, away from obstacles.
        """
        out = pin.GeometryModel()
        self.hull_points: dict[str, np.ndarray] = {}  # body → its mesh vertices in its joint's frame [m]
        by_joint: dict[int, list[pin.GeometryObject]] = {}
        for geom in source.geometryObjects:
            by_joint.setdefault(geom.parentJoint, []).append(geom)
        links_with_mesh = sorted({self.model.frames[g.parentFrame].name for g in source.geometryObjects})
        for body in bodies:
            if body not in links_with_mesh:
                raise UnknownNameError("collision body (a link with a collision mesh)", body, links_with_mesh)
            fid = self.frame_id(body)
            joint = self.model.frames[fid].parentJoint
            points = [(geom.placement.rotation @ _shape_points(geom, body).T).T + geom.placement.translation
                      for geom in by_joint[joint]]
            cloud = np.vstack(points)
            self.hull_points[body] = cloud
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(0, len(cloud))
            bvh.addVertices(cloud)
            bvh.endModel()
            bvh.buildConvexHull(True, "Qt")
            out.addGeometryObject(pin.GeometryObject(body, joint, fid, pin.SE3.Identity(), bvh.convex))
        return out

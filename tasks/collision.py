"""Collision avoidance by the velocity damper (8), on convex hulls, with Pinocchio/coal distances.

For a pair (b1, b2) with distance d, witness points p1, p2 and unit normal n from b1 to b2,
ḋ = nᵀ(ṗ2 − ṗ1) and, with witness points fixed on their bodies, d̈ ≈ nᵀ(J2 − J1) q̈ + nᵀ(J̇2 − J̇1) q̇.
Below the influence distance d_i the QP enforces (8):

    d̈ ≥ (1/Δt) (−ξ (d − d_s)/(d_i − d_s) − ḋ)

so that the approach speed after one tick is at most ξ (d − d_s)/(d_i − d_s). A pair that enters its
influence distance faster than ξ would demand an impossible one-tick deceleration; as in mc_rtc's
automatic damping, ξ is then raised at activation to the current approach speed (times 1.05), so the
constraint starts satisfied and brakes the approach over the remaining distance. It returns to the
configured ξ when the pair leaves the influence distance.

A robot hull approaching a flat environment box face-to-face has no unique witness point: it jumps
between hull corners from tick to tick, and constraining only one lets the others rotate through the
security distance. For robot ↔ environment-box pairs, rows are therefore written for coal's witness
points and for the ``box_points`` hull vertices closest to the box (exact vertex-to-box distances),
which bounds the whole face; hull ↔ hull pairs use coal's witness points only.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from mcret import _native
from mcret.errors import InputError, UnknownNameError
from mcret.robots.model import RobotModel
from mcret.robots.module import CollisionPairSpec
from mcret.robots.spatial import cross
from mcret.robots.state import RobotState

_min_distance = operator.attrgetter("min_distance")
BROAD_PHASE_MARGIN = 0.05  # [m] a pair is evaluated exactly when its bound is within d_i + this
# The bound costs ~60 µs a tick in numpy overhead and ~0.3 µs a pair, the exact hull distance ~0.7 µs a pair
# (measured here, docs/robustness.md): below this many pairs every pair is evaluated exactly.
BROAD_PHASE_MIN_PAIRS = 128
# Security distance [m] of a pair whose bodies may touch (set_touching): within the touch tolerance of the
# placement (a forearm link flush with the hand edge must let the edge reach the surface), not at contact, where
# the witness normal of two touching hulls is no longer defined (a damper at d_s = 0 made the QP infeasible)
TOUCH_SECURITY = 0.0005


@dataclass(frozen=True)
class EnvironmentBody:
    """A fixed body of the environment for distance queries.

    Attributes:
        name: body name, used by collision pairs.
        shape: a coal collision geometry (e.g. ``coal.Box(lx, ly, lz)``, full side lengths [m]).
        placement: world pose of the shape's centre.
    """

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3


@dataclass
class PairReading:
    """Distance state of one pair (or of one hull vertex of a box pair) at the current tick (world frame)."""

    distance: float
    point1: np.ndarray
    point2: np.ndarray
    normal: np.ndarray
    vertex: int = -1


class CollisionAvoidance:
    """All collision pairs of a stack, evaluated once per tick with one ``computeDistances`` call.

    Args:
        robot: robot model (its convex hulls).
        pairs: pairs of bodies (robot link names, or environment body names as body2).
        environment: fixed environment bodies.
        box_points: rows per robot ↔ environment-box pair (closest hull vertices).
    """

    def __init__(self, robot: RobotModel, pairs: list[CollisionPairSpec],
                 environment: list[EnvironmentBody] | None = None, box_points: int = 6) -> None:
        self.robot = robot
        self.geom = pin.GeometryModel()
        for g in robot.collision_model.geometryObjects:
            self.geom.addGeometryObject(g)
        self.environment = list(environment or [])
        n_robot = len(self.geom.geometryObjects)
        for body in self.environment:
            if body.name in robot.collision_body_names:
                raise InputError(f"environment body {body.name!r} has the name of a robot body")
            self.geom.addGeometryObject(pin.GeometryObject(body.name, 0, 0, body.placement, body.shape))
        names = [g.name for g in self.geom.geometryObjects]
        self.pairs = list(pairs)
        self._joints: list[tuple[int, int]] = []
        seen: set[frozenset[str]] = set()
        for spec in self.pairs:
            key = frozenset((spec.body1, spec.body2))
            if key in seen:
                raise InputError(f"collision pair {spec.body1} ↔ {spec.body2} is listed twice")
            seen.add(key)
            if spec.body1 not in names[:n_robot]:
                raise UnknownNameError("robot collision body", spec.body1, names[:n_robot])
            if spec.body2 not in names:
                raise UnknownNameError("collision body", spec.body2, names)
            i1, i2 = names.index(spec.body1), names.index(spec.body2)
            self.geom.addCollisionPair(pin.CollisionPair(i1, i2))
            self._joints.append((self.geom.geometryObjects[i1].parentJoint,
                                 self.geom.geometryObjects[i2].parentJoint))
        # robot-vs-box pairs: hull vertices in the joint frame, and the box's frame and half sizes
        self.box_points = box_points
        self._box_pairs: dict[int, tuple[np.ndarray, pin.SE3, np.ndarray, int]] = {}
        for k, spec in enumerate(self.pairs):
            g1 = self.geom.geometryObjects[names.index(spec.body1)]
            g2 = self.geom.geometryObjects[names.index(spec.body2)]
            if g2.parentJoint == 0 and isinstance(g2.geometry, coal.Box) and hasattr(g1.geometry, "points"):
                pts = np.array([g1.geometry.point(i) for i in range(g1.geometry.num_points)])
                in_joint = (g1.placement.rotation @ pts.T).T + g1.placement.translation
                self._box_pairs[k] = (in_joint, g2.placement, np.array(g2.geometry.halfSide), g1.parentJoint)
        counts = [box_points + 1 if k in self._box_pairs else 1 for k in range(len(self.pairs))]
        self.n_rows = sum(counts)
        self._first_row = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)  # each pair's first row
        self.gdata = pin.GeometryData(self.geom)
        for req in self.gdata.distanceRequests:
            req.enable_signed_distance = True
            req.gjk_initial_guess = coal.GJKInitialGuess.CachedGuess  # warm start from the last tick
        self.enabled = np.ones(len(self.pairs), dtype=bool)
        self.d_i = np.array([p.d_i for p in self.pairs])
        self.d_s = np.array([p.d_s for p in self.pairs])
        self._configured_d_s = self.d_s.copy()
        self.xi = np.array([p.xi for p in self.pairs])
        self.xi_active = self.xi.copy()
        self._active = np.zeros(len(self.pairs), dtype=bool)
        self._distances = np.zeros(len(self.pairs))
        self._results: Any = {}  # this tick's coal results by pair (a dict, or the list of all pairs)
        self._readings: dict[int, PairReading] = {}
        self.robot_has_compiled_kinematics = robot.compiled_kinematics
        self._broad_phase_setup()
        self._warm = [False] * len(self.pairs)  # pairs whose exact distance was computed on the last update

    # ------------------------------------------------------------------------------ broad phase
    def _broad_phase_setup(self) -> None:
        """Bounding spheres of the robot hulls (centre in the joint frame, radius) and the boxes' frames, for a
        cheap lower bound of every pair's distance."""
        geoms = self.geom.geometryObjects
        names = [g.name for g in geoms]
        spheres: dict[str, tuple[int, np.ndarray, float]] = {}
        for g in geoms:
            if g.parentJoint != 0 and hasattr(g.geometry, "points"):
                pts = np.array([g.geometry.point(i) for i in range(g.geometry.num_points)])
                pts = (g.placement.rotation @ pts.T).T + g.placement.translation
                centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
                spheres[g.name] = (g.parentJoint, centre, float(np.linalg.norm(pts - centre, axis=1).max()))
        P = len(self.pairs)
        self._bp_joint1 = np.zeros(P, dtype=int)
        self._bp_c1 = np.zeros((P, 3))
        self._bp_r = np.zeros(P)  # radius of body1's sphere (+ body2's for hull pairs)
        self._bp_joint2 = np.full(P, -1)  # −1: body2 is a fixed box
        self._bp_c2 = np.zeros((P, 3))  # body2's centre (joint frame), or the box centre (world)
        self._bp_box_R = np.tile(np.eye(3), (P, 1, 1))
        self._bp_half = np.zeros((P, 3))
        self._bp_usable = np.zeros(P, dtype=bool)
        for k, spec in enumerate(self.pairs):
            if spec.body1 not in spheres:
                continue
            j1, c1, r1 = spheres[spec.body1]
            self._bp_joint1[k], self._bp_c1[k], self._bp_r[k] = j1, c1, r1
            g2 = geoms[names.index(spec.body2)]
            if spec.body2 in spheres:
                j2, c2, r2 = spheres[spec.body2]
                self._bp_joint2[k], self._bp_c2[k] = j2, c2
                self._bp_r[k] += r2
            elif g2.parentJoint == 0 and isinstance(g2.geometry, coal.Box):
                self._bp_c2[k] = g2.placement.translation
                self._bp_box_R[k] = g2.placement.rotation
                self._bp_half[k] = np.array(g2.geometry.halfSide)
            else:
                continue
            self._bp_usable[k] = True
        self._bp_joints = sorted({int(j) for j in self._bp_joint1[self._bp_usable]}
                                 | {int(j) for j in self._bp_joint2[self._bp_usable] if j >= 0})
        slot = {j: i for i, j in enumerate(self._bp_joints)}
        self._bp_slot1 = np.array([slot.get(int(j), 0) for j in self._bp_joint1], dtype=int)
        self._bp_slot2 = np.array([slot.get(int(j), 0) for j in self._bp_joint2], dtype=int)
        self._bp_box_RT = np.ascontiguousarray(np.transpose(self._bp_box_R, (0, 2, 1)))
        self._bp_hull_pairs = np.flatnonzero(self._bp_usable & (self._bp_joint2 >= 0))
        self._bp_box_pairs = np.flatnonzero(self._bp_usable & (self._bp_joint2 < 0))
        # worth its fixed cost in numpy only with many pairs; the compiled bound costs ~10 ns a pair
        self.broad_phase = P >= BROAD_PHASE_MIN_PAIRS or self.robot_has_compiled_kinematics
        self._bp_c1_flat = np.ascontiguousarray(self._bp_c1)
        self._bp_c2_flat = np.ascontiguousarray(self._bp_c2)
        self._bp_j1 = self._bp_joint1.astype(np.int32)
        self._bp_j2 = self._bp_joint2.astype(np.int32)
        self._bp_out = np.empty(P)
        self.broad_phase_skipped = 0  # pair evaluations skipped by the broad phase, over the run

    def lower_bounds(self, state: RobotState) -> np.ndarray:
        """A lower bound [m] of every pair's distance from bounding spheres (−inf where none is known)."""
        if state.kinematics is not None:
            out = np.empty(len(self.pairs))
            _native.pair_bounds(state.kinematics, self._bp_j1, self._bp_c1_flat, self._bp_j2, self._bp_c2_flat,
                                self._bp_r, self._bp_box_RT, self._bp_half, self._bp_usable, out)
            return out
        out = np.full(len(self.pairs), -np.inf)
        if not self._bp_joints:
            return out
        oMi = state.data.oMi
        M = np.array([oMi[j].homogeneous for j in self._bp_joints])  # (J, 4, 4)
        R, t = M[:, :3, :3], M[:, :3, 3]
        h, b = self._bp_hull_pairs, self._bp_box_pairs
        if h.size:
            s1, s2 = self._bp_slot1[h], self._bp_slot2[h]
            c1 = (R[s1] @ self._bp_c1[h][:, :, None])[:, :, 0] + t[s1]
            c2 = (R[s2] @ self._bp_c2[h][:, :, None])[:, :, 0] + t[s2]
            out[h] = np.linalg.norm(c1 - c2, axis=1) - self._bp_r[h]
        if b.size:
            s1 = self._bp_slot1[b]
            c1 = (R[s1] @ self._bp_c1[b][:, :, None])[:, :, 0] + t[s1]
            local = (self._bp_box_RT[b] @ (c1 - self._bp_c2[b])[:, :, None])[:, :, 0]
            half = self._bp_half[b]
            out[b] = np.linalg.norm(local - np.clip(local, -half, half), axis=1) - self._bp_r[b]
        return out

    def __len__(self) -> int:
        return self.n_rows

    def update(self, state: RobotState) -> None:
        """Compute the pairs' distances at the state's configuration (witness points on demand).

        Without the broad phase every pair's distance is exact. With it, a pair whose sphere bound is beyond
        its influence distance d_i (+ a margin) is not evaluated and gets its bound (> d_i); the others get an
        exact distance. (A collision query with d_i as security margin before the distance, tried as a cheaper
        screen, let G1's wrist into its torso in 1 of 4 table runs: not used.)
        """
        n_pairs = len(self.pairs)
        if not self.broad_phase:
            pin.updateGeometryPlacements(state.model, state.placement_data(), self.geom, self.gdata)
            pin.computeDistances(self.geom, self.gdata)
            self._results = results = self.gdata.distanceResults
            self._distances = np.fromiter(map(_min_distance, results), float, n_pairs)
            self._readings = {}
            return
        bounds = self.lower_bounds(state)
        active = bounds <= self.d_i + BROAD_PHASE_MARGIN  # far pairs: the bound is their distance this tick
        near = np.flatnonzero(active).tolist()
        self.broad_phase_skipped += n_pairs - len(near)
        self._distances = distances = bounds
        self._results = {}
        self._readings = {}
        if not near:
            self._warm = [False] * n_pairs
            return
        geom, gdata = self.geom, self.gdata
        pin.updateGeometryPlacements(state.model, state.placement_data(), geom, gdata)
        warm = self._warm
        self._warm = evaluated = [False] * n_pairs
        for k in near:
            if warm[k]:
                res = pin.computeDistance(geom, gdata, k)
            else:  # GJK's cached guess is only good from the previous tick: a stale one gave wrong witnesses
                req = gdata.distanceRequests[k]
                req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
                res = pin.computeDistance(geom, gdata, k)
                req.gjk_initial_guess = coal.GJKInitialGuess.CachedGuess
            evaluated[k] = True
            self._results[k] = res
            distances[k] = res.min_distance

    def reading(self, k: int) -> PairReading:
        """Distance, witness points and normal of pair k at the last update."""
        if k not in self._readings:
            res = self._results[k]
            n = np.array(res.normal, dtype=float)
            norm = np.linalg.norm(n)
            n = n / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
            self._readings[k] = PairReading(float(res.min_distance), res.getNearestPoint1().copy(),
                                            res.getNearestPoint2().copy(), n)
        return self._readings[k]

    def distances(self) -> np.ndarray:
        """Current distance of every pair [m] (negative when penetrating)."""
        return self._distances.copy()

    def set_enabled(self, body1: str, body2: str, enabled: bool) -> int:
        """Switch the pairs between two bodies on or off (e.g. a hand and the table it is put on).

        Returns:
            how many pairs matched.
        """
        hits = 0
        for k, spec in enumerate(self.pairs):
            if {spec.body1, spec.body2} == {body1, body2}:
                self.enabled[k] = enabled
                hits += 1
        return hits

    def _projected(self, state: RobotState, jid: int, p: np.ndarray,
                   n: np.ndarray) -> tuple[np.ndarray | None, float, float]:
        """(nᵀJ (nv,), nᵀ velocity, nᵀ drift) of a world point p fixed on joint ``jid``'s body.

        With r = p − o (o the joint origin): ṗ = v_o + ω × r, so nᵀJ = nᵀJ_v − (n × r)ᵀJ_ω, and the drift is
        a_o + α × r + ω × (ω × r). The fixed world (jid 0) gives (None, 0, 0).
        """
        if jid == 0:
            return None, 0.0, 0.0
        if state.kinematics is not None:
            row, velocity, drift = state.kinematics.projected_row(jid, p, n)
            return row, velocity, drift
        r = p - state.data.oMi[jid].translation
        nr = cross(n, r)
        v_o, w, a_o, alpha = state.joint_motion(jid)
        row = np.concatenate([n, -nr]) @ state.joint_jacobian(jid)
        velocity = float(n @ v_o - nr @ w)
        drift = float(n @ a_o - nr @ alpha + n @ cross(w, cross(w, r)))
        return row, velocity, drift

    def vertex_distances(self, state: RobotState, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(world vertices, box-frame vertices, signed distances [m]) of box pair k's hull vertices."""
        verts, box_pose, half, jid = self._box_pairs[k]
        oMi = state.data.oMi[jid]
        world = (oMi.rotation @ verts.T).T + oMi.translation
        local = (world - box_pose.translation) @ box_pose.rotation
        gap = local - np.clip(local, -half, half)
        dist = np.linalg.norm(gap, axis=1)
        inside = dist < 1e-12
        if inside.any():  # penetrating vertices: depth to the nearest face, negative
            dist[inside] = -(half - np.abs(local[inside])).min(axis=1)
        return world, local, dist

    def _box_vertex_readings(self, state: RobotState, k: int) -> list[PairReading]:
        """The ``box_points`` hull vertices nearest the box of pair k, as (vertex, box point) readings."""
        _, box_pose, half, _ = self._box_pairs[k]
        world, local, dist = self.vertex_distances(state, k)
        clamped = np.clip(local, -half, half)
        gap = local - clamped
        order = _spread_selection(world, dist, self.box_points)
        out = []
        for i in order:
            if dist[i] > 0:
                n_local = -gap[i] / dist[i]  # from the vertex toward the box
                point2 = clamped[i]
            else:
                axis = int(np.argmin(half - np.abs(local[i])))
                n_local = np.zeros(3)
                n_local[axis] = np.sign(local[i, axis]) or 1.0
                point2 = local[i].copy()
                point2[axis] = n_local[axis] * half[axis]
            out.append(PairReading(float(dist[i]), world[i], box_pose.rotation @ point2 + box_pose.translation,
                                   box_pose.rotation @ n_local, int(i)))
        return out

    def set_touching(self, body1: str, body2: str, touching: bool) -> int:
        """Let two bodies touch but not go through each other (security distance ``TOUCH_SECURITY``, the
        influence distance as configured), or give the pairs their configured security distance back.

        Returns:
            how many pairs matched.
        """
        hits = 0
        for k, spec in enumerate(self.pairs):
            if {spec.body1, spec.body2} == {body1, body2}:
                self.d_s[k] = TOUCH_SECURITY if touching else self._configured_d_s[k]
                hits += 1
        return hits

    def rows(self, state: RobotState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Rows of constraint (8): ``Jd q̈ ≥ lower`` (lower = −inf for points beyond d_i).

        Returns:
            (Jd (n_rows, nv), lower (n_rows,)), one row per pair, 1 + ``box_points`` rows per box pair.
        """
        near = self.enabled & (self._distances < self.d_i)
        if not near.any():  # no damper row this tick
            if self._active.any():
                self._active[:] = False
                self.xi_active[:] = self.xi
            return np.zeros((self.n_rows, state.model.nv)), np.full(self.n_rows, -np.inf)
        Jd = np.zeros((self.n_rows, state.model.nv))
        lower = np.full(self.n_rows, -np.inf)
        self._active &= near  # pairs beyond d_i (or disabled) go back to the configured ξ
        self.xi_active[~near] = self.xi[~near]
        # every witness point pair within d_i: (pair, row, joint 1, point 1, joint 2, point 2, normal, ratio)
        points: list[tuple[int, int, int, np.ndarray, int, np.ndarray, np.ndarray, float]] = []
        for k in np.flatnonzero(near).tolist():
            j1, j2 = self._joints[k]
            witness = self.reading(k)
            candidates: list[PairReading | None] = [witness]
            if k in self._box_pairs:  # vertex rows, less those that repeat the witness row
                candidates += [None if np.linalg.norm(c.point1 - witness.point1) < 1e-3 else c
                               for c in self._box_vertex_readings(state, k)]
            for r, cand in enumerate(candidates):
                if cand is None or cand.distance >= self.d_i[k]:
                    continue
                ratio = (cand.distance - self.d_s[k]) / (self.d_i[k] - self.d_s[k])
                points.append((k, self._first_row[k] + r, j1, cand.point1, j2, cand.point2, cand.normal, ratio))
        if not points:
            return Jd, lower
        J, d_dot, drift = self._point_rows(state, points)
        ratio = np.array([p[7] for p in points])
        pair = np.array([p[0] for p in points])
        for k in np.unique(pair).tolist():
            if not self._active[k]:  # just activated: automatic damping from the approach speed
                self._active[k] = True
                mine = (pair == k) & (ratio > 1e-6) & (d_dot < 0)
                needed = 1.05 * -d_dot[mine] / ratio[mine]
                self.xi_active[k] = max(self.xi[k], float(needed.max(initial=-np.inf)))
        rows = np.array([p[1] for p in points])
        Jd[rows] = J
        lower[rows] = (-self.xi_active[pair] * ratio - d_dot) / dt - drift
        return Jd, lower

    def _point_rows(self, state: RobotState, points: list[tuple[int, int, int, np.ndarray, int, np.ndarray, np.ndarray,
                                                                float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """nᵀ(J₂ − J₁), the normal velocity and the normal drift of each witness point pair."""
        if state.kinematics is not None:
            joints1 = np.array([p[2] for p in points], dtype=np.int32)
            joints2 = np.array([p[4] for p in points], dtype=np.int32)
            return state.kinematics.damper_rows(joints1, np.array([p[3] for p in points]), joints2,
                                                np.array([p[5] for p in points]), np.array([p[6] for p in points]))
        J = np.zeros((len(points), state.model.nv))
        d_dot, drift = np.zeros(len(points)), np.zeros(len(points))
        for i, (_, _, j1, p1, j2, p2, n, _) in enumerate(points):
            J1, v1, a1 = self._projected(state, j1, p1, n)
            J2, v2, a2 = self._projected(state, j2, p2, n)
            J[i] = (0.0 if J2 is None else J2) - (0.0 if J1 is None else J1)
            d_dot[i], drift[i] = v2 - v1, a2 - a1
        return J, d_dot, drift


def _spread_selection(points: np.ndarray, dist: np.ndarray, k: int, face: float = 0.005) -> np.ndarray:
    """Indices of k points: the nearest, then the ones spread farthest apart among those within ``face``
    [m] of the nearest (the corners of a face lying flat on the box), then the next nearest."""
    order = np.argsort(dist)
    near = order[dist[order] <= dist[order[0]] + face]
    chosen = [int(near[0])]
    if near.size > 1:
        gap = np.linalg.norm(points[near] - points[near[0]], axis=1)
        while len(chosen) < min(k, near.size):
            i = int(np.argmax(gap))
            if gap[i] <= 1e-9:
                break
            chosen.append(int(near[i]))
            gap = np.minimum(gap, np.linalg.norm(points[near] - points[near[i]], axis=1))
    for i in order:
        if len(chosen) >= k:
            break
        if int(i) not in chosen:
            chosen.append(int(i))
    return np.array(chosen[:k])


def box(name: str, size: tuple[float, float, float], xyz: tuple[float, float, float],
        rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> EnvironmentBody:
    """An environment box: full side lengths [m], centre position [m] and roll-pitch-yaw [rad]."""
    R = pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float))
    return EnvironmentBody(name, coal.Box(*size), pin.SE3(R, np.asarray(xyz, dtype=float)))

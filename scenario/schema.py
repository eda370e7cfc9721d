"""Scenario files: the pydantic schema of everything a run needs, declared without code.

A scenario names the robot module, the backend, the environment (floor, boxes, named contact
surfaces), the motion source, the links of interest (robot link ↔ human segment, contact at the start,
contact surface), gains per phase, the contact events η = (link, surface, t, enter/leave), the
stabilisation criteria, collision pairs, failure thresholds and outputs.
"""

from __future__ import annotations

from typing import Annotated, Literal, TypeAlias

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from mcret.robots.module import CollisionPairSpec

Vec3 = tuple[float, float, float]
Face = Literal["+x", "-x", "+y", "-y", "+z", "-z"]


class Strict(BaseModel):
    """Every scenario block forbids unknown keys: a typo is an error, never a silent default."""

    model_config = ConfigDict(extra="forbid")


class Pose(Strict):
    """A pose: position [m] and roll-pitch-yaw [rad]."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


class BoxSurface(Strict):
    """A named contact surface on one face of a box."""

    name: str
    face: Face = "+z"


class PlaneBody(Strict):
    """An infinite horizontal floor at ``height`` [m], with one named surface (its top)."""

    type: Literal["plane"]
    height: float = 0.0
    friction: float = Field(0.8, gt=0)
    surface: str = "ground"


class BoxBody(Strict):
    """A fixed box: full side lengths [m], the pose of its centre, friction, and named face surfaces."""

    type: Literal["box"]
    size: Annotated[Vec3, Field(description="full side lengths along x, y, z [m]")]
    pose: Pose = Pose()
    friction: float = Field(0.7, gt=0)
    surfaces: list[BoxSurface] = Field(default_factory=list)

    @field_validator("size")
    @classmethod
    def _positive(cls, v: Vec3) -> Vec3:
        if min(v) <= 0:
            raise ValueError("every side length must be > 0")
        return v


Body = Annotated[PlaneBody | BoxBody, Field(discriminator="type")]


class KinematicBackend(Strict):
    """Integrates the QP's q̈ (no simulator): fast and deterministic."""

    type: Literal["kinematic"]


class PybulletBackend(Strict):
    """PyBullet dynamics simulation.

    Attributes:
        physics_dt: physics step [s]; the control period must be a whole number of steps.
        control: ``torque`` (the QP's u, plus a PD on the integrated QP state) or ``position``
            (PyBullet's joint servos on the integrated QP state).
        kp, kd: gains [N·m/rad, N·m·s/rad] of the PD added in torque mode (0 for pure feed-forward).
        gui: open the PyBullet GUI.
    """

    type: Literal["pybullet"]
    physics_dt: float = Field(0.001, gt=0)
    control: Literal["torque", "position"] = "torque"
    kp: float = Field(0.0, ge=0)
    kd: float = Field(0.0, ge=0)
    gui: bool = False


class McUdpBackendSpec(Strict):
    """A position-controlled robot behind an mc_udp server (mc_rtc's UDP bridge), through the safety layer.

    Attributes:
        host, port: the server.
        robot: the robot's name in the server's messages (default: the robot module's name).
        timeout: wait for the answer to Hello [s].
        watchdog: control periods without sensors after which commanding stops and the run fails.
        soft_start: blend from the measured encoders to the controller's commands [s].
        velocities: also send encoder velocities.
    """

    type: Literal["mcudp"]
    host: str = "127.0.0.1"
    port: int = Field(4444, gt=0, lt=65536)
    robot: str | None = None
    timeout: float = Field(2.0, gt=0)
    watchdog: int = Field(20, ge=1)
    soft_start: float = Field(2.0, ge=0)
    velocities: bool = True


class PluginBackend(Strict):
    """A third-party backend found through the ``mcret.backends`` entry-point group."""

    type: Literal["plugin"]
    name: str
    options: dict[str, object] = Field(default_factory=dict)


BackendSpec = Annotated[KinematicBackend | PybulletBackend | McUdpBackendSpec | PluginBackend,
                        Field(discriminator="type")]


class Keyframe(Strict):
    """A link waypoint: time [s] and world position [m] of the link's contact-surface centre."""

    t: float = Field(ge=0)
    xyz: Vec3


class KeyframeMotion(Strict):
    """A motion given as waypoints per link, joined by minimum-jerk segments (rest at every waypoint)."""

    type: Literal["keyframes"]
    links: dict[str, list[Keyframe]]
    end: float | None = Field(None, gt=0, description="end of motion [s]; default: the last waypoint")

    # waypoint order is checked at load (scenario.loader), where each waypoint's line is known


class FilterSpec(Strict):
    """Savitzky–Golay smoothing of the mapped trajectories, which also gives the reference velocity and
    acceleration (the feed-forward of eq. 9)."""

    window: float = Field(0.25, gt=0, description="window length [s]")
    order: int = Field(3, ge=1, le=6, description="polynomial order")


class DetectionSpec(Strict):
    """Thresholds of the contact-event extraction (``events: auto`` and ``mcret events``)."""

    enter_distance: float = Field(0.02, gt=0, description="a contact starts below this distance [m]")
    leave_distance: float = Field(0.03, gt=0, description="... and ends above this one [m] (hysteresis)")
    max_speed: float = Field(0.3, gt=0, description="a contact starts only slower than this [m/s]")
    min_dwell: float = Field(0.2, ge=0, description="shorter contacts and gaps are ignored [s]")

    @model_validator(mode="after")
    def _hysteresis(self) -> DetectionSpec:
        if self.leave_distance < self.enter_distance:
            raise ValueError("leave_distance must be at least enter_distance (hysteresis)")
        return self


class FileMotion(Strict):
    """A recorded human motion (Xsens MVNX or BVH), mapped onto the robot.

    Attributes:
        file: the motion file, relative to the scenario file.
        units: BVH length unit (default cm, as Xsens exports it), or metres per file unit (CMU's cgspeed
            conversion: 0.056444); MVNX is always metres.
        up: BVH up axis (default y).
        skip_first: drop a BVH reference pose in frame 0.
        scale: human → robot length scale, or ``auto`` (see ``scaling``).
        scaling: with ``scale: auto``: ``chains`` (an arm by the ratio of arm lengths, hanging from the
            robot's shoulder; legs by leg lengths; the torso's motion by the ratio of pelvis heights; the
            heading from the hip line; arm targets kept out of the robot's own body: docs/skeletons.md) or
            ``global`` (one scale, the ratio of pelvis heights above the floor, for everything).
        pelvis: the human root segment the targets are relative to (default: found by name, e.g. ``Pelvis``
            in MVN, ``Hips`` in BVH).
        relative_to: ``initial_pelvis`` (the pelvis pose of the first frame) or ``pelvis`` (the current one).
        floor: height of the floor in the recording frame [m].
        filter: Savitzky–Golay smoothing / differentiation.
        detection: contact-event extraction thresholds.
        recording: the environment where the person was recorded (recording frame), surfaces named as
            in the robot's ``environment``.
    """

    type: Literal["file"]
    file: str
    units: Literal["m", "cm", "mm", "in"] | Annotated[float, Field(gt=0)] | None = None
    up: Literal["y", "z"] | None = None
    skip_first: bool = False
    scale: Literal["auto"] | Annotated[float, Field(gt=0)] = "auto"
    scaling: Literal["chains", "global"] = "chains"
    pelvis: str | None = None
    relative_to: Literal["initial_pelvis", "pelvis"] = "initial_pelvis"
    floor: float = 0.0
    filter: FilterSpec = FilterSpec()
    detection: DetectionSpec = DetectionSpec()
    recording: dict[str, Body] = Field(default_factory=dict)


class StreamMotion(Strict):
    """Live motion from the Xsens MVN network streamer (UDP, message type 02); runs paced in real time
    until interrupted or ``--duration``.

    Attributes:
        url: where to listen, ``udp://HOST:PORT`` (MVN's default port 9763).
        character: the streamed character to follow.
        scale, pelvis, floor: as for a motion file (the first sample received is the reference pose).
        silence: no sample for this long [s] → the targets freeze and the robot holds.
        resume: when samples come back, blend to them over this time [s].
        velocity_window: span of the causal velocity estimate [s].
        wait: how long to wait for the first sample at start [s].
        recording: the environment where the person is (recording frame), for ``events: online``.
        detection: the contact thresholds of ``events: online`` (those of the offline extractor).
        online_delay: how long a contact change must persist before it is acted on [s].
    """

    type: Literal["stream"]
    url: str = "udp://0.0.0.0:9763"
    character: int = Field(0, ge=0, le=255)
    scale: Literal["auto"] | Annotated[float, Field(gt=0)] = "auto"
    pelvis: str = "Pelvis"
    floor: float = 0.0
    silence: float = Field(0.2, gt=0)
    resume: float = Field(0.5, ge=0)
    velocity_window: float = Field(0.1, gt=0)
    wait: float = Field(10.0, gt=0)
    recording: dict[str, Body] = Field(default_factory=dict)
    detection: DetectionSpec = DetectionSpec()
    online_delay: float = Field(0.1, gt=0, description="events: online — confirmation delay [s]")


MotionSpec = Annotated[KeyframeMotion | FileMotion | StreamMotion, Field(discriminator="type")]


class LinkSpec(Strict):
    """A link of interest: robot link ↔ human segment, in contact at the start (E1) or not (E2).

    Attributes:
        robot_link: the robot module's link of interest (default: this entry's name).
        human: the human segment that drives it (MVN/BVH name), or the keyframe track name.
        human_point: the segment's contact point, a named MVNX point (e.g. ``pRightHandPalm``).
        human_offset: ... or an offset in the segment frame [m] (default: the segment origin).
        contact: environment surface the link is on at the start (E1), or none (E2).
        track: track the human while free (default true).
    """

    robot_link: str | None = None
    human: str | None = None
    human_point: str | None = None
    human_offset: Vec3 | None = None
    contact: str | None = None
    track: bool = True


class Gain(Strict):
    """Stiffness K [1/s²] (damping 2√K unless given [1/s]) and weight of a task; for link position tasks the
    error fed back is clipped to ``max_error`` [m] (a reference out of reach asks for a bounded acceleration)."""

    stiffness: float = Field(gt=0)
    damping: float | None = Field(None, ge=0)
    weight: float = Field(gt=0)
    max_error: float | None = Field(None, gt=0, description="link position tasks: clip the error to this [m]")


class StabilizeGain(Gain):
    """Gains of the stabilisation phase: the link's position task and its normal task."""

    normal_weight: float = Field(5000.0, gt=0)
    normal_stiffness: float | None = Field(None, gt=0)


class Gains(Strict):
    """Gains per phase (paper: K = 5 in Init, 40 in Track)."""

    init: Gain = Gain(stiffness=5.0, weight=100.0)
    track: Gain = Gain(stiffness=40.0, weight=1000.0, max_error=0.1)
    stabilize: StabilizeGain = StabilizeGain(stiffness=20.0, weight=1000.0)
    com: Gain = Gain(stiffness=10.0, weight=10000.0)
    posture: Gain = Gain(stiffness=1.0, weight=1.0)
    init_posture: Gain = Gain(stiffness=5.0, weight=1.0)
    base_orientation: Gain | None = Gain(stiffness=10.0, weight=100.0)
    com_height: float = Field(0.1, ge=0, description="weight of the CoM height (the standing height when put "
                              "down) relative to the CoM ground projection; 0: ground projection only")

    @property
    def normal(self) -> Gain:
        """The contact-normal tasks' gain: the stabilisation gain's normal stiffness (or its stiffness) and
        normal weight."""
        st = self.stabilize
        return Gain(stiffness=st.normal_stiffness or st.stiffness, weight=st.normal_weight)


class WholeBody(Strict):
    """Whole-body tracking: the robot's torso and head orientations and its upper-arm and forearm directions
    follow the person's (``docs/whole_body.md``), each group with its gain; ``null`` leaves a group out.

    The robot module's skeleton names the robot links (``chest``, ``head``, the shoulder, elbow and wrist
    frames). A group left at its default is skipped on a robot whose skeleton lacks its links (G1's head is
    rigidly part of its torso); a group given explicitly needs them. A hand that is being put on a surface or
    is in contact gives its arm's direction tasks up: the contact and its placement keep their priority.
    """

    torso: Gain | None = Gain(stiffness=40.0, weight=50.0)
    head: Gain | None = Gain(stiffness=40.0, weight=10.0)
    upper_arms: Gain | None = Gain(stiffness=40.0, weight=20.0)
    forearms: Gain | None = Gain(stiffness=40.0, weight=10.0)

    @staticmethod
    def group_of(segment: str) -> str:
        """The field holding the gain of one segment of :data:`mcret.motion.segments.SEGMENTS`."""
        if segment in ("torso", "head"):
            return segment
        return "upper_arms" if segment.endswith("upper_arm") else "forearms"

    def explicit(self, segment: str) -> bool:
        """Whether the scenario set the gain of this segment's group itself (not left at its default)."""
        return self.group_of(segment) in self.model_fields_set

    def gain_of(self, segment: str) -> Gain | None:
        """The gain of one segment of :data:`mcret.motion.segments.SEGMENTS`."""
        gain: Gain | None = getattr(self, self.group_of(segment))
        return gain


class StateEntry(BaseModel):
    """A state of the scenario's machine: its type (``base``) and that type's parameters (checked against the
    type's own model when the scenario is loaded; the reference lists each type's)."""

    model_config = ConfigDict(extra="allow")

    base: str = Field(description="the state type: Init, Track, Stabilize, Release, Done, Failed, Hold, Posture "
                      "or an installed plugin's (entry-point group mcret.states)")


class Event(Strict):
    """A contact change η = (link, surface, t, type)."""

    link: str
    surface: str
    t: float = Field(ge=0)
    type: Literal["enter", "leave"]


class Completion(Strict):
    """"Contact positioned": surface-centre distance [m] and normal angle [deg] below thresholds, and the
    surface touching (its centre at most ``touch`` [m] above the environment surface).

    ``timeout`` [s]: the run fails if the contact is not positioned this long after t_j. While descending,
    the link aims ``press`` [m] below the surface so that it reaches it with a small speed instead of
    creeping towards it.
    """

    distance: float = Field(0.005, gt=0)
    angle_deg: float = Field(3.0, gt=0)
    timeout: float = Field(3.0, gt=0)
    touch: float = Field(0.002, gt=0, description="the link counts as touching this close to the surface [m]")
    press: float = Field(0.01, ge=0, description="the descent aims this far below the surface [m]")


class StabilizeSpec(Strict):
    """Stabilisation before contact: starts t_ε [s] before t_j."""

    t_epsilon: float = Field(1.0, gt=0)
    prealign: float = Field(1.0, ge=0, description=(
        "[s] before the stabilisation starts (t_j − t_ε − prealign), the link of the next enter event begins "
        "to turn its contact surface towards the environment surface while it still tracks the human; 0: off"))
    completion: Completion = Completion()
    handoff: float = Field(0.1, ge=0, description="force hand-off time when a contact is made (its forces ramp "
                           "in from zero) or released (they ramp out to zero) [s]")


class ReleaseSpec(Strict):
    """Before a contact is released, the CoM moves over the support that remains (time pauses at t_j).

    Attributes:
        com_margin: the CoM ground projection must be this far inside the remaining support polygon [m].
        com_speed: ... and move slower than this [m/s].
        timeout: the run fails if the CoM is not there this long after t_j [s].
    """

    com_margin: float = Field(0.05, ge=0, description="CoM distance inside the remaining support [m]")
    com_speed: float = Field(0.05, gt=0, description="CoM ground speed below which it counts as settled [m/s]")
    timeout: float = Field(3.0, gt=0, description="the run fails if the CoM is not there in time [s]")


class InitSpec(Strict):
    """Kinematic initialisation on the lifter.

    The links go as close to their first reference as the constraints allow. The robot is put down as soon
    as every link is within ``tolerance``, or when the posture has stopped converging (over ``stall_window``
    no link error improved by more than ``stall_progress`` and the joints are still): a reference the robot
    cannot reach (hands against its thighs, beyond its reach) is reported as the link's residual, never a
    failure. Init fails only when the robot cannot be put down standing.

    Attributes:
        start: ``zero`` (all joints 0) or ``half_sitting``.
        lift: height [m] of the soles above the floor while on the lifter.
        tolerance: link position error [m] below which the robot is put down at once.
        stall_window: time [s] over which convergence is judged.
        stall_progress: the least improvement [m] of any link error over ``stall_window`` that
            still counts as converging.
        timeout: the robot is put down after this long on the lifter whatever the errors [s].
        settle: time [s] of dynamic standing after the robot is put down, before tracking starts; the links
            hold where Init brought them.
        blend: time [s] over which each link's reference blends from where Init left the link into the
            human reference (minimum jerk), so that no link jumps when tracking starts.
    """

    start: Literal["zero", "half_sitting"] = "zero"
    lift: float = Field(0.05, ge=0)
    tolerance: float = Field(0.01, gt=0)
    stall_window: float = Field(0.5, gt=0)
    stall_progress: float = Field(0.001, ge=0)
    timeout: float = Field(15.0, gt=0)
    settle: float = Field(1.0, ge=0)
    blend: float = Field(1.0, ge=0)


CollisionSpec: TypeAlias = CollisionPairSpec  # the robot module's pair model: body1, body2, d_i, d_s, xi


class FailureSpec(Strict):
    """When a run has failed: a fall (base below a height or tilted), or an unwanted collision."""

    base_height_min: float = Field(0.5, description="[m]")
    tilt_max_deg: float = Field(30.0, gt=0)
    unwanted_contact: bool = Field(True, description="fail on robot-environment contact outside contacts")


class OutputSpec(Strict):
    """Where a run writes its folder (relative paths are relative to the working directory)."""

    dir: str = "runs"


class Scenario(Strict):
    """A retargeting scenario.

    Attributes:
        name: run name (default: the file name).
        robot: a shipped robot module name (``jvrc1``) or the path of a robot-module YAML file.
        backend: where the controller runs: ``kinematic``, ``pybullet`` or a ``plugin``.
        environment: bodies by name: floors (``plane``) and boxes, each with named contact surfaces.
        motion: the motion source (keyframes of link targets in the robot's world).
        links: the links of interest by name: robot link, human segment / track, initial contact.
        gain_profiles: reusable gain blocks, referenced by name from ``gains``.
        gains: gains per phase, or the name of a profile in ``gain_profiles``.
        whole_body: follow the person's torso, head and arm segments as well (a recorded motion only).
        states: the machine's extra or replaced states (type and parameters).
        transitions: the machine's extra or replacing ``[from, output, to(, action)]`` rows.
        events: contact changes η = (link, surface, t, enter/leave), in time order, ``auto`` or ``online``.
        stabilize: contact stabilisation: t_ε, the "contact positioned" criterion, force hand-off.
        release: before a contact is removed, the CoM moves over the support that remains.
        init: kinematic initialisation on the lifter.
        collisions: robot–environment (or extra robot–robot) pairs for the collision damper (8), or ``auto``.
        self_collisions: ``robot`` (the robot module's list), ``none``, or an explicit list.
        failure: when the run counts as failed (fall, unwanted contact).
        output: where run folders go.
        solver: ``proxsuite`` (native dense API) or a qpsolvers solver name.
        formulation: how the dynamic QP is posed (see :mod:`mcret.tasks.stack`).
        mu: friction coefficient of the contact model (the friction cones of constraint 4).
    """

    name: str | None = None
    robot: str = "jvrc1"
    torque_limits: dict[str, float] = Field(default_factory=dict, description="overrides [N·m]")
    backend: BackendSpec = PybulletBackend(type="pybullet")
    dt: float = Field(0.005, gt=0, description="control period [s]")
    duration: float | None = Field(None, gt=0, description="stop after this much tracking time [s]")
    environment: dict[str, Body] = Field(default_factory=dict)
    motion: MotionSpec
    links: dict[str, LinkSpec]
    gain_profiles: dict[str, Gains] = Field(default_factory=dict)
    gains: Gains | str = Gains()
    whole_body: bool | WholeBody = Field(False, description=(
        "follow the person's torso, head and arm segments too (a recorded motion only): true for the default "
        "gains, or a block of gains per group"))
    states: dict[str, StateEntry] = Field(default_factory=dict, description=(
        "extra or replaced states of the machine by name (default: Algorithm 1's Init, Track, Stabilize, "
        "Release, Done, Failed)"))
    transitions: list[list[str]] = Field(default_factory=list, description=(
        "[from, output, to] or [from, output, to, action] rows; a row replaces the default row with the same "
        "[from, output]"))
    events: list[Event] | Literal["auto", "online"] = Field(
        default_factory=list, description="the contact changes; auto: extracted from the motion file; online: "
        "detected while a live stream comes in")
    stabilize: StabilizeSpec = StabilizeSpec()
    release: ReleaseSpec = ReleaseSpec()
    init: InitSpec = InitSpec()
    collisions: list[CollisionSpec] | Literal["auto"] = Field(
        "auto", description="robot–environment pairs of the collision damper (8); auto: every robot collision body "
        "against every environment box, with the robot module's environment_collisions damper (pairs far outside "
        "their influence distance cost almost nothing: a bounding-sphere test skips them)")
    self_collisions: Literal["robot", "none"] | list[CollisionSpec] = "robot"
    failure: FailureSpec = FailureSpec()
    output: OutputSpec = OutputSpec()
    solver: str = "proxsuite"
    formulation: Literal["reduced", "nullspace", "full"] = Field(
        "reduced", description="dynamic QP variables: reduced (q̈, f), nullspace (contact constraints "
        "eliminated) or full (q̈, u, f): the same optimum at a different cost; reduced is the fastest in closed "
        "loop (nullspace's basis changes every tick and defeats the solver's warm start)")
    mu: float = Field(0.7, gt=0, description="friction coefficient of the contact model")
    contact_gain: float = Field(50.0, gt=0, description="γ [1/s] of the stabilised contact constraint "
                                "J q̈ + J̇q̇ = −γ J q̇: a measured contact velocity decays with time constant 1/γ")

    def resolved_whole_body(self) -> WholeBody | None:
        """The whole-body settings, or None when off."""
        if isinstance(self.whole_body, WholeBody):
            return self.whole_body
        return WholeBody() if self.whole_body else None

    def resolved_gains(self) -> Gains:
        """The gains, with a profile name resolved (checked at load)."""
        if isinstance(self.gains, str):
            return self.gain_profiles[self.gains]
        return self.gains

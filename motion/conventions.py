"""Skeleton conventions: which segment of a human skeleton plays which anatomical role.

Exporters name the same joints differently (see ``docs/skeletons.md``): Xsens MVN (MVNX and the MVN
stream) names segments after the body part they carry (``RightUpperArm`` starts at the shoulder joint),
Xsens' BVH export names them after the joint they start at (``RightShoulder``, ``RightElbow``), and the CMU
cgspeed BVH conversion uses yet other names (``RightArm`` starts at the shoulder, its ``RightShoulder`` is
the clavicle). Each role lists its candidate names in order of preference; the first one the skeleton has
wins, so ``RightShoulder`` is only taken for the shoulder joint when the skeleton has no ``RightArm``.
"""

from __future__ import annotations

ROLES: dict[str, tuple[str, ...]] = {
    "pelvis": ("Pelvis", "Hips", "hip", "Hip", "Root", "root"),
    "right_shoulder": ("RightUpperArm", "RightArm", "RightShoulder", "rShldr", "RShoulder"),
    "right_elbow": ("RightForeArm", "RightElbow", "rForeArm", "RElbow"),
    "right_wrist": ("RightHand", "RightWrist", "rHand", "RWrist"),
    "left_shoulder": ("LeftUpperArm", "LeftArm", "LeftShoulder", "lShldr", "LShoulder"),
    "left_elbow": ("LeftForeArm", "LeftElbow", "lForeArm", "LElbow"),
    "left_wrist": ("LeftHand", "LeftWrist", "lHand", "LWrist"),
    "right_hip": ("RightUpperLeg", "RightUpLeg", "RightHip", "rThigh", "RHip"),
    "right_knee": ("RightLowerLeg", "RightLeg", "RightKnee", "rShin", "RKnee"),
    "right_ankle": ("RightFoot", "RightAnkle", "rFoot", "RAnkle"),
    "left_hip": ("LeftUpperLeg", "LeftUpLeg", "LeftHip", "lThigh", "LHip"),
    "left_knee": ("LeftLowerLeg", "LeftLeg", "LeftKnee", "lShin", "LKnee"),
    "left_ankle": ("LeftFoot", "LeftAnkle", "lFoot", "LAnkle"),
    "neck": ("Neck", "Neck1", "neck"),  # the segment that starts at the base of the neck
    "head": ("Head", "head"),
    "chest": ("T8", "Spine1", "Spine2", "Chest", "chest"),  # a robot module's torso link (whole-body tracking)
}

ARM = ("shoulder", "elbow", "wrist")
LEG = ("hip", "knee", "ankle")
_ARM_WORDS = ("hand", "wrist", "arm", "elbow", "finger", "thumb", "index", "palm", "shldr")
_LEG_WORDS = ("foot", "toe", "ankle", "leg", "knee", "shin", "thigh")


def find_role(segments: list[str], role: str) -> str | None:
    """The segment of a skeleton that plays ``role`` (a key of :data:`ROLES`), or None."""
    present = set(segments)
    return next((name for name in ROLES[role] if name in present), None)


def side_of(segment: str) -> str | None:
    """``right``/``left`` from a segment name's prefix (``Right…``, ``Left…``, ``r…``/``l…``, ``R…``/``L…``)."""
    for side, prefixes in (("right", ("Right", "right", "R_", "r")), ("left", ("Left", "left", "L_", "l"))):
        for p in prefixes:
            if segment.startswith(p) and len(segment) > len(p) and (len(p) > 1 or segment[len(p)].isupper()):
                return side
    if segment[:1] in "RL" and len(segment) > 1 and segment[1].isupper():
        return "right" if segment[0] == "R" else "left"
    return None


def limb_of(segment: str) -> tuple[str, str] | None:
    """(``arm``/``leg``, side) of a segment by its name, or None for the pelvis, spine and head."""
    side = side_of(segment)
    if side is None:
        return None
    low = segment.lower()
    if any(w in low for w in _LEG_WORDS) and not any(w in low for w in ("hand", "arm")):
        return "leg", side
    if any(w in low for w in _ARM_WORDS):
        return "arm", side
    if "shoulder" in low or "collar" in low or "clavicle" in low:
        return "arm", side
    if "hip" in low:
        return "leg", side
    return None

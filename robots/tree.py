"""The robot's kinematic tree handed to the compiled kinematics (:mod:`mcret._native`), when it has one.

The compiled kernel covers what humanoid models are made of: one free-flyer root and revolute joints
about any axis (Pinocchio's RX, RY, RZ and RevoluteUnaligned). A model with another joint type (prismatic,
spherical, continuous, composite) gets ``None`` and runs on Pinocchio's own algorithms alone.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mcret import _native

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def _axis(joint: pin.JointModel) -> tuple[float, float, float] | None:
    name = joint.shortname()
    if name in _AXES:
        return _AXES[name]
    if name == "JointModelRevoluteUnaligned":
        axis = np.asarray(joint.extract().axis, dtype=float)
        return tuple(axis / np.linalg.norm(axis))
    return None


def compiled_kinematics_covers(model: pin.Model) -> bool:
    """True when every joint of ``model`` is one the compiled kinematics covers."""
    return all((model.joints[i].shortname() == "JointModelFreeFlyer" and model.parents[i] == 0)
               or _axis(model.joints[i]) is not None for i in range(1, model.njoints))


def native_kinematics(model: pin.Model) -> _native.Kinematics | None:
    """The compiled kinematics of ``model``, or None when it has a joint the kernel does not cover."""
    nj = model.njoints
    kind = np.zeros(nj, dtype=np.int32)
    axis = np.zeros((nj, 3))
    for i in range(1, nj):
        joint = model.joints[i]
        if joint.shortname() == "JointModelFreeFlyer" and model.parents[i] == 0:
            kind[i] = 0
            continue
        a = _axis(joint)
        if a is None:
            return None
        kind[i] = 1
        axis[i] = a
    place = [model.jointPlacements[i] for i in range(nj)]
    frames = list(model.frames)
    return _native.Kinematics(
        nq=model.nq, nv=model.nv,
        parent=np.array(model.parents, dtype=np.int32), kind=kind,
        iq=np.array(model.idx_qs, dtype=np.int32), iv=np.array(model.idx_vs, dtype=np.int32),
        place_R=np.array([p.rotation for p in place]), place_p=np.array([p.translation for p in place]),
        axis=axis, mass=np.array([model.inertias[i].mass for i in range(nj)]),
        lever=np.array([model.inertias[i].lever for i in range(nj)]),
        inertia=np.array([model.inertias[i].inertia for i in range(nj)]),
        gravity=np.array(model.gravity.linear),
        frame_joint=np.array([f.parentJoint for f in frames], dtype=np.int32),
        frame_R=np.array([f.placement.rotation for f in frames]),
        frame_p=np.array([f.placement.translation for f in frames]))

"""Human motion: the common motion model, MVNX and BVH readers, keyframe references."""

from mcret.motion.bvh import read_bvh
from mcret.motion.keyframes import KeyframeReferences, KeyframeTrack
from mcret.motion.model import Motion
from mcret.motion.mvnx import read_mvnx

__all__ = ["KeyframeReferences", "KeyframeTrack", "Motion", "read_bvh", "read_mvnx"]

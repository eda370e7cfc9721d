"""What every source of link references offers the controller (keyframes, recordings, live streams)."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class References(Protocol):
    """Link references in the robot's world: ``sample(track, t) -> (position, velocity, acceleration)``.

    Attributes:
        end: the time of the last reference [s].
    """

    end: float

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference of a track at time t [m, m/s, m/s²]."""
        ...


class SegmentSource(Protocol):
    """Whole-body segment references: ``sample(segment, t) -> (value, rate)``, a rotation and its angular
    velocity [rad/s] or a unit direction and its derivative [1/s] (:mod:`mcret.motion.segments`)."""

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference of a segment at time t."""
        ...

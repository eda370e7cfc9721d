"""The robot-motion file of a batch item: the robot's trajectory as plain arrays (numpy ``.npz``).

Keys (T frames at ``fps``, from the first control tick after Init to the end of the run):

- ``fps`` () [Hz], ``time`` (T,) [s] from the first frame, ``robot`` () and ``source`` () names;
- ``joint_names`` (na,), ``joint_pos`` (T, na) [rad], ``joint_vel`` (T, na) [rad/s];
- ``root_pos`` (T, 3) [m] and ``root_quat`` (T, 4) (x, y, z, w) of the floating base in the world,
  ``root_lin_vel`` and ``root_ang_vel`` (T, 3) in the base frame (Pinocchio's free-flyer velocity);
- ``link_names`` (L,), ``contact`` (T, L) whether each link of interest is in contact.

Frames are interpolated linearly between control ticks (the root quaternion normalised); contact flags are
those of the last tick at or before the frame.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def write_robot_motion(log_path: Path, out: Path, fps: float, loaded: Any) -> tuple[int, float]:
    """Resample a run log into a robot-motion file; returns (frames, duration [s])."""
    with np.load(log_path) as log:
        state_names = [str(s) for s in log["state_names"]]
        states = log["state"]
        lifted = log["on_lifter"].astype(bool) if "on_lifter" in log else np.zeros(states.size, bool)
        init = state_names.index("Init") if "Init" in state_names else -1
        keep = (states != init) & ~lifted
        time = log["time"][keep]
        q, v = log["q"][keep], log["v"][keep]
        contact = log["in_contact"][keep].astype(bool)
        link_names = [str(n) for n in log["link_names"]]
    from mcret.app.runlog import write_npz
    from mcret.robots import load_robot

    robot = load_robot(loaded.scenario.robot)  # as the scenario loader resolved it
    frames = np.zeros(0) if time.size == 0 else np.arange(time[0], time[-1] + 1e-9, 1.0 / fps)
    T = frames.size
    qi = np.stack([np.interp(frames, time, q[:, j]) for j in range(q.shape[1])], axis=1) if T else q[:0]
    vi = np.stack([np.interp(frames, time, v[:, j]) for j in range(v.shape[1])], axis=1) if T else v[:0]
    if T:
        quat = qi[:, 3:7]
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        idx = np.clip(np.searchsorted(time, frames, side="right") - 1, 0, time.size - 1)
        flags = contact[idx]
    else:
        flags = contact[:0]
    write_npz(out, dict(
        fps=np.float64(fps), time=frames - (frames[0] if T else 0.0), robot=np.array(robot.name),
        source=np.array(str(loaded.scenario.motion.file) if loaded.scenario.motion is not None else ""),
        joint_names=np.array(robot.joint_names), joint_pos=qi[:, 7:], joint_vel=vi[:, 6:],
        root_pos=qi[:, :3], root_quat=qi[:, 3:7], root_lin_vel=vi[:, :3], root_ang_vel=vi[:, 3:6],
        link_names=np.array(link_names), contact=flags))
    return T, float(frames[-1] - frames[0]) if T > 1 else 0.0

"""Offline contact-event extraction: when does a human contact point touch / leave a surface?

For every (link, surface) pair, the distance d(t) of the link's human contact point to the surface (its
height above the surface plane while its projection lies on the surface, +∞ elsewhere) is computed in the
recording frame. A contact interval starts when the smoothed d drops below ``enter_distance`` while the
point moves slower than ``max_speed``, and ends when d rises above ``leave_distance`` (hysteresis);
intervals shorter than ``min_dwell``, and gaps shorter than it, are dropped / merged.

Each boundary is then timed precisely: a person's hand reaches a table moving, so the raw distance has
a kink where it meets the contact level (the median distance inside the interval). A hinge — flat on
the contact side, a line on the free side — fitted to the raw samples around the boundary puts the
event at the kink (see :func:`_boundary_time`); the fit uses every sample, so sensor noise averages out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcret.environment.scene import SceneSurface
from mcret.motion.mapping import SmoothingSpec, smooth


@dataclass(frozen=True)
class DetectionParams:
    """Thresholds of the extractor ([m], [m/s], [s])."""

    enter_distance: float = 0.02
    leave_distance: float = 0.03
    max_speed: float = 0.3
    min_dwell: float = 0.2
    edge_margin: float = 0.02  # how far past the surface's edges a point still counts as above it


@dataclass(frozen=True)
class ContactEvent:
    """η = (link, surface, t, type)."""

    link: str
    surface: str
    t: float
    type: str  # "enter" | "leave"

    def as_dict(self) -> dict[str, object]:
        """The scenario-file form."""
        return {"link": self.link, "surface": self.surface, "t": round(self.t, 3), "type": self.type}


def surface_distance(points: np.ndarray, surface: SceneSurface, margin: float) -> np.ndarray:
    """(T,) height of each point above the surface while above it (within ``margin`` of its edges), else inf."""
    height = (points - surface.center) @ surface.normal
    rel = points - surface.center
    inside = np.all(np.abs(rel @ surface.axes.T) <= surface.half_extents + margin, axis=1)
    return np.where(inside, height, np.inf)


def contact_intervals(distance: np.ndarray, speed: np.ndarray, rate: float,
                      params: DetectionParams) -> list[tuple[int, int]]:
    """[(first, last)] frame indices of contact, hysteresis and dwell applied."""
    intervals: list[list[int]] = []
    inside = False
    for k, (d, v) in enumerate(zip(distance, speed, strict=True)):
        if not inside and d < params.enter_distance and v < params.max_speed:
            inside = True
            intervals.append([k, k])
        elif inside and d > params.leave_distance:
            inside = False
        if inside:
            intervals[-1][1] = k
    dwell = params.min_dwell * rate
    merged: list[list[int]] = []
    for iv in intervals:
        if merged and iv[0] - merged[-1][1] - 1 < dwell:
            merged[-1][1] = iv[1]
        else:
            merged.append(iv)
    return [(a, b) for a, b in merged if b - a + 1 >= dwell]


def _boundary_time(times: np.ndarray, raw: np.ndarray, smoothed: np.ndarray, level: float, index: int,
                   direction: int, params: DetectionParams) -> float:
    """Time t_c the point reaches (direction −1) or leaves (+1) the contact ``level`` near frame ``index``.

    A hinge is fitted by least squares to the raw distances around the boundary: the contact level on
    the contact side of t_c, ``level + b·|t − t_c|`` (b > 0) on the free side; t_c is scanned on a 1 ms
    grid, b solved in closed form for each. (A parabola on the free side fits the deceleration better
    but doubles the scatter under sensor noise.) The free side is the run of frames next to the
    boundary where the smoothed distance lies below ``level + 2·leave_distance``; the contact side
    takes 0.3 s of the interval.
    """
    top = level + 2.0 * params.leave_distance
    steps = np.diff(times)
    step = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
    if step <= 0:
        return float(times[index])
    k = index
    while 0 <= k - direction < times.size and smoothed[k - direction] <= top:  # walk out along the free side
        k -= direction
        if abs(k - index) * step > 1.0:
            break
    free_end = k
    contact_end = int(np.clip(index + direction * round(0.3 / step), 0, times.size - 1))
    lo_i, hi_i = sorted((free_end, contact_end))
    t, y = times[lo_i:hi_i + 1], raw[lo_i:hi_i + 1] - level
    keep = np.isfinite(y)
    t, y = t[keep], y[keep]
    if t.size < 5:
        return float(times[index])
    grid = np.arange(t[0], t[-1], 0.001)
    tau = np.maximum(0.0, direction * (t[None, :] - grid[:, None]))  # > 0 on the free side of each t_c
    norm = np.einsum("ij,ij->i", tau, tau)
    slope = np.where(norm > 0, tau @ y / np.where(norm > 0, norm, 1.0), 0.0)
    sse = np.sum((slope[:, None] * tau - y[None, :]) ** 2, axis=1)
    sse[slope <= 0] = np.inf  # the point must come from (or go to) above the surface
    if not np.isfinite(sse).any():
        return float(times[index])
    return float(grid[int(np.argmin(sse))])


def extract_events(times: np.ndarray, rate: float, points: dict[str, np.ndarray],
                   surfaces: dict[str, SceneSurface], params: DetectionParams | None = None,
                   smoothing: SmoothingSpec | None = None) -> tuple[list[ContactEvent], dict[str, str]]:
    """Contact changes of every link against every surface.

    Args:
        times: frame times (T,) [s].
        rate: frame rate [Hz].
        points: link name → (T, 3) human contact point in the recording frame [m].
        surfaces: surface name → surface in the recording frame.
        params: thresholds.
        smoothing: Savitzky–Golay settings for the distance and speed used by the hysteresis.

    Returns:
        (events in time order, link → surface for links in contact at the first frame).
    """
    params = params or DetectionParams()
    smoothing = smoothing or SmoothingSpec()
    events: list[ContactEvent] = []
    initial: dict[str, str] = {}
    for link, raw_points in points.items():
        smoothed, velocity, _ = smooth(raw_points, rate, smoothing)
        speed = np.linalg.norm(velocity, axis=1)
        for name, surface in surfaces.items():
            raw = surface_distance(raw_points, surface, params.edge_margin)
            d = surface_distance(smoothed, surface, params.edge_margin)
            for first, last in contact_intervals(d, speed, rate, params):
                level = float(np.median(raw[first:last + 1][np.isfinite(raw[first:last + 1])]))
                if first == 0:
                    initial[link] = name
                else:
                    events.append(ContactEvent(link, name, _boundary_time(times, raw, d, level, first, -1, params),
                                               "enter"))
                if last < times.size - 1:
                    events.append(ContactEvent(link, name, _boundary_time(times, raw, d, level, last, +1, params),
                                               "leave"))
    events.sort(key=lambda e: (e.t, e.type == "enter"))
    return events, initial


def plot_timeline(path: str, times: np.ndarray, distances: dict[tuple[str, str], np.ndarray],
                  events: list[ContactEvent], params: DetectionParams) -> None:
    """PNG: each (link, surface) distance over time, the thresholds, and the extracted events."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4), dpi=110)
    for (link, surface), d in distances.items():
        shown = np.where(np.isfinite(d), d, np.nan)
        ax.plot(times, shown * 100, label=f"{link} ↔ {surface}")
    ax.axhline(params.enter_distance * 100, color="grey", lw=0.8, ls="--", label="enter / leave distance")
    ax.axhline(params.leave_distance * 100, color="grey", lw=0.8, ls="--")
    for e in events:
        ax.axvline(e.t, color="tab:green" if e.type == "enter" else "tab:red", lw=1.0)
        ax.text(e.t, ax.get_ylim()[1] * 0.95, f" {e.link} {e.type}", rotation=90, va="top", fontsize=7)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance to surface [cm]")
    ax.set_ylim(bottom=-2)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title("contact events (green: enter, red: leave)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)

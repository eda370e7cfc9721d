"""``mcret report RUN_DIR``: figures (PNG), one HTML page, and optionally a video of a run.

Everything is drawn from the run folder (``log.npz``, ``summary.json``, ``scenario.yaml``):

- ``hands.png`` — Fig. 4 of the paper: robot vs human-reference x, y, z of every tracked link over time,
  contact phases shaded, contact events marked;
- ``com_margin.png`` — the CoM ground projection's margin inside the support polygon, per tick;
- ``contact_forces.png`` — normal force of every contact, planned by the QP and measured in simulation;
- ``task_errors.png`` — tracking error of every link while it tracks;
- ``timing.png`` — histograms of the per-tick times (update, build, solve, backend, whole tick);
- ``report.html`` — the figures and the metrics table;
- ``--video OUT.mp4`` (H.264) or ``OUT.gif`` — the run replayed headless in PyBullet (TinyRenderer), ~30 fps, the human
  reference drawn as red spheres next to the robot's hands.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mcret.errors import InputError


def _load(run_dir: Path) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]:
    missing = [n for n in ("summary.json", "log.npz", "scenario.yaml") if not (run_dir / n).is_file()]
    if missing:
        raise InputError(f"{run_dir}: not a run folder (missing {', '.join(missing)})")
    summary = json.loads((run_dir / "summary.json").read_text())
    with np.load(run_dir / "log.npz") as data:
        log = {k: data[k] for k in data.files}
    scenario = yaml.safe_load((run_dir / "scenario.yaml").read_text())
    if "time" not in log or log["time"].size == 0:
        raise InputError(f"{run_dir}: the run log is empty (the run stopped before its first tick)")
    return summary, log, scenario


def _events(ax: Any, summary: dict[str, Any], link: str | None = None) -> None:
    """Event lines (green: contact made, red: broken); only ``link``'s events when given."""
    for e in summary.get("events_executed", []):
        if link is None or e.get("link") == link:
            ax.axvline(e["control_time"], color="tab:green" if e["type"] == "enter" else "tab:red", lw=0.8,
                       alpha=0.7)


def _put_down(ax: Any, time: np.ndarray, log: Any) -> None:
    """Mark when the lifter put the robot on its feet (the measured pose then jumps to the ground)."""
    if "on_lifter" not in log:
        return
    lifted = np.flatnonzero(log["on_lifter"] != 0)
    if lifted.size and lifted[-1] + 1 < time.size:
        t = time[lifted[-1] + 1]
        ax.axvline(t, color="0.4", ls="--", lw=0.8)
        ax.annotate("put down", (t, 1.0), xycoords=("data", "axes fraction"), fontsize=7, color="0.3",
                    ha="left", va="top", xytext=(2, -2), textcoords="offset points")


def _shade_contacts(ax: Any, time: np.ndarray, contact: np.ndarray) -> None:
    edges = np.flatnonzero(np.diff(np.r_[0, contact.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(time[a], time[min(b, time.size - 1)], color="0.85", lw=0)


def _save(fig: Any, ax: Any, path: Path, xlabel: str, ylabel: str, title: str, legend: int | None = None) -> Path:
    """Label, lay out, write and close a one-axis figure."""
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if legend:
        ax.legend(fontsize=legend, ncol=2 if legend < 8 else 1)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def figures(run_dir: str | Path) -> list[Path]:
    """Write the PNG figures into the run folder; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(run_dir)
    summary, log, _ = _load(folder)
    names = [str(n) for n in log["link_names"]]
    time = log["time"]
    tracked = [i for i, n in enumerate(names) if np.any(np.linalg.norm(log["link_ref"][:, i] - log["link_pos"][:, i],
                                                                        axis=1) > 1e-9)]
    out = []

    fig, axes = plt.subplots(3, max(len(tracked), 1), figsize=(5 * max(len(tracked), 1), 7), sharex=True,
                             squeeze=False, dpi=100)
    for col, i in enumerate(tracked):
        for row, axis in enumerate("xyz"):
            ax = axes[row, col]
            _shade_contacts(ax, time, log["in_contact"][:, i])
            ax.plot(time, log["link_ref"][:, i, row], color="tab:red", lw=1.2, label="human (scaled)")
            ax.plot(time, log["link_pos"][:, i, row], color="tab:blue", lw=1.0, label="robot")
            _events(ax, summary, names[i])  # this link's own contact changes
            _put_down(ax, time, log)
            ax.set_ylabel(f"{axis} [m]")
            if row == 0:
                ax.set_title(names[i])
        axes[-1, col].set_xlabel("control time [s] (grey: in contact)")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{summary.get('scenario')}: robot vs human reference (Fig. 4)")
    fig.tight_layout()
    out.append(folder / "hands.png")
    fig.savefig(out[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.2), dpi=100)
    from mcret.app.metrics import support_margins
    from mcret.robots import load_robot

    links = scenario_links(folder)
    margins = support_margins(load_robot(summary.get("robot", "jvrc1")), [links[n] for n in names], log["q"],
                              log["in_contact"], log["com"])
    if "on_lifter" in log:
        margins = np.where(log["on_lifter"] == 0, margins, np.nan)
    ax.plot(time, margins * 1000, color="tab:purple")
    ax.axhline(0, color="k", lw=0.8)
    _events(ax, summary)
    out.append(_save(fig, ax, folder / "com_margin.png", "control time [s]", "CoM margin [mm]",
                     "CoM ground projection inside the support polygon (> 0: inside)"))

    fig, ax = plt.subplots(figsize=(9, 3.5), dpi=100)
    for i, n in enumerate(names):
        line, = ax.plot(time, log["qp_normal_force"][:, i], lw=1.0, label=f"{n} (QP)")
        ax.plot(time, log["sim_normal_force"][:, i], lw=0.6, ls="--", color=line.get_color(), label=f"{n} (measured)")
    _events(ax, summary)
    out.append(_save(fig, ax, folder / "contact_forces.png", "control time [s]", "normal force [N]",
                     "contact normal forces", legend=7))

    fig, ax = plt.subplots(figsize=(9, 3.2), dpi=100)
    tracking = log["tracking"].astype(bool) if "tracking" in log else ~log["in_contact"].astype(bool)
    for i, n in enumerate(names):
        err = np.linalg.norm(log["link_pos"][:, i] - log["link_ref"][:, i], axis=1)
        ax.plot(time, np.where(tracking[:, i], err * 1000, np.nan), lw=1.0, label=n)
    _events(ax, summary)
    out.append(_save(fig, ax, folder / "task_errors.png", "control time [s]", "tracking error [mm]",
                     "task errors while tracking", legend=8))

    segment_names = [str(n) for n in log["segment_names"]] if "segment_names" in log else []
    if segment_names and "segment_error_deg" in log and log["segment_error_deg"].size:
        fig, ax = plt.subplots(figsize=(9, 3.5), dpi=100)
        for i, n in enumerate(segment_names):
            active, err = log["segment_active"][:, i].astype(bool), log["segment_error_deg"][:, i]
            line, = ax.plot(time, np.where(active, err, np.nan), lw=1.2, label=n)
            ax.plot(time, np.where(active, np.nan, err), lw=0.8, ls=":", color=line.get_color())
        _events(ax, summary)
        out.append(_save(fig, ax, folder / "segments.png", "control time [s]", "angle from the person [deg]",
                         "whole-body segments: robot vs person (dotted: task off, its hand placed or in contact)",
                         legend=7))

    fig, ax = plt.subplots(figsize=(9, 3.2), dpi=100)
    # up to the slowest tick of any part, so that the histogram shows the whole range
    keys = [k for k in ("update_time", "build_time", "solve_time", "backend_time", "tick_time") if k in log]
    top = max([1.0, *(float(np.max(log[k])) * 1000 * 1.02 for k in keys)]) if keys else 10.0
    bins = [float(b) for b in np.linspace(0.0, top, 80)]
    for key in ("update_time", "build_time", "solve_time", "backend_time", "tick_time"):
        if key in log:
            ax.hist(log[key] * 1000, bins=bins, histtype="step", label=key.removesuffix("_time"))
    ax.set_yscale("log")
    out.append(_save(fig, ax, folder / "timing.png", "time per tick [ms]", "ticks",
                     f"per-tick timing (real-time factor {summary.get('real_time_factor') or 0:.2f}x)", legend=8))
    return out


def scenario_links(run_dir: Path) -> dict[str, str]:
    """Link of interest → robot surface, from the run's scenario and its robot module."""
    from mcret.robots import load_robot

    scenario = yaml.safe_load((run_dir / "scenario.yaml").read_text())
    robot = load_robot(scenario.get("robot", "jvrc1"))
    out = {}
    for name, spec in scenario["links"].items():
        loi = robot.module.links_of_interest[(spec or {}).get("robot_link") or name]
        out[name] = loi.surface
    return out


def html_page(run_dir: str | Path, images: list[Path], video: Path | None = None) -> Path:
    """``report.html``: result, metrics table, figures (and the video)."""
    folder = Path(run_dir)
    summary, _, _ = _load(folder)
    m = summary.get("metrics", {})
    rows: list[tuple[str, str]] = [("result", f"{summary.get('result')} {summary.get('reason') or ''}"),
                                   ("events executed", f"{len(summary.get('events_executed', []))} of "
                                                       f"{summary.get('events_expected')}")]
    for e in summary.get("events_executed", []):
        detail = ", ".join(f"{k} {v:.4g}" for k, v in e.items() if isinstance(v, float) and k not in ("t",
                                                                                                        "control_time"))
        rows.append((f"{e['type']} {e['link']} @ t = {e['t']} s", detail))
    for name, t in m.get("tracking", {}).items():
        rows.append((f"tracking {name}", f"RMS {t['rms_m'] * 1000:.1f} mm, max {t['max_m'] * 1000:.1f} mm"))
    for name, v in m.get("slip_m", {}).items():
        rows.append((f"slip {name}", f"{v * 1000:.2f} mm"))
    margin = m.get("com_margin", {})
    if margin.get("min_m") is not None:
        rows.append(("CoM margin", f"min {margin['min_m'] * 1000:.1f} mm, ticks outside {margin['ticks_outside']}"))
    rows += [("min self-collision distance", f"{(summary.get('min_self_collision_distance_m') or 0) * 1000:.1f} mm"),
             ("unwanted contacts", str(summary.get("unwanted_contact_count"))),
             ("QP fallbacks", f"relaxed {summary.get('qp_relaxed_ticks')}, softened {summary.get('qp_softened_ticks')},"
                              f" held {summary.get('qp_held_ticks')}"),
             ("real-time factor", f"{summary.get('real_time_factor') or 0:.2f}x")]
    for part, st in summary.get("timings", {}).items():
        if st:
            rows.append((f"{part} time", f"median {st['median_ms']:.3f} ms, p99 {st['p99_ms']:.3f} ms, "
                                         f"max {st['max_ms']:.3f} ms"))
    table = "\n".join(f"<tr><th>{html.escape(a)}</th><td>{html.escape(b)}</td></tr>" for a, b in rows)
    figs = "\n".join(f'<figure><img src="{p.name}" alt="{p.stem}"><figcaption>{p.stem}</figcaption></figure>'
                     for p in images)
    vid = ""
    if video is not None:  # linked from the page wherever --video wrote it
        src = html.escape(os.path.relpath(Path(video).resolve(), folder.resolve()))
        tag = (f'<video controls loop src="{src}"></video>' if Path(video).suffix.lower() == ".mp4"
               else f'<img src="{src}" alt="video">')
        vid = f"<figure>{tag}<figcaption>replay</figcaption></figure>"
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(str(summary.get('scenario')))}"
            "</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}th{text-align:left;"
            "padding-right:1em}img,video{max-width:100%}</style></head><body>"
            f"<h1>{html.escape(str(summary.get('scenario')))} — {html.escape(str(summary.get('result')))}</h1>"
            f"<table>{table}</table>{vid}{figs}</body></html>")
    path = folder / "report.html"
    path.write_text(page, encoding="utf-8")
    return path


VIDEO_FORMATS = (".mp4", ".gif")


def video(run_dir: str | Path, out: str | Path, fps: float = 30.0, size: tuple[int, int] = (480, 360),
          progress: bool = True) -> Path:
    """Replay the run's configurations headless in PyBullet (TinyRenderer) into an H.264 MP4 (the ffmpeg of
    imageio-ffmpeg's wheel) or, for ``.gif``, an animated GIF; progress lines on stderr every 5 s."""
    import sys
    import time as clock

    from PIL import Image

    from mcret.backends.pybullet import PybulletBackend
    from mcret.robots import RobotModel, load_robot
    from mcret.scenario.loader import build_scene
    from mcret.scenario.schema import Scenario

    folder = Path(run_dir)
    target = Path(out)
    if target.suffix.lower() not in VIDEO_FORMATS:
        raise InputError(f"{target}: the video is written as MP4 (.mp4, H.264) or an animated GIF (.gif)")
    _, log, scenario = _load(folder)
    robot: RobotModel = load_robot(scenario.get("robot", "jvrc1"))
    scene = build_scene(Scenario.model_validate(scenario))
    sim = PybulletBackend()
    sim.connect(robot, scene, log["q"][0], 0.005)
    p, cid = sim.p, sim.client
    try:
        names = [str(n) for n in log["link_names"]]
        marker = p.createVisualShape(p.GEOM_SPHERE, radius=0.025, rgbaColor=[0.9, 0.1, 0.1, 0.8], physicsClientId=cid)
        markers = [p.createMultiBody(0, -1, marker, basePosition=list(log["link_ref"][0, i]), physicsClientId=cid)
                   for i, _ in enumerate(names)]
        view = p.computeViewMatrix(cameraEyePosition=[1.9, -1.5, 1.35], cameraTargetPosition=[0.25, 0.0, 0.75],
                                   cameraUpVector=[0, 0, 1], physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(fov=45, aspect=size[0] / size[1], nearVal=0.05, farVal=10,
                                            physicsClientId=cid)
        time = log["time"]
        frames: list[np.ndarray] = []
        stamps = np.arange(time[0], time[-1], 1.0 / fps)
        last = start = clock.perf_counter()
        for n, t in enumerate(stamps):
            if progress and clock.perf_counter() - last >= 5.0:
                last = clock.perf_counter()
                rate = n / (last - start)
                print(f"mcret report: video frame {n}/{stamps.size}, ETA {(stamps.size - n) / rate:.0f} s",
                      file=sys.stderr, flush=True)
            k = int(np.searchsorted(time, t))
            sim.hold(log["q"][k], np.zeros(robot.nv))
            for i, uid in enumerate(markers):
                p.resetBasePositionAndOrientation(uid, list(log["link_ref"][k, i]), [0, 0, 0, 1], physicsClientId=cid)
            _, _, rgb, _, _ = p.getCameraImage(size[0], size[1], view, proj, renderer=p.ER_TINY_RENDERER,
                                               physicsClientId=cid)
            frames.append(np.asarray(rgb, dtype=np.uint8).reshape(size[1], size[0], 4)[:, :, :3].copy())
    finally:
        sim.close()
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.suffix.lower() == ".gif":
        images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
        images[0].save(target, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        return target
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(target), size, fps=fps, codec="libx264", pix_fmt_in="rgb24",
                                         pix_fmt_out="yuv420p", quality=7, macro_block_size=1)
    writer.send(None)  # start ffmpeg
    for frame in frames:
        writer.send(np.ascontiguousarray(frame))
    writer.close()
    return target


def make_report(run_dir: str | Path, video_out: str | Path | None = None) -> dict[str, object]:
    """Figures, the HTML page and (optionally) the video of a run folder."""
    images = figures(run_dir)
    movie = video(run_dir, video_out) if video_out else None
    page = html_page(run_dir, images, movie)
    return {"figures": [str(p) for p in images], "html": str(page), "video": str(movie) if movie else None}

"""Robustness benchmark: scenarios nobody tuned, on PyBullet and on the kinematic backend.

A seeded generator writes scenario variants that a user could have written from ``docs/scenarios.md``:
a table of any height from 0.60 to 0.90 m at several distances and lateral offsets, one or two hands in
either order with short or long dwells, a wall beside the robot to lean on, a high stool to put a hand on.
Hand motions are keyframes in the robot's world (rest at half-sitting → above the contact point → on it
→ dwell → lifted → back), the gains are the defaults. The real-recording scenarios (``scenarios/real/``
and, where present, the Xsens takes in ``../shared/mocap`` through a hands-free template) are added.
Each item runs on every backend asked for, in its own process; the result is the success rate per
backend, the kinematic/PyBullet agreement (the same verdict on both), and every failure with its reason.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mcret.robots import RobotState, load_robot

REPO = Path(__file__).resolve().parents[1]
SHARED_MOCAP = REPO.parent / "shared" / "mocap"
APPROACH = 1.6  # [s] rest → above the contact point
DESCENT = 0.6  # [s] above → on the surface
LIFT = 0.5  # [s] on the surface → lifted
RETURN = 1.2  # [s] lifted → rest
ABOVE = 0.08  # [m] the hand passes this high above its contact point


@dataclass
class Item:
    """One benchmark scenario: its name, kind and file."""

    name: str
    kind: str
    path: Path
    description: str = ""


@dataclass
class Outcome:
    """What one item did on one backend."""

    item: str
    backend: str
    exit_code: int
    result: str
    reason: str | None
    wall_s: float
    events: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Exit 0: done, no fall, no unwanted contact, every event executed."""
        return self.exit_code == 0


def _rest() -> dict[str, list[float]]:
    robot = load_robot("jvrc1")
    state = RobotState(robot)
    return {name: [round(float(x), 4) for x in state.frame_pose(robot.surface(surface).frame_id).translation]
            for name, surface in (("right_hand", "RightHand"), ("left_hand", "LeftHand"))}


class _Contact:
    """A hand contact: which hand, the surface, the contact point, its approach direction, times."""

    def __init__(self, hand: str, surface: str, point: list[float], normal: list[float], enter: float,
                 dwell: float) -> None:
        self.hand, self.surface, self.point, self.normal = hand, surface, point, normal
        self.enter, self.dwell = enter, dwell

    @property
    def leave(self) -> float:
        return self.enter + self.dwell

    def keyframes(self, rest: list[float]) -> list[dict[str, Any]]:
        off = [p + ABOVE * n for p, n in zip(self.point, self.normal, strict=True)]
        start = self.enter - DESCENT - APPROACH
        return [{"t": round(max(start, 0.0), 3), "xyz": rest},
                {"t": round(self.enter - DESCENT, 3), "xyz": [round(x, 4) for x in off]},
                {"t": round(self.enter, 3), "xyz": [round(x, 4) for x in self.point]},
                {"t": round(self.leave, 3), "xyz": [round(x, 4) for x in self.point]},
                {"t": round(self.leave + LIFT, 3), "xyz": [round(x, 4) for x in off]},
                {"t": round(self.leave + LIFT + RETURN, 3), "xyz": rest}]


def _scenario(name: str, environment: dict[str, Any], contacts: list[_Contact],
              rest: dict[str, list[float]]) -> dict[str, Any]:
    links: dict[str, Any] = {"right_foot": {"contact": "ground", "track": False},
                             "left_foot": {"contact": "ground", "track": False},
                             "right_hand": {}, "left_hand": {}}
    frames: dict[str, list[dict[str, Any]]] = {h: [{"t": 0.0, "xyz": rest[h]}] for h in ("right_hand", "left_hand")}
    events = []
    for c in contacts:  # one contact per hand
        frames[c.hand] += [k for k in c.keyframes(rest[c.hand]) if k["t"] > 1e-6]
        events += [{"link": c.hand, "surface": c.surface, "t": round(c.enter, 3), "type": "enter"},
                   {"link": c.hand, "surface": c.surface, "t": round(c.leave, 3), "type": "leave"}]
    events.sort(key=lambda e: (e["t"], e["type"] == "enter"))
    end = max(k["t"] for track in frames.values() for k in track) + 0.5
    return {"name": name, "robot": "jvrc1", "backend": {"type": "pybullet", "physics_dt": 0.005}, "dt": 0.005,
            "environment": {"floor": {"type": "plane", "surface": "ground"}, **environment},
            "links": links, "motion": {"type": "keyframes", "end": round(end, 3), "links": frames},
            "events": events, "stabilize": {"t_epsilon": 1.0, "handoff": 0.1}}


def generate(count: int = 30, seed: int = 2016) -> list[tuple[str, str, dict[str, Any]]]:
    """``count`` seeded scenario variants: (name, kind, scenario dict)."""
    rng = np.random.default_rng(seed)
    rest = _rest()
    kinds = ["table_one_hand", "table_two_hands", "wall", "stool"]
    weights = np.array([0.45, 0.25, 0.15, 0.15])
    out = []
    for i in range(count):
        kind = kinds[i % 4] if i < 4 else str(rng.choice(kinds, p=weights))
        dwell = float(rng.choice([0.8, 3.0]))
        first = 0.5 + APPROACH + DESCENT
        if kind.startswith("table"):
            height = float(rng.uniform(0.60, 0.90))
            near = float(rng.uniform(0.22, 0.36))
            lateral = float(rng.uniform(-0.12, 0.12))
            env = {"table": {"type": "box", "size": [0.5, 1.0, 0.04],
                             "pose": {"xyz": [round(near + 0.25, 3), round(lateral, 3), round(height - 0.02, 3)]},
                             "surfaces": [{"name": "table_top", "face": "+z"}]}}
            reach = near + float(rng.uniform(0.06, 0.14))
            hands = ["right_hand", "left_hand"]
            rng.shuffle(hands)
            n = 1 if kind == "table_one_hand" else 2
            contacts = []
            t = first
            for h in hands[:n]:
                y = (-0.22 if h == "right_hand" else 0.22) + lateral * 0.5
                contacts.append(_Contact(h, "table_top", [round(reach, 3), round(y, 3), round(height, 3)],
                                         [0.0, 0.0, 1.0], t, dwell if n == 1 else dwell + 1.5))
                t += 1.2 + APPROACH + DESCENT
            desc = f"table top {height:.2f} m, near edge {near:.2f} m, offset {lateral:+.2f} m, {n} hand(s) " \
                   f"({', '.join(hands[:n])}), dwell {dwell} s"
        elif kind == "wall":
            side = str(rng.choice(["right", "left"]))
            sign = -1.0 if side == "right" else 1.0
            distance = float(rng.uniform(0.50, 0.60))
            height = float(rng.uniform(1.00, 1.20))
            env = {"wall": {"type": "box", "size": [1.2, 0.06, 2.0],
                            "pose": {"xyz": [0.2, round(sign * (distance + 0.03), 3), 1.0]},
                            "surfaces": [{"name": "wall_face", "face": "+y" if side == "right" else "-y"}]}}
            hand = f"{side}_hand"
            contacts = [_Contact(hand, "wall_face", [0.15, round(sign * distance, 3), round(height, 3)],
                                 [0.0, -sign, 0.0], first, dwell)]
            desc = f"{side} hand on a wall {distance:.2f} m to the side at {height:.2f} m, dwell {dwell} s"
        else:
            side = str(rng.choice(["right", "left"]))
            sign = -1.0 if side == "right" else 1.0
            top = float(rng.uniform(0.90, 1.05))
            x = float(rng.uniform(0.38, 0.48))
            env = {"stool": {"type": "box", "size": [0.3, 0.3, round(top, 3)],
                             "pose": {"xyz": [round(x + 0.1, 3), round(sign * 0.3, 3), round(top / 2, 3)]},
                             "surfaces": [{"name": "stool_top", "face": "+z"}]}}
            contacts = [_Contact(f"{side}_hand", "stool_top", [round(x, 3), round(sign * 0.26, 3), round(top, 3)],
                                 [0.0, 0.0, 1.0], first, dwell)]
            desc = f"{side} hand on a high stool, top {top:.2f} m at {x:.2f} m, dwell {dwell} s"
        name = f"{i:02d}_{kind}"
        data = _scenario(name, env, contacts, rest)
        data["description"] = desc
        out.append((name, kind, data))
    return out


def real_recording_items(folder: Path) -> list[Item]:
    """Every real-recording scenario in the repository (``scenarios/real/*.yaml``) and the Xsens takes of
    ``../shared/mocap`` through a hands-free template written into ``folder``."""
    items = [Item(p.stem, "real", p) for p in sorted((REPO / "scenarios" / "real").glob("*.yaml"))]
    if SHARED_MOCAP.is_dir():
        template = yaml.safe_load((REPO / "scenarios" / "hands_free.yaml").read_text())
        template["motion"].pop("scaling", None)
        for take, hands in (("mpiea_india2018_upperbody_60hz.mvnx", ("RightHand", "LeftHand")),
                            ("mpiea_india2018_upperbody_60hz.bvh", ("RightWrist", "LeftWrist"))):
            if not (SHARED_MOCAP / take).is_file():
                continue
            data = json.loads(json.dumps(template))
            data["name"] = "shared_" + take.replace(".", "_")
            data["motion"]["file"] = str(SHARED_MOCAP / take)
            if take.endswith(".bvh"):
                data["motion"]["skip_first"] = True
            for link, segment in zip(("right_hand", "left_hand"), hands, strict=True):
                data["links"][link] = {"human": segment, "human_offset": [0.0, 0.0, 0.0]} if take.endswith(
                    ".bvh") else {"human": segment, "human_point": f"p{segment}Palm"}
            path = folder / f"{data['name']}.yaml"
            path.write_text(yaml.safe_dump(data, sort_keys=False))
            items.append(Item(data["name"], "real (shared)", path))
    return items


def _run_one(item: Item, backend: str, out: Path) -> Outcome:
    folder = out / f"{item.name}-{backend}"
    t0 = time.perf_counter()
    code = subprocess.run(
        [sys.executable, "-c", "import sys; from mcret.app.cli import main; sys.exit(main(sys.argv[1:]))",
         "run", str(item.path), "--backend", backend, "--out", str(folder), "--quiet"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=900).returncode
    wall = time.perf_counter() - t0
    summary_path = folder / "summary.json"
    if not summary_path.is_file():
        return Outcome(item.name, backend, code, "error", "no summary.json (bad input?)", wall)
    s = json.loads(summary_path.read_text())
    executed = s.get("events_executed", [])
    events = f"{len(executed)}/{s.get('events_expected', 0)}"
    return Outcome(item.name, backend, code, s.get("result", "?"), s.get("reason"), wall, events,
                   s.get("metrics", {}))


def run(count: int = 30, seed: int = 2016, backends: Iterable[str] = ("pybullet", "kinematic"),
        workers: int = 2, out: Path | None = None, real: bool = True) -> dict[str, Any]:
    """Generate, run and score; returns the report (see :func:`format_report`)."""
    out = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="mcret-robustness-"))
    scenarios = out / "scenarios"
    scenarios.mkdir(parents=True, exist_ok=True)
    items: list[Item] = []
    for name, kind, data in generate(count, seed):
        path = scenarios / f"{name}.yaml"
        description = data.pop("description")
        path.write_text(f"# {description}\n" + yaml.safe_dump(data, sort_keys=False))
        items.append(Item(name, kind, path, description))
    if real:
        items += real_recording_items(scenarios)
    backends = list(backends)
    jobs = [(item, b) for item in items for b in backends]
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        outcomes = list(pool.map(lambda job: _run_one(job[0], job[1], out), jobs))
    wall = time.perf_counter() - t0
    by = {(o.item, o.backend): o for o in outcomes}
    report: dict[str, Any] = {"seed": seed, "variants": count, "items": len(items), "wall_s": wall,
                              "folder": str(out), "backends": {}, "failures": [], "agreement": None}
    for b in backends:
        runs = [by[(i.name, b)] for i in items]
        report["backends"][b] = {"runs": len(runs), "successes": sum(o.ok for o in runs),
                                 "success_rate": sum(o.ok for o in runs) / len(runs) if runs else None}
    if "pybullet" in backends and "kinematic" in backends:
        same = [by[(i.name, "pybullet")].ok == by[(i.name, "kinematic")].ok for i in items]
        report["agreement"] = {"items": len(same), "agree": sum(same), "rate": sum(same) / len(same)}
    kinds = {i.name: (i.kind, i.description) for i in items}
    for o in outcomes:
        if not o.ok:
            report["failures"].append({"item": o.item, "kind": kinds[o.item][0], "description": kinds[o.item][1],
                                       "backend": o.backend, "exit_code": o.exit_code, "reason": o.reason,
                                       "events": o.events})
    report["outcomes"] = [{"item": o.item, "backend": o.backend, "ok": o.ok, "result": o.result,
                           "reason": o.reason, "events": o.events, "wall_s": round(o.wall_s, 2)}
                          for o in outcomes]
    return report


def format_report(report: dict[str, Any]) -> str:
    """The report as text: rates, agreement, every failure."""
    lines = [f"robustness: {report['items']} items ({report['variants']} generated, seed {report['seed']}) "
             f"in {report['wall_s']:.0f} s; run folders in {report['folder']}"]
    for b, r in report["backends"].items():
        lines.append(f"  {b:<10s} {r['successes']}/{r['runs']} succeeded ({100 * r['success_rate']:.1f} %)")
    if report["agreement"]:
        a = report["agreement"]
        lines.append(f"  kinematic/pybullet agreement {a['agree']}/{a['items']} ({100 * a['rate']:.1f} %)")
    for f in report["failures"]:
        lines.append(f"  FAIL {f['item']} [{f['backend']}] {f['reason']} (events {f['events']}; {f['description']})")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m mcret.benchmarks.robustness [count]
    result = run(int(sys.argv[1]) if len(sys.argv) > 1 else 30, workers=int(os.environ.get("WORKERS", "2")))
    print(format_report(result))

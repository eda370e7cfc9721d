"""Peer baselines in the same run as ``mcret bench``: run a script that prints one JSON line per peer solver
(``{"peer", "solver", "median_ms", "p99_ms", ...}``, as ``../shared/peers/run.sh`` does) and form mcret's
ratios to them, with the goals of the performance issue beside them."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

# (mcret problem, peer solver substring, goal ratio): kinematic vs pink+daqp and placo's KinematicsSolver,
# dynamic vs placo's DynamicsSolver
GOALS = [("kinematic", "daqp", 0.5), ("kinematic", "KinematicsSolver", 1.0),
         ("dynamic_2_contacts", "DynamicsSolver", 0.6), ("dynamic_4_contacts", "DynamicsSolver", 0.8)]


def run_peers(script: str, steps: int) -> list[dict[str, object]]:
    """Run the peers script with ``steps`` and parse its JSON lines.

    Raises:
        OSError: the script is missing or not executable.
        ValueError: it failed or printed no peer line.
    """
    path = Path(script)
    if not path.is_file():
        raise OSError(f"no such script: {path}")
    done = subprocess.run(["bash", str(path), str(steps)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise ValueError(f"exit code {done.returncode}: {done.stderr.strip()[-500:]}")
    peers = []
    for line in done.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            entry = json.loads(line)
            if {"peer", "solver", "median_ms"} <= entry.keys():
                peers.append(entry)
    if not peers:
        raise ValueError("it printed no peer line")
    return peers


def ratios(results: dict[str, object], peers: list[dict[str, object]]) -> list[dict[str, object]]:
    """mcret's median tick over each peer's median, for the pairs in :data:`GOALS` present in both."""
    out = []
    for problem, solver, goal in GOALS:
        mine = results.get(problem)
        for peer in peers:
            if isinstance(mine, dict) and solver in str(peer["solver"]):
                ratio = float(mine["median_ms"]) / float(peer["median_ms"])  # type: ignore[arg-type]
                out.append({"problem": problem, "peer": f"{peer['peer']} {peer['solver']}", "ratio": ratio,
                            "goal": goal, "met": ratio <= goal,
                            "p99_ratio": float(mine["p99_ms"]) / float(peer["p99_ms"])})  # type: ignore[arg-type]
    return out


def median_ratios(rounds: list[dict[str, object]]) -> list[dict[str, object]]:
    """Per (problem, peer): the median over the rounds of the ratio measured in each round, with the goal."""
    by_key: dict[tuple[str, str], list[dict[str, object]]] = {}
    for rnd in rounds:
        for line in rnd["ratios"]:  # type: ignore[attr-defined]
            by_key.setdefault((line["problem"], line["peer"]), []).append(line)
    out = []
    for (problem, peer), lines in by_key.items():
        ratio = float(np.median([float(x["ratio"]) for x in lines]))  # type: ignore[arg-type]
        goal = float(lines[0]["goal"])  # type: ignore[arg-type]
        out.append({"problem": problem, "peer": peer, "ratio": ratio, "goal": goal, "met": ratio <= goal,
                    "rounds": len(lines), "each": [float(x["ratio"]) for x in lines]})  # type: ignore[arg-type]
    return out

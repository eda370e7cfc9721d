"""The ``mcret`` command line.

Exit codes: 0 success, 1 the run failed (fall, infeasible QP, unwanted collision), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
from typing import Any

from mcret.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED, McretError


def _bench_robustness(args: argparse.Namespace) -> int:
    from mcret.benchmarks import robustness

    backends = [b for b in args.backends.split(",") if b]
    unknown = [b for b in backends if b not in ("pybullet", "kinematic")]
    if unknown:
        print(f"mcret bench robustness: unknown backend(s) {', '.join(unknown)}; choose from pybullet, kinematic",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    report = robustness.run(args.variants, args.seed, backends, args.workers,
                            pathlib.Path(args.out) if args.out else None)
    print(json.dumps(report, indent=2) if args.json else robustness.format_report(report))
    return EXIT_OK


def _robot(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from mcret.app.robot_check import check_robot, format_check

    report = check_robot(args.module)
    print(json.dumps(asdict(report), indent=2) if args.json else format_check(report))
    return EXIT_OK if not report.problems else EXIT_RUN_FAILED


def _bench(args: argparse.Namespace) -> int:
    from mcret.benchmarks import qp

    if args.suite == "robustness":
        return _bench_robustness(args)
    if args.suite == "batch":
        from mcret.benchmarks import batch as batch_bench

        counts = [int(x) for x in args.batch_workers.split(",")]
        result = batch_bench.run(counts, repeat=args.repeat)
        if args.json:
            print(json.dumps(result, indent=2))
            return EXIT_OK
        for n, r in result["runs"].items():
            print(f"batch on {n} worker(s): {r['items']} items ({r['failed']} failed), {r['motion_frames']} motion "
                  f"frames in {r['wall_s']:.1f} s: {r['frames_per_s']:.0f} frames/s, "
                  f"{r['frames_per_s_per_worker']:.0f} per worker")
        for n, x in result.get("speedup", {}).items():
            print(f"speed-up on {n} worker(s): {x:.2f}x")
        return EXIT_OK

    only = args.only.split(",") if args.only else None
    if only:
        unknown = [o for o in only if o not in qp.PROBLEMS]
        if unknown:
            print(f"mcret bench: unknown problem(s) {', '.join(unknown)}; choose from "
                  f"{', '.join(qp.PROBLEMS)}", file=sys.stderr)
            return EXIT_BAD_INPUT
    peers: list[dict[str, object]] = []
    rounds: list[dict[str, object]] = []
    results: dict[str, object] = {}
    for k in range(max(1, args.rounds) if args.peers else 1):
        # with peers, a round runs them and mcret's three problems back to back, in turns (peers first in odd
        # rounds, mcret first in even ones): the shared machine's speed drifts under a sustained load
        if args.peers:
            from mcret.benchmarks.peers import ratios, run_peers

            mine: dict[str, object] = {}
            for part in (("peers", "mcret") if k % 2 == 0 else ("mcret", "peers")):
                if part == "mcret":
                    mine = qp.run(ticks=args.ticks, warmup=args.warmup, robot_name=args.robot, only=only,
                                  variants=False)
                    continue
                try:
                    peers = run_peers(args.peers, args.ticks)
                except (OSError, ValueError) as exc:
                    print(f"mcret bench: --peers {args.peers}: {exc}", file=sys.stderr)
                    return EXIT_BAD_INPUT
            rounds.append({"peers": peers, "ratios": ratios(mine, peers),
                           **{key: v for key, v in mine.items() if key in ("kinematic", "dynamic_2_contacts",
                                                                           "dynamic_4_contacts")}})
    results = qp.run(ticks=args.ticks, warmup=args.warmup, robot_name=args.robot, only=only,
                     with_scaling=args.scaling, show_progress=True)
    if rounds:
        from mcret.benchmarks.peers import median_ratios

        results["peers"] = peers
        results["rounds"] = rounds
        results["ratios"] = median_ratios(rounds)
    if args.json:
        print(json.dumps(results, indent=2))
        return EXIT_OK
    for name, r in results.items():
        if not (isinstance(r, dict) and "parts" in r):
            continue
        parts = r["parts"]
        solves = r["solves"]
        print(f"{name:32s} median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  "
              f"max {r['max_ms']:.3f} ms  (update {parts['update']['median_ms']:.3f}, "
              f"build {parts['build']['median_ms']:.3f}, solve {parts['solve']['median_ms']:.3f}; "
              f"{solves['active_set_shortcut']} shortcut / {solves['solver']} solver)")
    scaled = results.get("scaling")
    if isinstance(scaled, dict):
        for axis, label in (("contacts", "contacts"), ("pairs", "collision pairs")):
            row = ", ".join(f"{k}: {v['median_ms']:.3f} ms" for k, v in scaled[axis].items())
            print(f"scaling with {label:16s} {row}")
    for i, rnd in enumerate(rounds):
        lines: list[dict[str, Any]] = rnd["ratios"]  # type: ignore[assignment]
        peers_of: list[dict[str, Any]] = rnd["peers"]  # type: ignore[assignment]
        print(f"round {i + 1}: " + ", ".join(f"{p['solver']} {p['median_ms']:.3f} ms" for p in peers_of) + "; "
              + ", ".join(f"{x['problem']}/{x['peer'].split()[-1]} {x['ratio']:.2f}x" for x in lines))
    medians: list[dict[str, Any]] = results.get("ratios", [])  # type: ignore[assignment]
    for line in medians:
        print(f"ratio {line['problem']} / {line['peer']}: median {line['ratio']:.2f}x over {line['rounds']} "
              f"round(s) (goal <= {line['goal']:.1f}x{', met' if line['met'] else ', NOT met'})")
    return EXIT_OK


def _batch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from mcret.batch.runner import BatchOptions, run_batch

    if args.workers < 1:
        print("mcret batch: --workers must be at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    options = BatchOptions(out=Path(args.out), backend=args.backend, workers=args.workers, ray=args.ray,
                           resume=args.resume, fps=args.fps, progress=not args.quiet)
    report = run_batch(Path(args.template), args.motions, options)
    ok = len(report.results) - len(report.failed)
    print(f"batch: {ok}/{len(report.results)} items succeeded"
          + (f", {report.skipped} already done (resumed)" if report.skipped else "")
          + (" — interrupted" if report.interrupted else ""))
    for r in report.failed:
        print(f"  {r.name}: {r.result} (exit {r.exit_code}) — {r.reason}")
    summary = json.loads((Path(args.out) / "batch.json").read_text())
    if summary["frames_per_second"]:
        print(f"  {summary['motion_frames']} motion frames ({summary['motion_seconds']:.1f} s of motion) in "
              f"{summary['wall_seconds']:.1f} s wall on {summary['workers']} worker(s): "
              f"{summary['frames_per_second']:.0f} motion frames/s, {summary['frames_per_second_per_worker']:.0f} "
              "per worker")
    print(f"  index: {Path(args.out) / 'index.csv'}")
    return EXIT_OK if not report.failed and not report.interrupted else EXIT_RUN_FAILED


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from mcret.app.runner import RunOptions, run_scenario
    from mcret.scenario.loader import load_scenario

    loaded = load_scenario(args.scenario)
    options = RunOptions(backend=args.backend, gui=args.gui, out=Path(args.out) if args.out else None,
                         realtime=args.realtime, duration=args.duration, progress=not args.quiet)
    result = run_scenario(loaded, options)
    s = result.summary
    print(f"{s['scenario']}: {s['result']}" + (f" — {s['reason']}" if s.get("reason") else ""))
    print(f"  events executed {len(s['events_executed'])}/{s['events_expected']}, "
          f"states {' → '.join(s['states_visited'])}")
    tick = s["timings"].get("tick", {})
    if tick:
        print(f"  control time {s['control_time_s']:.2f} s in {s['wall_time_s']:.2f} s wall: real-time factor "
              f"{s['real_time_factor']:.2f}x; tick median {tick['median_ms']:.2f} ms, p99 {tick['p99_ms']:.2f} ms")
    over = s.get("metrics", {}).get("controller_overhead")
    if over:
        print(f"  simulator step median {over['sim_step_median_ms']:.2f} ms; controller overhead (tick + log − step) "
              f"median {over['overhead_median_ms']:.2f} ms, p99 {over['overhead_p99_ms']:.2f} ms "
              f"= {over['ratio']:.2f}× the simulator step")
    from mcret.app.metrics import metrics_table

    table = metrics_table(s.get("metrics", {}))
    if table:
        print(table)
    if s.get("realtime", {}).get("paced"):
        print(f"  paced in real time: {s['realtime']['late_ticks']} ticks more than one period late "
              f"(largest lag {s['realtime']['max_lag_ms']:.1f} ms)")
    print(f"  QP fallbacks: relaxed {s['qp_relaxed_ticks']}, softened {s['qp_softened_ticks']}, "
          f"held {s['qp_held_ticks']}; unwanted contacts {s['unwanted_contact_count']}")
    solves = s.get("qp_solves", {})
    print(f"  QP solves: {solves.get('active_set_shortcut', 0)} on the previous tick's active set (KKT-verified), "
          f"{solves.get('solver', 0)} by the solver")
    print(f"  run folder: {result.folder}")
    if args.report:
        from mcret.app.report import make_report

        print(f"  report: {make_report(result.folder)['html']}")
    return result.exit_code


def _validate(args: argparse.Namespace) -> int:
    from mcret.fsm.machine import compile_scenario
    from mcret.robots.model import RobotModel
    from mcret.scenario.advice import warnings
    from mcret.scenario.loader import load_scenario

    bad = 0
    for path in args.scenarios:  # every file, each with every problem it has
        try:
            loaded = load_scenario(path)
            robot = RobotModel(loaded.robot_module, source_dir=loaded.path.parent)
            compile_scenario(loaded, robot.joint_names)  # its states: and transitions: blocks
        except McretError as exc:
            print(f"mcret: {exc}", file=sys.stderr)
            print(f"{path}: invalid")
            bad += 1
            continue
        found = warnings(loaded, robot)
        for line in found:
            print(line)
        print(f"{path}: ok" + (f" ({len(found)} warning{'s' if len(found) != 1 else ''})" if found else ""))
    if len(args.scenarios) > 1:
        print(f"{len(args.scenarios) - bad} of {len(args.scenarios)} scenario files valid")
    return EXIT_BAD_INPUT if bad else EXIT_OK


def _schema(args: argparse.Namespace) -> int:
    if args.markdown:
        from mcret.app.reference import markdown

        print(markdown())
        return EXIT_OK
    from mcret.scenario.schema import Scenario

    print(json.dumps(Scenario.model_json_schema(), indent=2))
    return EXIT_OK


def _graph(args: argparse.Namespace) -> int:
    from mcret.fsm.machine import compile_scenario, mermaid
    from mcret.robots.model import RobotModel
    from mcret.scenario.loader import load_scenario

    loaded = load_scenario(args.scenario)
    robot = RobotModel(loaded.robot_module, source_dir=loaded.path.parent)
    print(mermaid(compile_scenario(loaded, robot.joint_names)))
    events = loaded.events
    if events:
        print("%% contact events: " + ", ".join(f"{e.type} {e.link}@{e.surface} t={e.t}" for e in events))
    return EXIT_OK


def _motion(args: argparse.Namespace) -> int:
    from mcret.motion.files import export_csv, read_motion

    options = {}
    if args.units:
        options["units"] = args.units
    if args.up:
        options["up"] = args.up
    if args.skip_first:
        options["skip_first"] = True
    motion = read_motion(args.file, **options)
    if args.action == "info":
        info = motion.info()
        if args.json:
            print(json.dumps(info, indent=2))
        else:
            print(f"{info['file']}: {info['frames']} frames at {info['rate_hz']:g} Hz, {info['duration_s']:.3f} s, "
                  f"{len(motion.segments)} segments, root {'moves' if info['root_moves'] else 'stays'}")
        return EXIT_OK
    if not args.csv:
        print("mcret motion export: --csv OUT is required", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(export_csv(motion, args.csv))
    return EXIT_OK


def _events(args: argparse.Namespace) -> int:
    import numpy as np

    from mcret.errors import InputError
    from mcret.motion.events import DetectionParams, plot_timeline, surface_distance
    from mcret.motion.files import read_motion
    from mcret.motion.mapping import point_trajectory
    from mcret.scenario.loader import extracted_events, human_points, load_scenario, scene_of
    from mcret.scenario.schema import FileMotion

    loaded = load_scenario(args.scenario)
    spec = loaded.scenario.motion
    if not isinstance(spec, FileMotion):
        raise InputError(f"{args.scenario}: the scenario's motion is not a motion file (motion: {{type: file}})")
    options = {k: v for k, v in (("units", spec.units), ("up", spec.up)) if v is not None}
    motion = read_motion(args.motion, **options, **({"skip_first": True} if spec.skip_first else {}))
    if args.noise > 0:  # a robustness check: Gaussian noise on every segment position
        rng = np.random.default_rng(args.seed)
        motion.positions = motion.positions + rng.normal(0.0, args.noise, motion.positions.shape)
    if not spec.recording:
        raise InputError(f"{args.scenario}: motion.recording is empty: no surface to detect contacts with")
    loaded.motion = motion
    events = extracted_events(loaded, motion)
    if args.online:
        return _online_comparison(loaded, motion, events, args.delay)
    print(f"# {len(events)} contact events extracted from {args.motion} ({motion.times.size} frames, "
          f"{motion.duration:.2f} s)")
    print("events:")
    for e in events:
        print(f"  - {{link: {e.link}, surface: {e.surface}, t: {e.t:.3f}, type: {e.type}}}")
    if args.plot:
        surfaces = scene_of(spec.recording).surfaces
        d = spec.detection
        params = DetectionParams(d.enter_distance, d.leave_distance, d.max_speed, d.min_dwell)
        distances = {(link, name): surface_distance(point_trajectory(motion, point), surface, params.edge_margin)
                     for link, point in human_points(loaded).items() for name, surface in surfaces.items()}
        from mcret.motion.events import ContactEvent

        plot_timeline(args.plot, motion.times, distances,
                      [ContactEvent(e.link, e.surface, e.t, e.type) for e in events], params)
        print(f"# timeline: {args.plot}")
    return EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from mcret.app.report import make_report

    out = make_report(args.run_dir, args.video)
    for path in [*out["figures"], out["html"], out["video"]]:
        if path:
            print(path)
    return EXIT_OK


def _duration(text: str) -> float:
    """``5ms``, ``0.005s`` or ``0.005`` → seconds."""
    t = text.strip().lower()
    try:
        if t.endswith("ms"):
            return float(t[:-2]) / 1000.0
        return float(t[:-1]) if t.endswith("s") else float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a duration: {text!r} (e.g. 5ms, 0.005s)") from None


def _stream(args: argparse.Namespace) -> int:
    from mcret.motion.files import read_motion
    from mcret.motion.mvn_stream import StreamOptions, parse_url, stream_motion

    host, port = parse_url(args.to)
    options = {k: v for k, v in (("units", args.units), ("up", args.up)) if v}
    motion = read_motion(args.file, **options)
    if not 0.0 <= args.drop < 1.0:
        print("mcret stream: --drop must be in [0, 1)", file=sys.stderr)
        return EXIT_BAD_INPUT
    opt = StreamOptions(rate=args.rate, loop=args.loop, drop=args.drop, jitter=args.jitter, character=args.character,
                        max_items=args.max_items, pause_at=args.pause_at, pause_for=args.pause_for,
                        duration=args.duration, seed=args.seed, hold_first=args.hold_first)
    print(f"streaming {args.file} ({motion.times.size} frames at {motion.rate:g} Hz × {args.rate:g}) to {args.to}",
          file=sys.stderr)
    counts = stream_motion(motion, host, port, opt)
    print(f"sent {counts['sent']} samples, dropped {counts['dropped']}", file=sys.stderr)
    return EXIT_OK


def _online_comparison(loaded: object, motion: object, offline: list, delay: float) -> int:
    """Run the online detector sample by sample over the recording; compare with the offline events."""
    from mcret.motion.events import ContactEvent, DetectionParams
    from mcret.motion.mapping import point_trajectory
    from mcret.motion.model import Motion
    from mcret.motion.online_events import OnlineDetector, compare
    from mcret.scenario.loader import LoadedScenario, human_points, scene_of
    from mcret.scenario.schema import FileMotion

    assert isinstance(loaded, LoadedScenario) and isinstance(motion, Motion)
    spec = loaded.scenario.motion
    assert isinstance(spec, FileMotion)
    d = spec.detection
    initial = {n: link.contact for n, link in loaded.scenario.links.items() if link.contact}
    detector = OnlineDetector(scene_of(spec.recording).surfaces,
                              DetectionParams(d.enter_distance, d.leave_distance, d.max_speed, d.min_dwell), delay,
                              {k: v for k, v in initial.items() if v is not None})
    points = {name: point_trajectory(motion, point) for name, point in human_points(loaded).items()}
    for k, t in enumerate(motion.times):
        detector.update(float(t), {name: p[k] for name, p in points.items()})
    detected = detector.finish()
    result = compare([x.event for x in detected], [ContactEvent(e.link, e.surface, e.t, e.type) for e in offline])
    result["detection_delays_s"] = [round(x.detected_at - x.event.t, 4) for x in detected]
    result["delay_s"] = delay
    print(json.dumps(result, indent=2))
    return EXIT_OK


def _demo_motions(args: argparse.Namespace) -> int:
    from pathlib import Path

    from mcret.motion import demo
    from mcret.robots import load_robot
    from mcret.scenario.loader import robot_base_and_sole

    base, sole = robot_base_and_sole(load_robot(args.robot))
    where = demo.placement(base, sole)
    for make in (demo.table_motion, demo.hands_free_motion):
        motion = make(where)
        for path in demo.write_demo(motion, Path(args.out)):
            print(path)
        if motion.events:
            print(f"#   {motion.name}: ground-truth events " + ", ".join(
                f"{e['segment']} {e['type']} t={e['t']}" for e in motion.events))
        if motion.recording:
            print(f"#   {motion.name}: recording environment {json.dumps(motion.recording)}")
    print(f"# human→robot scale (auto) for {args.robot}: {where.scale:.4f}")
    return EXIT_OK


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mcret")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``mcret`` sub-command."""
    parser = argparse.ArgumentParser(prog="mcret", description=__doc__)
    parser.add_argument("--version", action="version", version=f"mcret {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="time the whole-body QP per control tick (qp), or run the robustness "
                           "benchmark (robustness)")
    bench.add_argument("suite", nargs="?", default="qp", choices=["qp", "robustness", "batch"],
                       help="qp (default): per-tick QP timings; batch: kinematic batch throughput; robustness: "
                       "generated untuned scenarios and the real recordings on PyBullet and the kinematic backend")
    bench.add_argument("--variants", type=int, default=30, help="robustness: generated scenarios (default 30)")
    bench.add_argument("--seed", type=int, default=2016, help="robustness: generator seed")
    bench.add_argument("--workers", type=int, default=2, help="robustness: runs in parallel (default 2)")
    bench.add_argument("--backends", default="pybullet,kinematic", help="robustness: backends to run on")
    bench.add_argument("--out", help="robustness: folder for the scenarios and run folders (default: a temp dir)")
    bench.add_argument("--json", action="store_true", help="print the results as JSON")
    bench.add_argument("--ticks", type=int, default=2000, help="timed ticks per problem (default 2000)")
    bench.add_argument("--warmup", type=int, default=100, help="untimed ticks first (default 100)")
    bench.add_argument("--only", default="", help="comma-separated problems to run")
    bench.add_argument("--batch-workers", default="1,2", help="batch: worker counts to run (default 1,2)")
    bench.add_argument("--repeat", type=int, default=2, help="batch: times each recording is in the batch")
    bench.add_argument("--scaling", action="store_true", help="qp: also time the dynamic tick against the number of "
                       "contacts (2, 4, 6) and of collision pairs (0, 10, 40, 100)")
    bench.add_argument("--peers", metavar="SCRIPT", help="qp: run the peer baselines script first (its JSON lines, "
                       "e.g. ../shared/peers/run.sh) and report mcret's ratios to them")
    bench.add_argument("--rounds", type=int, default=1, help="qp with --peers: rounds of peers-then-mcret; the "
                       "ratios reported are the medians of the rounds' ratios (default 1)")
    bench.add_argument("--robot", default="jvrc1", help="qp: the robot module (a shipped name such as g1, or a YAML "
                       "file; default jvrc1)")
    bench.set_defaults(func=_bench)

    batch = sub.add_parser("batch", help="retarget many motions through one scenario template (a dataset)")
    batch.add_argument("template", help="scenario template YAML (a `type: file` motion; each item sets its file)")
    batch.add_argument("motions", nargs="+", help="motion files (.bvh, .mvnx) and/or manifests (.yaml: `items:` "
                       "with motion, name and overrides per item)")
    batch.add_argument("--out", required=True, help="the batch folder")
    batch.add_argument("--backend", choices=["kinematic", "pybullet"], help="override the template's backend "
                       "(kinematic: controlled at each motion's own frame rate)")
    batch.add_argument("--workers", type=int, default=1, help="processes in parallel (default 1)")
    batch.add_argument("--ray", metavar="auto|ADDRESS", help="run on a Ray cluster (auto: join or start a local "
                       'one with --workers CPUs; needs pip install "mcret[ray]")')
    batch.add_argument("--resume", action="store_true", help="skip the items done before (same motion and "
                       "resolved scenario)")
    batch.add_argument("--fps", type=float, help="frame rate of the robot-motion files (default: the motion's)")
    batch.add_argument("--quiet", action="store_true", help="no progress line")
    batch.set_defaults(func=_batch)

    run = sub.add_parser("run", help="run a scenario")
    run.add_argument("scenario", help="scenario YAML file")
    run.add_argument("--backend", help="backend name (overrides the scenario's)")
    run.add_argument("--gui", action="store_true", help="open the simulator's GUI")
    run.add_argument("--out", help="run folder (default: runs/<scenario>-<time>)")
    run.add_argument("--realtime", action="store_true", help="pace the loop in real time")
    run.add_argument("--duration", type=float, help="stop after this much tracking time [s]")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument("--report", action="store_true", help="write the report (figures, HTML) into the run folder")
    run.set_defaults(func=_run)

    validate = sub.add_parser("validate", help="check scenario files; print every problem with line:column")
    validate.add_argument("scenarios", nargs="+")
    validate.set_defaults(func=_validate)

    schema = sub.add_parser("schema", help="print the scenario JSON Schema (for yaml-language-server)")
    schema.add_argument("--markdown", action="store_true", help="print the field reference as Markdown instead")
    schema.set_defaults(func=_schema)

    motion = sub.add_parser("motion", help="inspect or export a human motion file (.mvnx, .bvh)")
    motion.add_argument("action", choices=["info", "export"])
    motion.add_argument("file")
    motion.add_argument("--json", action="store_true", help="info as JSON")
    motion.add_argument("--csv", help="export: output CSV (time + every segment's position, metres, Z up)")
    motion.add_argument("--units", choices=["m", "cm", "mm", "in"], help="BVH length unit (default cm)")
    motion.add_argument("--up", choices=["y", "z"], help="BVH up axis (default y)")
    motion.add_argument("--skip-first", action="store_true", help="BVH: drop the reference pose in frame 0")
    motion.set_defaults(func=_motion)

    events = sub.add_parser("events", help="extract contact events from a motion file (YAML for a scenario)")
    events.add_argument("motion", help="motion file (.mvnx, .bvh), read with the scenario's motion options")
    events.add_argument("--scenario", required=True, help="scenario: links ↔ segments, recording surfaces")
    events.add_argument("--plot", help="write a timeline PNG")
    events.add_argument("--noise", type=float, default=0.0, help="add Gaussian noise [m] to positions (tests)")
    events.add_argument("--seed", type=int, default=0, help="seed of --noise")
    events.add_argument("--online", action="store_true",
                        help="run the online detector over the recording and compare it with the offline extractor")
    events.add_argument("--delay", type=_duration, default=0.1, help="online confirmation delay (default 0.1 s)")
    events.set_defaults(func=_events)

    stream = sub.add_parser("stream", help="replay a recording as an Xsens MVN network stream (UDP)")
    stream.add_argument("file", help="motion file (.mvnx, .bvh)")
    stream.add_argument("--to", default="udp://127.0.0.1:9763", help="destination (default udp://127.0.0.1:9763)")
    stream.add_argument("--rate", type=float, default=1.0, help="playback speed (default 1.0)")
    stream.add_argument("--loop", action="store_true", help="start again at the end")
    stream.add_argument("--drop", type=float, default=0.0, help="probability of dropping a sample (tests)")
    stream.add_argument("--jitter", type=_duration, default=0.0, help="random extra delay per sample, e.g. 5ms")
    stream.add_argument("--character", type=int, default=0, help="character ID (default 0)")
    stream.add_argument("--max-items", type=int, help="segments per datagram (split samples)")
    stream.add_argument("--pause-at", type=_duration, help="stall the stream at this time ...")
    stream.add_argument("--pause-for", type=_duration, default=0.0, help="... for this long (e.g. 1s)")
    stream.add_argument("--duration", type=_duration, help="stop after this long")
    stream.add_argument("--hold-first", type=_duration, default=0.0,
                        help="send the first frame this long first (the performer stands still while the robot "
                        "initialises)")
    stream.add_argument("--seed", type=int, default=0, help="seed of --drop and --jitter")
    stream.add_argument("--units", choices=["m", "cm", "mm", "in"], help="BVH length unit (default cm)")
    stream.add_argument("--up", choices=["y", "z"], help="BVH up axis (default y)")
    stream.set_defaults(func=_stream)

    report = sub.add_parser("report", help="figures, an HTML page and a video of a run folder")
    report.add_argument("run_dir", help="a run folder (runs/<scenario>-<time>)")
    report.add_argument("--video", help="also replay the run headless into a video: OUT.mp4 (H.264) or OUT.gif")
    report.set_defaults(func=_report)

    demo = sub.add_parser("demo-motions", help="write the demo human motions (MVNX + BVH)")
    demo.add_argument("--out", default="scenarios/motions", help="output folder (default scenarios/motions)")
    demo.add_argument("--robot", default="jvrc1", help="robot the motions are planned for (default jvrc1)")
    demo.set_defaults(func=_demo_motions)

    robot = sub.add_parser("robot", help="robot modules: check one")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True)
    check = robot_sub.add_parser("check", help="load a robot module, print its masses, surfaces, joints and standing "
                                 "CoM margin, and check that its reference posture stands in PyBullet for 2 s")
    check.add_argument("module", help="a shipped robot name (jvrc1, g1) or a robot-module YAML file")
    check.add_argument("--json", action="store_true", help="print the figures as JSON")
    check.set_defaults(func=_robot)

    graph = sub.add_parser("graph", help="print a scenario's compiled state machine as a Mermaid diagram")
    graph.add_argument("scenario")
    graph.set_defaults(func=_graph)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mcret`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on bad arguments, 0 for --help
        return int(exc.code or 0)
    try:
        code: int = args.func(args)
    except BrokenPipeError:  # the reader went away (`mcret schema | head`): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # (so that the interpreter's final flush does not raise again)
        return EXIT_OK
    except McretError as exc:
        print(f"mcret: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mcret: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())

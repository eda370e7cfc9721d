"""The ``mcret`` command line.

Exit codes: 0 success, 1 the run failed (fall, infeasible QP, unwanted collision), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys

from mcret.errors import EXIT_BAD_INPUT, EXIT_OK, McretError


def _bench(args: argparse.Namespace) -> int:
    from mcret.benchmarks import qp

    only = args.only.split(",") if args.only else None
    if only:
        unknown = [o for o in only if o not in qp.PROBLEMS]
        if unknown:
            print(f"mcret bench: unknown problem(s) {', '.join(unknown)}; choose from "
                  f"{', '.join(qp.PROBLEMS)}", file=sys.stderr)
            return EXIT_BAD_INPUT
    results = qp.run(ticks=args.ticks, warmup=args.warmup, only=only)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for name in qp.PROBLEMS:
            r = results.get(name)
            if isinstance(r, dict):
                parts = r["parts"]
                print(f"{name:20s} median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  "
                      f"max {r['max_ms']:.3f} ms  (update {parts['update']['median_ms']:.3f}, "
                      f"build {parts['build']['median_ms']:.3f}, solve {parts['solve']['median_ms']:.3f})")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``mcret`` sub-command."""
    parser = argparse.ArgumentParser(prog="mcret", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="time the whole-body QP per control tick")
    bench.add_argument("--json", action="store_true", help="print the results as JSON")
    bench.add_argument("--ticks", type=int, default=2000, help="timed ticks per problem (default 2000)")
    bench.add_argument("--warmup", type=int, default=100, help="untimed ticks first (default 100)")
    bench.add_argument("--only", default="", help="comma-separated problems to run")
    bench.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mcret`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except McretError as exc:
        print(f"mcret: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mcret: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())

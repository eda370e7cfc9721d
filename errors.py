"""Error types shared by every part of mcret, with the process exit code each one maps to.

Exit codes: 0 success, 1 the run failed (fall, infeasible QP, unwanted collision), 2 bad input.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2


class McretError(Exception):
    """Base class of every error mcret raises on purpose."""

    exit_code = EXIT_RUN_FAILED


class InputError(McretError):
    """Bad input from a user file or argument (exit code 2).

    Args:
        message: what is wrong, naming the file, position, field and what was expected.
    """

    exit_code = EXIT_BAD_INPUT


class UnknownNameError(InputError):
    """A link, frame, joint, surface or body name that the robot (or scene) does not have.

    Args:
        kind: what kind of name it is ("joint", "frame", ...).
        name: the name that was asked for.
        candidates: every valid name of that kind; the closest ones are listed in the message.
    """

    def __init__(self, kind: str, name: str, candidates: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.suggestions = closest_names(name, candidates)
        if self.suggestions:
            hint = f"; closest valid names: {', '.join(self.suggestions)}"
        elif 0 < len(candidates) <= 30:  # nothing close: all of them, when they are few
            hint = f"; valid names: {', '.join(candidates)}"
        else:
            hint = ""
        super().__init__(f"unknown {kind} {name!r}{hint}")


class RunFailed(McretError):
    """The run could not go on: a fall, an infeasible QP, an unwanted collision (exit code 1)."""

    exit_code = EXIT_RUN_FAILED


def closest_names(name: str, candidates: list[str] | tuple[str, ...], n: int = 3) -> list[str]:
    """Return up to ``n`` candidates closest to ``name`` (case-insensitive), best first."""
    import difflib

    lowered = {c.lower(): c for c in candidates}
    hits = difflib.get_close_matches(name.lower(), list(lowered), n=n, cutoff=0.5)
    return [lowered[h] for h in hits]

"""Progress of long commands on stderr: a tqdm bar with ETA and state on a terminal, a plain line every
``every`` seconds elsewhere (a log file or a pipe gets no carriage returns)."""

from __future__ import annotations

import sys
import time
from typing import Any


class Progress:
    """Progress towards ``total`` (items, seconds of motion, frames).

    Args:
        total: the amount at the end (None: unknown, no ETA).
        unit: its unit, for the display.
        label: what is progressing.
        enabled: False shows nothing.
        every: seconds between plain lines off a terminal.
    """

    def __init__(self, total: float | None, unit: str, label: str, enabled: bool = True, every: float = 5.0) -> None:
        self.total, self.unit, self.label, self.enabled, self.every = total, unit, label, enabled, every
        self.done = 0.0
        self.state = ""
        self.t0 = self.last = time.perf_counter()
        self.bar: Any = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit=unit, desc=label, file=sys.stderr, ncols=80, leave=True,
                            bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} {unit} "
                                       "[{elapsed}<{remaining}] {postfix}" if total else None)

    def update(self, done: float, state: str = "") -> None:
        """Set the amount done so far and the current state (a word or two)."""
        if not self.enabled:
            return
        step, self.done, self.state = done - self.done, done, state
        if self.bar is not None:
            self.bar.update(step)
            if state:
                self.bar.set_postfix_str(state, refresh=False)
            return
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(self.line(now), file=sys.stderr, flush=True)

    def line(self, now: float | None = None) -> str:
        """The plain progress line: amount, percentage, ETA, state."""
        now = time.perf_counter() if now is None else now
        wall = now - self.t0
        text = f"{self.label}: {self.done:.4g} {self.unit}"
        if self.total:
            text += f" of {self.total:.4g} ({100 * self.done / self.total:.0f} %)"
            if self.done > 0:
                text += f", ETA {wall / self.done * max(self.total - self.done, 0.0):.0f} s"
        return text + (f", {self.state}" if self.state else "")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled and self.done:
            print(self.line(), file=sys.stderr, flush=True)

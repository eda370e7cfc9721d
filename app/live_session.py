"""What a run adds when its motion streams in live: online contact events, latency, the performer's cue.

The runner owns one :class:`LiveSession` for a ``motion: {type: stream}`` scenario and calls it at fixed
points of the control tick: :meth:`before_tick` (feed the online detector, queue the contact changes it
confirms), :meth:`command_sent` (arrival → command latency), :meth:`log_columns` and :meth:`summary`.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np

from mcret.fsm.machine import RetargetingMachine
from mcret.motion.events import DetectionParams
from mcret.motion.live import LiveReferences
from mcret.motion.online_events import OnlineDetector
from mcret.scenario.loader import LoadedScenario, scene_of
from mcret.scenario.schema import StreamMotion
from mcret.states.context import ContactEvent, Context


class LiveSession:
    """The live parts of a run (see the module docstring).

    Args:
        loaded: the scenario.
        ctx: the controller's context (its references are live).
        machine: the state machine.
        announce: print the performer's cue (and speak it when espeak-ng is installed).
    """

    def __init__(self, loaded: LoadedScenario, ctx: Context, machine: RetargetingMachine, announce: bool) -> None:
        assert isinstance(ctx.references, LiveReferences)
        self.refs = ctx.references
        self.ctx, self.machine = ctx, machine
        self.dt = loaded.scenario.dt
        self.speak = announce
        self.detector = self._detector(loaded)
        self.dropped = 0  # contacts over before the robot even started to make them
        self._counter = -1
        self._queued = {n: lk.contact for n, lk in ctx.links.items()}  # contact state the queued events lead to
        self.latency: list[float] = []  # per tick [s]; NaN when the tick reused an older sample
        self._last_arrival: float | None = None

    @classmethod
    def of(cls, loaded: LoadedScenario, ctx: Context, machine: RetargetingMachine, announce: bool
           ) -> LiveSession | None:
        """A session for a live scenario, None otherwise."""
        return cls(loaded, ctx, machine, announce) if isinstance(ctx.references, LiveReferences) else None

    @staticmethod
    def _detector(loaded: LoadedScenario) -> OnlineDetector | None:
        s = loaded.scenario
        if s.events != "online" or not isinstance(s.motion, StreamMotion):
            return None
        d = s.motion.detection
        initial = {n: lk.contact for n, lk in s.links.items() if lk.contact is not None}
        return OnlineDetector(scene_of(s.motion.recording).surfaces,
                              DetectionParams(d.enter_distance, d.leave_distance, d.max_speed, d.min_dwell),
                              s.motion.online_delay, initial)

    # ------------------------------------------------------------------------------------ the tick
    def before_tick(self) -> None:
        """Feed the newest sample to the online detector; queue the changes it confirms as events η."""
        ctx = self.ctx
        if self.detector is None or not ctx.clock.running:
            return
        sample = self.refs.receiver.latest()
        if sample is None or sample.counter == self._counter:
            return
        self._counter = sample.counter
        for e in self.detector.update(sample.time_code / 1000.0, self.refs.human_points(sample)):
            if e.link not in ctx.links:
                continue
            now = self._queued.get(e.link)
            if (e.type == "enter" and now is not None) or (e.type == "leave" and now != e.surface):
                continue  # inconsistent with the contacts already queued
            self._queued[e.link] = e.surface if e.type == "enter" else None
            if e.type == "leave" and ctx.hovering.pop(e.link, None) is not None:
                continue  # the end of a contact the robot skipped: it just stops hovering
            if e.type == "enter":
                ctx.hovering.pop(e.link, None)
            if e.type == "leave" and self._drop_unmade_contact(e.link):
                continue
            ctx.events.append(ContactEvent(e.link, e.surface, max(ctx.clock.t, 0.0), e.type))

    def _drop_unmade_contact(self, link: str) -> bool:
        """A leave for a contact the robot has not made yet: drop its enter (or cancel its Stabilize)."""
        ctx = self.ctx
        for k in range(len(ctx.events) - 1, ctx.next_event - 1, -1):
            ev = ctx.events[k]
            if ev.link == link and ev.type == "enter":
                if k == ctx.next_event and ctx.stabilizing == link:
                    ev.ended = True  # Stabilize outputs "cancelled" at its next tick
                else:
                    del ctx.events[k]
                    self.dropped += 1
                return True
        return False

    def command_sent(self) -> None:
        """Arrival of the newest sample → the first command that uses it."""
        arrival = self.refs.last_arrival
        fresh = arrival is not None and arrival != self._last_arrival
        self.latency.append(time.time() - arrival if fresh and arrival is not None else math.nan)
        self._last_arrival = arrival

    def announce(self) -> None:
        """Tell the performer initialisation is done (banner, and espeak-ng when installed)."""
        if not self.speak:
            return
        print("\n" + "=" * 60 + "\n  initialization done — you may start moving\n" + "=" * 60, file=sys.stderr)
        import shutil
        import subprocess

        if shutil.which("espeak-ng"):
            subprocess.Popen(["espeak-ng", "initialization done"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)

    # ----------------------------------------------------------------------------------- records
    def log_columns(self) -> dict[str, float | int]:
        """This tick's live columns of the run log."""
        sample = self.refs.receiver.latest()
        return {"stream_latency": self.latency[-1] if self.latency else math.nan,
                "stream_stalled": int(self.refs.stalled),
                "stream_time": sample.time_code / 1000.0 if sample is not None else math.nan}

    def summary(self) -> dict[str, Any]:
        """Receiver counts, stalls, online events, skipped contacts, latency."""
        lat = np.asarray(self.latency)
        lat = lat[np.isfinite(lat)]
        online = None
        if self.detector is not None:
            online = [{"link": x.event.link, "surface": x.event.surface, "type": x.event.type,
                       "estimated_t_s": x.event.t, "detected_at_s": x.detected_at} for x in self.detector.finish()]
        skipped = [e for e in self.ctx.executed if e.get("skipped")]
        return {"receiver": self.refs.receiver.stats.as_dict(), "stalls": self.refs.stalls, "online_events": online,
                "contacts_skipped": len(skipped), "contacts_dropped": self.dropped,
                "latency_median_ms": float(np.median(lat) * 1e3) if lat.size else None,
                "latency_p99_ms": float(np.percentile(lat, 99) * 1e3) if lat.size else None,
                "control_period_ms": self.dt * 1e3}

    def close(self) -> None:
        """Stop listening."""
        self.refs.receiver.close()

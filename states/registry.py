"""Find state types by name: the built-in ones and third-party ones from the ``mcret.states`` entry points
(a plugin registers ``Name = "package.module:Class"``, the class a :class:`~mcret.states.base.State`)."""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from mcret.errors import InputError, UnknownNameError
from mcret.states.base import State

GROUP = "mcret.states"
BUILTIN = {"Init": "mcret.states.init:Init", "Track": "mcret.states.track:Track",
           "Stabilize": "mcret.states.stabilize:Stabilize", "Release": "mcret.states.release:Release",
           "Done": "mcret.states.terminal:Done", "Failed": "mcret.states.terminal:Failed",
           "Hold": "mcret.states.hold:Hold", "Posture": "mcret.states.posture:Posture"}


def available_state_types() -> dict[str, str]:
    """State type names → ``module:Class`` (built-ins, then installed plugins)."""
    found = dict(BUILTIN)
    for ep in entry_points(group=GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def state_type(name: str) -> type[State]:
    """The class of a state type by name.

    Raises:
        UnknownNameError: no such type (the message lists the installed ones).
        InputError: a plugin that does not load or is not a State.
    """
    found = available_state_types()
    if name not in found:
        raise UnknownNameError("state type", name, list(found))
    target = found[name]
    try:
        if name in BUILTIN:
            module, attr = target.split(":")
            cls = getattr(importlib.import_module(module), attr)
        else:
            cls = next(ep for ep in entry_points(group=GROUP) if ep.name == name).load()
    except Exception as exc:  # a broken plugin is the user's input problem, not a crash
        raise InputError(f"state type {name!r} ({target}) failed to load: {exc}") from None
    if not (isinstance(cls, type) and issubclass(cls, State)):
        raise InputError(f"state type {name!r} ({target}) is not a mcret.states.base.State subclass")
    return cls

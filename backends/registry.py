"""Find backends by name: the built-in ones and third-party ones from the ``mcret.backends`` entry points."""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

from mcret.errors import InputError

GROUP = "mcret.backends"


def _builtin() -> dict[str, str]:
    return {"kinematic": "mcret.backends.kinematic:KinematicBackend",
            "pybullet": "mcret.backends.pybullet:PybulletBackend",
            "mcudp": "mcret.backends.mcudp:McUdpBackend"}


def available_backends() -> dict[str, str]:
    """Backend names → ``module:attribute`` (built-ins, then installed plugins)."""
    found = dict(_builtin())
    for ep in entry_points(group=GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def backend_factory(name: str) -> Callable[..., Any]:
    """The class (or factory) of a backend by name."""
    found = available_backends()
    if name not in found:
        from mcret.errors import UnknownNameError

        raise UnknownNameError("backend", name, list(found))
    for ep in entry_points(group=GROUP):
        if ep.name == name:
            try:
                return ep.load()
            except Exception as exc:  # a broken plugin is the user's input problem, not a crash
                raise InputError(f"backend {name!r} ({ep.value}) failed to load: {exc}") from None
    module_name, attr = found[name].split(":")
    import importlib

    return getattr(importlib.import_module(module_name), attr)


def make_backend(name: str, **options: Any) -> Any:
    """Instantiate a backend by name with its options."""
    factory = backend_factory(name)
    try:
        return factory(**options)
    except TypeError as exc:
        raise InputError(f"backend {name!r}: bad options {sorted(options)}: {exc}") from None

"""mcret: multi-contact human-to-humanoid motion retargeting with a whole-body QP.

The repository root is this package: ``mcret.robots`` (robot modules), ``mcret.tasks`` (tasks,
constraints, the QP), ``mcret.fsm`` (scenarios, the state machine, the CLI), ``mcret.states``,
``mcret.backends``, ``mcret.motion`` and ``mcret.benchmarks``.
"""

__version__ = "0.1.0"

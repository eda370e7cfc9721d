"""Tasks, constraints and the whole-body QP (paper section II)."""

from mcret.tasks.base import Task
from mcret.tasks.collision import CollisionAvoidance, EnvironmentBody, box
from mcret.tasks.contact import Contact, friction_generators
from mcret.tasks.link import ContactNormalTask, DirectionTask, OrientationTask, PositionTask
from mcret.tasks.problem import QPProblem, Solution, VariableLayout
from mcret.tasks.solver import ProxsuiteSolver, QPError, QpsolversSolver, make_solver
from mcret.tasks.stack import TaskStack
from mcret.tasks.whole_body import CoMTask, PostureTask

__all__ = [
    "CoMTask", "CollisionAvoidance", "Contact", "ContactNormalTask", "DirectionTask", "EnvironmentBody",
    "OrientationTask", "PositionTask", "PostureTask", "ProxsuiteSolver", "QPError", "QPProblem", "QpsolversSolver",
    "Solution", "Task", "TaskStack", "VariableLayout", "box", "friction_generators", "make_solver",
]

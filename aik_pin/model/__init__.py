"""The arm model: :class:`Arm`, task maps, URDF loading and checks, generated arms
(:mod:`aik_pin.model.urdfgen`, imported on use)."""

from . import robots
from .arm import Arm
from .robots import load_arm
from .tasks import TASK_NAMES, Task, get_task

__all__ = ["TASK_NAMES", "Arm", "Task", "get_task", "load_arm", "robots"]

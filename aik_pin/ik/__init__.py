"""The multi-task step: tasks with their laws, by weight and priority, within limits.

- :mod:`aik_pin.ik.stack` — :class:`TaskStack` (tasks bound to a model with their laws;
  one step: every task's command, the stacked rows, the solve).
- :mod:`aik_pin.ik.hierarchy` — the numerics: null-space projection by priority, and the
  cascade of DAQP QPs when a limit binds.
- :mod:`aik_pin.ik.solve` — :func:`solve`, one step outside any loop.
- :mod:`aik_pin.ik.loop` — :func:`track_tasks` and its :class:`TaskRun`.
- :mod:`aik_pin.ik.compiled` — the numba twin of the numerics.
"""

from .loop import TaskRun, TaskSamples, track_tasks
from .solve import solve
from .stack import StepResult, TaskStack

__all__ = ["StepResult", "TaskRun", "TaskSamples", "TaskStack", "solve", "track_tasks"]

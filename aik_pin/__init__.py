"""aik_pin: URDF-driven inverse kinematics on Pinocchio that stays accurate under a wrong model.

Where things live:

- :mod:`aik_pin.model` — the arm: :mod:`aik_pin.model.arm` (:class:`Arm`: model, frame,
  task, one kinematics pass), :mod:`aik_pin.model.tasks` (task maps),
  :mod:`aik_pin.model.robots` (:func:`load_arm`, built-in and example-robot-data arms),
  :mod:`aik_pin.model.urdfgen` (generated URDFs), :mod:`aik_pin.model.urdf_check`
  (structural URDF checks before Pinocchio reads a file), :mod:`aik_pin.model.limits`
  (:class:`JointLimits`).
- :mod:`aik_pin.trajectories` — desired trajectories and the paper's presets; waypoints,
  recorded paths and streamed targets (:class:`~aik_pin.trajectories.Waypoints`,
  :class:`~aik_pin.trajectories.Recorded`, :class:`~aik_pin.trajectories.Stream`).
- The multi-task step: :mod:`aik_pin.kinematics` (:class:`Snapshot`: one Pinocchio pass,
  frames' placements, Jacobians and drifts), :mod:`aik_pin.tasks` (:class:`FrameTask`,
  :class:`PostureTask`, :class:`JointTask`, :class:`ComTask`), :mod:`aik_pin.limits`
  (configuration, velocity, acceleration and collision rows), :mod:`aik_pin.collision`
  (:class:`Obstacle`, the arm's collision geometry and its pairs), :mod:`aik_pin.ik` (the
  stack of tasks with their laws, the prioritized solve, :func:`solve`, the multi-task loop
  :func:`track_tasks`).
- :mod:`aik_pin.controllers` — the laws :class:`TIK`, :class:`SOSMIK`, :class:`CSOSMAIK`,
  :class:`CLIK`, each written once as a description (:mod:`aik_pin.controllers.law`), the
  registry of laws, the damped inverse, :mod:`aik_pin.controllers.analysis` (nominal
  closed-loop matrices and poles) and :mod:`aik_pin.controllers.tuning` (gains from a
  bandwidth).
- :mod:`aik_pin.uncertainty` — perturbations of the controller's model copy or the plant.
- :mod:`aik_pin.peers` — pink and mink run as laws (``law = "pink"``, ``"mink"``; the
  ``[peers]`` extra).
- :mod:`aik_pin.sim` — :class:`Tracker` (one control tick, :mod:`aik_pin.sim.tracker`), the
  closed loop's rate function (:mod:`aik_pin.sim.closed_loop`), the integrators
  (:mod:`aik_pin.sim.integrators`), plants (:mod:`aik_pin.sim.plant`), :func:`track`,
  metrics and result files.
- :mod:`aik_pin.plants` — dynamic plants under the IK: ``MuJoCoPlant`` (the ``[mujoco]``
  extra) and its joint servos.
- :mod:`aik_pin.experiment` — TOML experiment files; :mod:`aik_pin.cli` — ``aik-pin``.
- :mod:`aik_pin.sweep` — Monte Carlo studies on local processes or Dask; :func:`run_sweep`
  (also ``aik_pin.sweep.run_sweep``) runs one.
- :mod:`aik_pin.report` — ``aik-pin reproduce`` (the paper's experiments and the report);
  :mod:`aik_pin.plotting` — figures (colours in :mod:`aik_pin.style`);
  :mod:`aik_pin.viewer` — Meshcat playback; :mod:`aik_pin.bench` — ``aik-pin bench``.
- :mod:`aik_pin.checks` — numeric validators shared by every entry point;
  :mod:`aik_pin.errors` — the error classes (each an :class:`AikPinError` and the builtin
  it means); :mod:`aik_pin.files` — bounded reads of regular files only;
  :mod:`aik_pin.lifetime` — child processes that die with their parent.
- :mod:`aik_pin.extras` — the optional dependencies. ``import aik_pin`` and the IK need
  only the core ones; figures (``plot``: plotting, ``sweep.png``, ``aik-pin reproduce``),
  the viewer (``viewer``), Dask (``dask``), the compiled step (``fast``), MuJoCo
  (``mujoco``), waypoints and streams (``motion``) and ``aik-pin bench`` (``bench``)
  import theirs when they run, and without them raise :class:`MissingExtra` with the
  ``pip install "aik_pin[EXTRA]"`` command.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import limits, tasks, trajectories, uncertainty
from .collision import Obstacle
from .controllers import CLIK, CSOSMAIK, SOSMIK, TIK, Controller, DampedInverse
from .controllers.law import LawDescription, Term
from .controllers.registry import register_law
from .errors import (
    AikPinError,
    InvalidDynamics,
    InvalidExperiment,
    InvalidGain,
    InvalidInput,
    InvalidURDF,
    MissingExtra,
    NonFiniteCommand,
    ResultFileError,
    SolverFailure,
    UnknownName,
)
from .ik import TaskRun, solve, track_tasks
from .kinematics import Snapshot
from .model import robots
from .model.arm import Arm
from .model.limits import JointLimits
from .model.robots import load_arm
from .model.tasks import Task
from .sim import Command, KinematicPlant, Plant, Tracker, TrackingResult
from .sim.simulate import track
from .tasks import ComTask, FrameTask, JointTask, PostureTask

if TYPE_CHECKING:
    from . import sweep
    from .sweep import run_sweep

__version__ = "0.1.0"

#: Names imported on first use: the sweep loads experiment files and process pools, which
#: :func:`track` and :class:`Tracker` never need.
_LAZY = {"sweep": "aik_pin.sweep", "run_sweep": "aik_pin.sweep.api"}

__all__ = [
    "CLIK",
    "CSOSMAIK",
    "ComTask",
    "Command",
    "FrameTask",
    "JointTask",
    "PostureTask",
    "Snapshot",
    "TaskRun",
    "limits",
    "solve",
    "tasks",
    "SOSMIK",
    "TIK",
    "AikPinError",
    "Arm",
    "Controller",
    "DampedInverse",
    "InvalidDynamics",
    "InvalidExperiment",
    "InvalidGain",
    "InvalidInput",
    "InvalidURDF",
    "JointLimits",
    "KinematicPlant",
    "LawDescription",
    "MissingExtra",
    "NonFiniteCommand",
    "Obstacle",
    "Plant",
    "ResultFileError",
    "SolverFailure",
    "Task",
    "Term",
    "Tracker",
    "TrackingResult",
    "UnknownName",
    "load_arm",
    "register_law",
    "robots",
    "run_sweep",
    "sweep",
    "track",
    "track_tasks",
    "trajectories",
    "uncertainty",
]


def __getattr__(name: str) -> Any:
    """``aik_pin.sweep`` (the package) and ``aik_pin.run_sweep``, imported on first use."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(_LAZY[name])
    value = module if name == "sweep" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})

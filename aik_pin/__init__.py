"""aik_pin: URDF-driven inverse kinematics on Pinocchio that stays accurate under a wrong model.

Where things live:

- :mod:`aik_pin.model.arm` — :class:`Arm` (model, frame, task, kinematics);
  :mod:`aik_pin.model.tasks` — task maps;
  :mod:`aik_pin.model.robots` — :func:`load_arm` and built-ins;
  :mod:`aik_pin.model.urdfgen` — generated URDFs.
- :mod:`aik_pin.trajectories` — desired trajectories and the paper's presets.
- :mod:`aik_pin.controllers` — :class:`TIK`, :class:`SOSMIK`, :class:`CSOSMAIK`, :class:`CLIK`.
- :mod:`aik_pin.uncertainty` — perturbations of the controller's model copy or the plant.
- :mod:`aik_pin.sim.simulate` — :func:`track`; its step loops :mod:`aik_pin.sim.loop`
  (semi-implicit Euler) and :mod:`aik_pin.sim.loop_rk4` (RK4); :mod:`aik_pin.sim.metrics`;
  :mod:`aik_pin.sim.results`.
- :mod:`aik_pin.controllers.analysis` — nominal closed-loop matrices and poles;
  :mod:`aik_pin.controllers.tuning` — gains with matched poles.
- :mod:`aik_pin.experiment` — TOML experiment files; :mod:`aik_pin.cli` — ``aik-pin``.
- :mod:`aik_pin.sweep` — :func:`sweep`, Monte Carlo studies on local processes or Dask.
- :mod:`aik_pin.report` — ``aik-pin reproduce`` (the paper's experiments and the report);
  :mod:`aik_pin.plotting` — figures; :mod:`aik_pin.viewer` — Meshcat playback;
  :mod:`aik_pin.model.urdf_check` — structural URDF checks before Pinocchio reads a file.
"""

from . import trajectories, uncertainty
from .controllers import CLIK, CSOSMAIK, SOSMIK, TIK, Controller, DampedInverse
from .errors import (
    AikPinError,
    InvalidExperiment,
    InvalidGain,
    InvalidInput,
    InvalidURDF,
    ResultFileError,
    UnknownName,
)
from .model import robots
from .model.arm import Arm
from .model.robots import load_arm
from .model.tasks import Task
from .sim.results import TrackingResult
from .sim.simulate import track
from .sweep import sweep

__version__ = "0.1.0"

__all__ = [
    "CLIK",
    "CSOSMAIK",
    "SOSMIK",
    "TIK",
    "AikPinError",
    "Arm",
    "Controller",
    "DampedInverse",
    "InvalidExperiment",
    "InvalidGain",
    "InvalidInput",
    "InvalidURDF",
    "ResultFileError",
    "Task",
    "TrackingResult",
    "UnknownName",
    "load_arm",
    "robots",
    "sweep",
    "track",
    "trajectories",
    "uncertainty",
]

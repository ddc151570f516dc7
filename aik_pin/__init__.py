"""aik_pin: URDF-driven inverse kinematics on Pinocchio that stays accurate under a wrong model.

Where things live:

- :mod:`aik_pin.arm` — :class:`Arm` (model, frame, task, kinematics);
  :mod:`aik_pin.tasks` — task maps; :mod:`aik_pin.robots` — :func:`load_arm` and built-ins;
  :mod:`aik_pin.urdfgen` — generated URDFs.
- :mod:`aik_pin.trajectories` — desired trajectories and the paper's presets.
- :mod:`aik_pin.controllers` — :class:`TIK`, :class:`SOSMIK`, :class:`CSOSMAIK`, :class:`CLIK`.
- :mod:`aik_pin.uncertainty` — perturbations of the controller's model copy or the plant.
- :mod:`aik_pin.simulate` — :func:`track`; its step loops :mod:`aik_pin.loop`
  (semi-implicit Euler) and :mod:`aik_pin.loop_rk4` (RK4); :mod:`aik_pin.metrics`;
  :mod:`aik_pin.results`.
- :mod:`aik_pin.analysis` — nominal closed-loop matrices and poles;
  :mod:`aik_pin.tuning` — gains with matched poles.
- :mod:`aik_pin.experiment` — TOML experiment files; :mod:`aik_pin.cli` — ``aik-pin``.
- :mod:`aik_pin.report` — ``aik-pin reproduce`` (the paper's experiments and the report);
  :mod:`aik_pin.plotting` — figures; :mod:`aik_pin.viewer` — Meshcat playback;
  :mod:`aik_pin.urdf_check` — structural URDF checks before Pinocchio reads a file.
"""

from . import robots, trajectories, uncertainty
from .arm import Arm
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
from .results import TrackingResult
from .robots import load_arm
from .simulate import track
from .tasks import Task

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
    "track",
    "trajectories",
    "uncertainty",
]

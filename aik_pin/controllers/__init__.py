"""Inverse-kinematics laws: one module per law, a shared base and damped inverse."""

from .base import Controller
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .limited import LimitedInverse
from .linalg import DampedInverse
from .sosmik import SOSMIK
from .tik import TIK

__all__ = ["CLIK", "CSOSMAIK", "SOSMIK", "TIK", "Controller", "DampedInverse", "LimitedInverse"]

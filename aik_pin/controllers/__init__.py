"""Inverse-kinematics laws: one module per law, their description, registry and analysis."""

from .base import Controller, LawKernel
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .law import LawDescription, Term
from .limited import LimitedInverse
from .linalg import DampedInverse
from .registry import LAWS, law_class, law_title, register_law, registered_laws
from .sosmik import SOSMIK
from .tik import TIK

__all__ = [
    "CLIK",
    "CSOSMAIK",
    "LAWS",
    "SOSMIK",
    "TIK",
    "Controller",
    "DampedInverse",
    "LawDescription",
    "LawKernel",
    "LimitedInverse",
    "Term",
    "law_class",
    "law_title",
    "register_law",
    "registered_laws",
]

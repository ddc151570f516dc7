"""Experiment files: TOML loading (:mod:`.loader`), key checks (:mod:`.schema`) and the
``[trajectory]`` builders (:mod:`.trajectory`)."""

from .loader import (
    Experiment,
    build_arm,
    build_controller,
    build_trajectory,
    initial_configuration,
    load_experiment,
    result_stem,
    run_experiment,
    with_simulation,
)

__all__ = [
    "Experiment",
    "build_arm",
    "build_controller",
    "build_trajectory",
    "initial_configuration",
    "load_experiment",
    "result_stem",
    "run_experiment",
    "with_simulation",
]

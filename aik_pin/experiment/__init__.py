"""Experiment files: TOML loading (:mod:`.loader`), key checks (:mod:`.schema`), the
``[trajectory]`` builders (:mod:`.trajectory`), the ``[sweep]`` table (:mod:`.sweep_table`)
and the ``[[task]]`` tables of multi-task files (:mod:`.tasks`)."""

from .loader import (
    Experiment,
    build_arm,
    build_controller,
    build_trajectory,
    experiment_from_data,
    initial_configuration,
    load_experiment,
    result_stem,
    run_experiment,
    run_task_experiment,
    with_simulation,
)

__all__ = [
    "Experiment",
    "build_arm",
    "build_controller",
    "build_trajectory",
    "experiment_from_data",
    "initial_configuration",
    "load_experiment",
    "result_stem",
    "run_experiment",
    "run_task_experiment",
    "with_simulation",
]

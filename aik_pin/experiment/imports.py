"""The ``imports`` key of experiment files: modules to import before any name is looked up.

``imports = ["my_laws", "lab.tasks"]`` names Python modules that register what the file
uses by name (a law through :func:`aik_pin.register_law`, or any other registry read at
call time). They are imported before the file's tables are checked, with the experiment
file's folder first on ``sys.path`` for the import, so ``my_laws.py`` next to the TOML file
works; sweep workers import them too before running a batch
(:meth:`aik_pin.sweep.sampling.SweepPlan.import_modules`).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import InvalidExperiment

KEY = "imports"


def module_names(value: Any, where: str) -> tuple[str, ...]:
    """The ``imports`` list checked: dotted module names (``a.b``), as a tuple.

    Raises:
        InvalidExperiment: Not a list of strings, or a string that is not a module name.
    """
    if not isinstance(value, list):
        raise InvalidExperiment(
            f'{where}: expected {KEY} to be a list of module names, e.g. {KEY} = ["my_laws"]'
        )
    for name in value:
        if not isinstance(name, str) or not all(p.isidentifier() for p in name.split(".")):
            raise InvalidExperiment(
                f"{where}: {KEY}: expected module names such as my_laws or lab.laws, got {name!r}"
            )
    return tuple(value)


def import_modules(names: Sequence[str], folder: str | Path | None, where: str) -> None:
    """Import each module of ``names``, with ``folder`` first on ``sys.path`` meanwhile.

    A module imported before is not run again. ``folder`` is left on ``sys.path`` only if
    it was there already.

    Args:
        names: Module names, as :func:`module_names` returns them.
        folder: The experiment file's folder, or ``None`` (text: the current folder).
        where: The file, for messages.

    Raises:
        InvalidExperiment: A module fails to import (named, with the exception, in one line).
    """
    names = [name for name in names if name not in sys.modules]
    if not names:
        return
    entry = str(Path(folder if folder is not None else Path.cwd()).absolute())
    added = entry not in sys.path
    if added:
        sys.path.insert(0, entry)
    try:
        importlib.invalidate_caches()  # a module written since the last import is found
        for name in names:
            try:
                importlib.import_module(name)
            except Exception as exc:  # noqa: BLE001 - whatever the user's module raises
                reason = " ".join(f"{type(exc).__name__}: {exc}".split())
                raise InvalidExperiment(
                    f"{where}: {KEY}: cannot import {name!r} (looked in {entry} and sys.path): "
                    f"{reason}"
                ) from None
    finally:
        if added and entry in sys.path:
            sys.path.remove(entry)

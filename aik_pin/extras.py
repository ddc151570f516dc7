"""Optional dependencies: each is imported where its feature runs, never by ``import aik_pin``.

The core (the arms, the laws, :func:`aik_pin.track`, :class:`aik_pin.Tracker`, experiment
files) needs only the packages of ``pip install aik_pin``. Each feature below needs an
extra, ``pip install "aik_pin[EXTRA]"``:

- ``plot`` (matplotlib): every figure (:mod:`aik_pin.plotting`, a sweep's ``sweep.png``,
  ``aik-pin reproduce``, the benchmark's figures);
- ``viewer`` (meshcat): ``aik-pin view`` and :mod:`aik_pin.viewer`;
- ``dask`` (distributed): a sweep on a Dask cluster (``--scheduler``);
- ``fast`` (numba): the compiled step; without it the readable path runs;
- ``mujoco`` (mujoco): the MuJoCo plant;
- ``motion`` (ruckig): :class:`~aik_pin.trajectories.Waypoints` and
  :class:`~aik_pin.trajectories.Stream` (jerk-limited motions);
- ``peers`` (pin-pink, mink): the laws ``pink`` and ``mink`` (:mod:`aik_pin.peers`);
- ``bench`` (pin-pink and the measuring tools): ``aik-pin bench``.

:func:`require` imports a module or raises :class:`~aik_pin.errors.MissingExtra` naming the
feature and the install command; :func:`installed` only asks.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from .errors import MissingExtra


def install_command(extra: str) -> str:
    """The command that installs ``extra``, e.g. ``pip install "aik_pin[plot]"``."""
    return f'pip install "aik_pin[{extra}]"'


def require(module: str, extra: str, feature: str) -> ModuleType:
    """Import ``module`` for ``feature``, or raise :class:`MissingExtra`.

    Args:
        module: The module to import, e.g. ``"matplotlib.pyplot"``.
        extra: The extra that installs it, e.g. ``"plot"``.
        feature: What needs it, as a noun phrase: ``"the sweep's figure"``.

    Raises:
        MissingExtra: The module (or one it imports) cannot be imported; the message names
            the feature, the package and the install command.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        package = module.partition(".")[0]
        raise MissingExtra(
            f"{feature} needs the {package} package; install it with: {install_command(extra)}"
        ) from None


def installed(module: str) -> bool:
    """Whether ``module`` can be found, without importing it (a top-level name is cheap)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False

"""Where aik_pin finds the files it ships, and the source checkout it writes into.

A source checkout (``pip install -e .``, or ``PYTHONPATH`` on a clone) keeps ``urdf/`` (the
generated arms) and ``examples/`` (the experiment files and scripts) at its top level,
beside ``aik_pin/``. A wheel carries the same folders inside the package, as
``aik_pin/urdf`` and ``aik_pin/examples`` (``[tool.setuptools.package-dir]`` in
pyproject.toml). Every reader asks :func:`shipped` instead of walking up from its own file.

``docs/`` is not shipped: what writes into it (``aik-pin reproduce --update-docs``,
``python -m aik_pin.viewer docs``, ``aik-pin bench --write-docs``) asks :func:`docs_dir`,
which refuses with :class:`NeedsCheckout` when aik_pin runs from an installed wheel.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import AikPinError
from .files import read_text

#: The folder of the imported ``aik_pin`` package.
PACKAGE = Path(__file__).resolve().parent
#: The folders a wheel carries inside the package; a checkout keeps them at its top level.
SHIPPED = ("urdf", "examples")


class NeedsCheckout(AikPinError, FileNotFoundError):
    """A command writes into a source checkout (its ``docs/`` or ``urdf/``), and this
    aik_pin was installed from a wheel; the message says what to pass or run instead."""


def checkout() -> Path | None:
    """The source checkout this aik_pin is imported from, or ``None`` (an installed wheel).

    A checkout is the folder above the package when it holds the ``pyproject.toml`` of the
    project ``aik_pin``.
    """
    root = PACKAGE.parent
    project = root / "pyproject.toml"
    if not project.is_file():
        return None
    try:
        name = tomllib.loads(read_text(project, "project file"))["project"]["name"]
    except (AikPinError, tomllib.TOMLDecodeError, KeyError, TypeError):
        return None
    return root if name == "aik_pin" else None


def shipped(name: str) -> Path:
    """The shipped folder ``name`` (``"urdf"`` or ``"examples"``): the checkout's own at
    its top level, else the copy inside the installed package."""
    if name not in SHIPPED:
        raise ValueError(f"expected one of {SHIPPED}, got {name!r}")
    root = checkout()
    return (root if root is not None else PACKAGE) / name


def examples_dir() -> Path:
    """The folder of the example experiment files and scripts."""
    return shipped("examples")


def urdf_dir() -> Path:
    """The folder of the generated URDFs (``three_link.urdf``, ...)."""
    return shipped("urdf")


def in_checkout(name: str, command: str, instead: str = "") -> Path:
    """The checkout's top-level folder ``name`` that ``command`` writes into.

    Args:
        name: ``"docs"`` or ``"urdf"``.
        command: The command, for the message (``aik-pin bench --write-docs``).
        instead: What the command takes instead of a checkout (``pass --docs-dir DIR``).

    Raises:
        NeedsCheckout: aik_pin is not imported from a source checkout with that folder.
    """
    root = checkout()
    if root is not None and (root / name).is_dir():
        return root / name
    alternative = f", or {instead}" if instead else ""
    raise NeedsCheckout(
        f"{command} writes into {name}/ of a source checkout of aik_pin, and this aik_pin is "
        f"installed at {PACKAGE}; run it from a clone installed with `pip install -e .`"
        f"{alternative}"
    )


def docs_dir(command: str, instead: str = "") -> Path:
    """The checkout's ``docs/`` that ``command`` writes into; see :func:`in_checkout`."""
    return in_checkout("docs", command, instead)

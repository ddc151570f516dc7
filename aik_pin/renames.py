"""Old names of the public API, kept working for now with a :class:`DeprecationWarning`.

Each name has one meaning (``docs/DESIGN.md``, "Names"); the old names that had several
are accepted as follows, each declared once, where the new name is defined:

- keyword arguments, by :func:`renamed_keywords` on the function or class:
  ``Controller(damping=)`` -> ``inverse=``, ``LimitedInverse(limits=, damping=)`` ->
  ``joint_limits=, inverse=``, ``track(limits=)`` and ``Tracker(limits=)`` ->
  ``joint_limits=``, ``TrackingResult(damping=, limits=)`` -> ``damping_factor=,
  limit_report=``, ``MuJoCoPlant(damping=)`` and ``DynamicEdits(damping=)`` ->
  ``joint_damping=``, ``Experiment(limits=)`` -> ``joint_limits=``;
- attributes, by a :class:`RenamedAttribute` on the class: ``Controller.damping`` ->
  ``inverse``, ``LimitedInverse.limits``/``.damping`` -> ``joint_limits``/``inverse``,
  ``Tracker.limits`` -> ``joint_limits``, ``TrackingResult.damping``/``.limits`` ->
  ``damping_factor``/``limit_report``, ``DynamicEdits.damping`` -> ``joint_damping``,
  ``Experiment.limits`` -> ``joint_limits``; ``Command.damping`` -> ``damping_factor`` is a
  property (a named tuple takes no descriptors that a type checker accepts);
- the argument order ``Tracker(arm, controller, trajectory)`` -> ``Tracker(arm,
  trajectory, controller)``, told apart by type in ``Tracker.__init__``;
- methods, by :func:`renamed_method`: ``DampedInverse.damping(jac)`` ->
  ``damping_factor(jac)``, ``Controller._set_gains`` -> ``set_gains``,
  ``Controller._option`` -> ``check_option``; ``SlidingSurfaceLaw._set_form(form)`` ->
  its constructor's ``form=``.

The warning points at the first caller outside aik_pin, so that Python shows it there.
Files on disk keep their keys (see ``docs/DESIGN.md``).
"""

from __future__ import annotations

import functools
import os
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any, TypeVar

#: aik_pin's own folder: frames inside it are skipped when the warning names its caller.
_PACKAGE = str(Path(__file__).resolve().parent) + os.sep

T = TypeVar("T")


def warn_deprecated(message: str) -> None:
    """A :class:`DeprecationWarning` attributed to the first caller outside aik_pin."""
    frame: FrameType | None = sys._getframe(0)
    level = 1  # warnings.warn's stacklevel of this frame
    while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, DeprecationWarning, stacklevel=level)


def warn_renamed(old: str, new: str) -> None:
    """Warn that ``old`` is deprecated in favour of ``new`` (both as the user writes them)."""
    warn_deprecated(f"{old} is deprecated; use {new}")


def renamed_keywords(**renames: str) -> Callable[[T], T]:
    """Accept old keyword names (``old="new"``) of a function, or of a class's constructor.

    A call with an old name warns and passes the value under the new one; giving both
    is a :class:`TypeError`, as a duplicated argument is.
    """

    def decorate(target: T) -> T:
        function: Callable[..., Any] = (
            target.__init__ if isinstance(target, type) else target  # type: ignore[misc,assignment]
        )
        name = target.__name__ if isinstance(target, type) else function.__name__  # type: ignore[attr-defined]

        @functools.wraps(function)
        def call(*args: Any, **kwargs: Any) -> Any:
            shown = type(args[0]).__name__ if isinstance(target, type) and args else name
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{shown}() got both {old}= and {new}=; give {new}=")
                    warn_renamed(f"{shown}({old}=...)", f"{shown}({new}=...)")
                    kwargs[new] = kwargs.pop(old)
            return function(*args, **kwargs)

        if isinstance(target, type):
            target.__init__ = call  # type: ignore[misc]
            return target
        return call  # type: ignore[return-value]

    return decorate


class RenamedAttribute:
    """A class attribute that reads (and sets) attribute ``new`` under its old name ``old``,
    with a warning."""

    def __init__(self, old: str, new: str):
        self.old, self.new = old, new

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        where = type(obj).__name__
        warn_renamed(f"{where}.{self.old}", f"{where}.{self.new}")
        return getattr(obj, self.new)

    def __set__(self, obj: Any, value: Any) -> None:
        where = type(obj).__name__
        warn_renamed(f"{where}.{self.old}", f"{where}.{self.new}")
        setattr(obj, self.new, value)


def renamed_method(old: str, new: str) -> Callable[..., Any]:
    """A method ``old`` that warns and calls method ``new`` with the same arguments."""

    def method(self: Any, *args: Any, **kwargs: Any) -> Any:
        warn_renamed(f"{type(self).__name__}.{old}()", f"{type(self).__name__}.{new}()")
        return getattr(self, new)(*args, **kwargs)

    method.__name__ = old
    method.__doc__ = f"Deprecated name of :meth:`{new}`."
    return method

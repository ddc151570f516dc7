"""The controller abstraction shared by every inverse-kinematics law.

A law maps the reference, the measured task state and the controller's own kinematics to a
joint command. Acceleration-level laws (``order = 2``) return ``qddot``; velocity-level laws
(``order = 1``) return ``qdot``. Each law only forms a *task-space* command; this base class
inverts it with the shared :class:`~aik_pin.controllers.linalg.DampedInverse` and adds a
null-space posture term for redundant tasks:

- order 2: ``qddot = J^# (a - Jdot qdot) + N (-K_n (q - q_rest) - D_n qdot)`` with
  ``D_n = 2 sqrt(K_n)`` (critical damping of the posture, [1/s])
- order 1: ``qdot = J^# u + N (-K_n (q - q_rest))``

(:meth:`Controller.posture` is the bracket, the one place it is written.)

``J^#`` is ``J^-1`` for square tasks away from singularities, so the laws are exactly the
paper's there.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..checks import nonnegative_number
from ..errors import InvalidGain, InvalidInput
from ..renames import RenamedAttribute, renamed_keywords, renamed_method
from .gains import check_bandwidth, check_gain, gain_vector
from .law import LawDescription
from .linalg import DampedInverse

#: Signals of the step matrix, in the order of :attr:`LawKernel.signals` (then the states).
#: ``ff`` is the feedforward: ``xddot_d - Jdot qdot`` (order 2) or ``xdot_d`` (order 1).
KERNEL_SIGNALS = ("e", "edot", "ff")


@dataclass(frozen=True)
class LawKernel:
    """A law's step as one matrix-vector product, built from its :class:`LawDescription`.

    ``y = L z`` with ``z = [e, edot, ff, states...]`` (:attr:`signals`, blocks of length m)
    and ``y = [rhs, h * state rates...]`` (:attr:`out`): the right-hand side that the
    inverse maps to joints (``J qddot = rhs`` or ``J qdot = rhs``), then the state rates
    scaled by the step ``h`` the kernel was built for (``h = 1`` gives the rates).

    The robust term is the one nonlinearity: ``rhs += robust_gain * sign(y[robust])``.

    Attributes:
        matrix: ``L``, shape ((1 + S) m, (3 + S) m) for S states.
        signals: ``z``, shape ((3 + S) m,); the caller writes the first three blocks.
        out: ``y``, shape ((1 + S) m,).
        robust_gain: Gain of the sign term, shape (m,), or ``None``.
        robust: Slice of ``out`` whose sign the robust term takes.
    """

    matrix: np.ndarray
    signals: np.ndarray
    out: np.ndarray
    robust_gain: np.ndarray | None
    robust: slice


@renamed_keywords(damping="inverse")
class Controller(ABC):
    """Base class of the laws.

    A law is a subclass that sets ``law`` (its registry key), ``title`` (how figures name
    it), ``gain_names`` and ``option_values``; its constructor passes its keyword options
    through :meth:`check_option` to attributes of the same names, its gains to
    :meth:`set_gains` and the remaining keywords to this class; and it writes its structure
    once in :meth:`describe`, as a :class:`~aik_pin.controllers.law.LawDescription` of
    terms. Its :attr:`order` and :attr:`state_names` are read from that description; a
    class that still declares them is checked against it when it binds (:meth:`bind`).
    :meth:`matched_gains` is optional.
    Everything else (the readable command, the step matrix, the nominal closed loop, gains
    from a bandwidth) is derived here or in :mod:`aik_pin.controllers.analysis`;
    :func:`~aik_pin.controllers.registry.register_law` makes the law known to experiment
    files.

    Args:
        inverse: Damped inverse used for ``J``; the default damps only near singularities.
        posture_gain: Null-space stiffness ``K_n`` [1/s^2] (order 2) or [1/s] (order 1).
    """

    law: ClassVar[str] = ""
    title: ClassVar[str] = ""
    gain_names: ClassVar[tuple[str, ...]] = ()
    #: Keyword options and their allowed values, e.g. ``{"form": ("proof", "printed")}``.
    option_values: ClassVar[dict[str, tuple[str, ...]]] = {}

    #: Deprecated name of :attr:`inverse`.
    damping = RenamedAttribute("damping", "inverse")

    def __init__(self, *, inverse: DampedInverse | None = None, posture_gain: float = 10.0):
        gain = nonnegative_number(posture_gain, "posture_gain", InvalidGain)
        if inverse is not None and not isinstance(inverse, DampedInverse):
            raise InvalidInput(
                f"expected inverse to be a DampedInverse, got {type(inverse).__name__}"
            )
        self.inverse = inverse if inverse is not None else DampedInverse()
        self.posture_gain = gain
        self.posture_damping = 2.0 * math.sqrt(gain)  # D_n [1/s]
        self.dim = 0
        self.states: dict[str, np.ndarray] = {}
        self._raw_gains: dict[str, Any] = {}
        self._zero_ok: tuple[str, ...] = ()
        self.gains: dict[str, np.ndarray] = {}
        self.description: LawDescription | None = None
        self._rates: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ structure
    @property
    def order(self) -> int:
        """2: the law commands ``qddot``; 1: it commands ``qdot`` (its description's order)."""
        return self.structure().order

    @property
    def state_names(self) -> tuple[str, ...]:
        """The law's states, in the order they are stored (its description's states)."""
        return self.structure().states

    def structure(self) -> LawDescription:
        """The bound description, or before :meth:`bind` the one for the gains' dimension
        (:attr:`gain_dim`): where :attr:`order` and :attr:`state_names` come from.

        Raises:
            InvalidInput: The class declares an ``order`` or ``state_names`` that its
                description contradicts.
        """
        if self.description is not None:
            return self.description
        return self._checked(self.describe_for(self.gain_dim))

    def _checked(self, description: LawDescription) -> LawDescription:
        """``description``, once any ``order`` or ``state_names`` the class declares agrees
        with it (such a class attribute hides the derived property, so it must)."""
        for name, described in (("order", description.order), ("state_names", description.states)):
            declared = getattr(type(self), name)
            if isinstance(declared, property):
                continue
            if (tuple(declared) if isinstance(declared, list) else declared) != described:
                who = (
                    f"law {self.law!r} ({type(self).__name__})" if self.law else type(self).__name__
                )
                raise InvalidInput(
                    f"{who} declares {name} = {declared!r} but its describe() gives "
                    f"{name} = {described!r}; drop the class's {name}: it comes from describe()"
                )
        return description

    # ------------------------------------------------------------------ set-up
    def set_gains(self, zero_ok: tuple[str, ...] = (), **gains: Any) -> None:
        """Check and keep the law's gains, by name (those of :attr:`gain_names`).

        Each gain is a positive finite number or a vector of them, one per task axis; its
        length is checked against the task in :meth:`bind`. They reach :meth:`describe`
        as vectors of shape (m,).

        Args:
            zero_ok: Names of the gains that may also be 0 (e.g. SOSMIK's ``Kr``).
            **gains: The gains, e.g. ``Kp=400.0, Kd=[40.0, 40.0]``.

        Raises:
            InvalidGain: A gain is not positive (or 0 where allowed), or not finite.
        """
        for name, value in gains.items():
            check_gain(value, name, allow_zero=name in zero_ok)
        self._raw_gains = dict(gains)
        self._zero_ok = tuple(zero_ok)

    _set_gains = renamed_method("_set_gains", "set_gains")

    @property
    def gain_dim(self) -> int:
        """Smallest task dimension the gains allow: the length of the vector gains, else 1."""
        return max([1, *(np.size(v) for v in self._raw_gains.values() if np.ndim(v) == 1)])

    def gains_for(self, dim: int) -> dict[str, np.ndarray]:
        """The gains as vectors of shape (dim,), without binding (nothing is changed).

        Raises:
            InvalidGain: A gain vector does not have ``dim`` entries.
        """
        return {
            name: gain_vector(value, int(dim), name, allow_zero=name in self._zero_ok)
            for name, value in self._raw_gains.items()
        }

    def bind(self, dim: int) -> None:
        """Fix the task dimension, validate gain shapes and reset the states.

        Raises:
            InvalidGain: A gain vector does not have ``dim`` entries.
            InvalidInput: The class declares an ``order`` or ``state_names`` that
                :meth:`describe` contradicts.
        """
        gains = self.gains_for(dim)
        description = self._checked(self.describe(gains))
        self.dim, self.gains, self.description = int(dim), gains, description
        self.reset()

    def reset(self, **initial: np.ndarray) -> None:
        """Zero every internal state, or set those given by name (shape (m,) each)."""
        if self.dim == 0:
            raise InvalidInput("bind(dim) the controller to a task before reset()")
        unknown = set(initial) - set(self.state_names)
        if unknown:
            raise InvalidInput(
                f"unknown controller state {sorted(unknown)}; {self.law} has {self.state_names}"
            )
        self.states = {}
        for name in self.state_names:
            value = np.zeros(self.dim) if name not in initial else np.array(initial[name], float)
            if value.shape != (self.dim,) or not np.all(np.isfinite(value)):
                raise InvalidInput(f"expected finite state {name} of shape ({self.dim},)")
            self.states[name] = value
        self._rates = {name: np.zeros(self.dim) for name in self.state_names}

    def describe_for(self, dim: int) -> LawDescription:
        """The law's description for a task of dimension ``dim``, without binding."""
        return self.describe(self.gains_for(dim))

    def check_option(self, name: str, value: str) -> str:
        """A keyword option checked against :attr:`option_values` (returned as it is).

        Raises:
            InvalidInput: ``value`` is not one of ``option_values[name]``.
        """
        allowed = self.option_values[name]
        if value not in allowed:
            raise InvalidInput(f"unknown {name} {value!r}; expected one of: {', '.join(allowed)}")
        return value

    _option = renamed_method("_option", "check_option")

    def options(self) -> dict[str, Any]:
        """Law name, gains and options, JSON-serialisable (recorded in results).

        The options are the attributes named by :attr:`option_values`. The damped inverse's
        settings are recorded under the key ``"damping"``, the key of result files.
        """
        return {
            "law": self.law,
            "gains": {k: np.asarray(v, dtype=float).tolist() for k, v in self._raw_gains.items()},
            "damping": {
                "threshold": self.inverse.threshold,
                "max_damping": self.inverse.max_damping,
            },
            "posture_gain": self.posture_gain,
            **{name: getattr(self, name) for name in self.option_values if hasattr(self, name)},
        }

    # ------------------------------------------------------------------ the law
    @abstractmethod
    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        """The law's structure with per-axis ``gains`` (each shape (m,)): the one place
        where its terms, signs and state rates are written."""

    @classmethod
    def matched_gains(cls, bandwidth: float) -> dict[str, float]:
        """Gains that put every nominal closed-loop pole at ``-bandwidth`` [1/s]."""
        raise NotImplementedError(f"{cls.__name__} has no rule for gains from a bandwidth")

    @classmethod
    def matched(cls, bandwidth: float, **options: Any) -> Controller:
        """The law with :meth:`matched_gains`; ``options`` go to the constructor.

        Raises:
            InvalidGain: ``bandwidth`` is not a positive finite number, or outside the range
                the law allows.
        """
        omega = check_bandwidth(bandwidth)
        law: Any = cls  # a concrete law, whose constructor takes its gains
        return law(**cls.matched_gains(omega), **options)

    def _bound_description(self) -> LawDescription:
        if self.description is None:
            raise InvalidInput(
                f"bind(dim) the {self.law or type(self).__name__} controller to a task first"
            )
        return self.description

    def task_command(
        self, e: np.ndarray, edot: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
    ) -> np.ndarray:
        """Task-space command: acceleration ``a`` (order 2) or velocity ``u`` (order 1).

        Evaluates :meth:`describe`'s terms at the current states and keeps the state rates
        for :meth:`advance`.

        Args:
            e: Task error ``x_d - x_e``, shape (m,).
            edot: Task velocity error ``xdot_d - xdot_e``, shape (m,).
            xdot_d: Desired task velocity, shape (m,).
            xddot_d: Desired task acceleration, shape (m,).
        """
        law = self._bound_description()
        self._rates = law.state_rates(e, edot, self.states)
        ff = xddot_d if law.order == 2 else xdot_d
        return law.command_value(ff, e, edot, self.states, self._rates)

    def advance(self, e: np.ndarray, edot: np.ndarray, dt: float) -> None:
        """Integrate the states over one step ``dt`` [s] (explicit Euler) with the rates of
        the last :meth:`task_command` (zero right after :meth:`reset`).

        ``e`` and ``edot`` are accepted for symmetry with :meth:`task_command`; the rates
        were formed there, so the states and the plant share one step.
        """
        for name, rate in self._rates.items():
            self.states[name] += dt * rate

    def kernel(self, dt: float) -> LawKernel:
        """:class:`LawKernel` for a step ``dt`` [s] from the bound description and states."""
        law = self._bound_description()
        m = self.dim
        matrix = law.matrix()
        matrix[m:] *= dt
        signals = np.zeros(matrix.shape[1])
        for i, state in enumerate(self.state_names):
            signals[(3 + i) * m : (4 + i) * m] = self.states[state]
        gain, rows = None, slice(0, 0)
        if law.robust is not None:
            i = self.state_names.index(law.robust[0])
            gain, rows = np.array(law.robust[1]), slice((1 + i) * m, (2 + i) * m)
        return LawKernel(matrix, signals, np.zeros(matrix.shape[0]), gain, rows)

    def command(
        self,
        e: np.ndarray,
        edot: np.ndarray,
        xdot_d: np.ndarray,
        xddot_d: np.ndarray,
        jac: np.ndarray,
        drift: np.ndarray,
        q_offset: np.ndarray | None = None,
        qdot: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float]:
        """Joint command from the errors and the controller's kinematics.

        Args:
            e: Task error, shape (m,).
            edot: Task velocity error, shape (m,).
            xdot_d: Desired task velocity, shape (m,).
            xddot_d: Desired task acceleration, shape (m,).
            jac: Controller's task Jacobian ``J``, shape (m, nv).
            drift: Controller's ``Jdot qdot``, shape (m,) (unused by order-1 laws).
            q_offset: ``q (-) q_rest`` for the null-space posture term, shape (nv,).
            qdot: Joint velocity, shape (nv,), for the posture damping.

        Returns:
            ``qddot`` (order 2) or ``qdot`` (order 1), shape (nv,), and the damping factor
            ``lambda`` used (0: an exact solve).
        """
        u = self.task_command(e, edot, xdot_d, xddot_d)
        posture = None
        if q_offset is not None and jac.shape[0] < jac.shape[1]:
            posture = self.posture(q_offset, qdot)
        rhs = u - drift if self.order == 2 else u
        return self.inverse.solve(jac, rhs, posture)

    def posture(
        self,
        q_offset: np.ndarray,
        qdot: np.ndarray | None = None,
        *,
        out: np.ndarray | None = None,
        work: np.ndarray | None = None,
    ) -> np.ndarray:
        """Null-space posture term before projection, shape (nv,).

        ``-K_n q_offset - D_n qdot`` with ``D_n = 2 sqrt(K_n)`` (order 2, [rad/s^2]) or
        ``-K_n q_offset`` (order 1, or without ``qdot``; [rad/s]).

        Args:
            q_offset: ``q (-) q_rest``, shape (nv,).
            qdot: Joint velocity, shape (nv,), for the posture damping of order-2 laws.
            out: Buffer for the result (may be ``q_offset`` itself), for the step loops.
            work: Scratch buffer of shape (nv,), so that no array is allocated.
        """
        from .posture import posture_into  # the compiled step's too

        damped = self.order == 2 and qdot is not None
        out = np.empty_like(q_offset) if out is None else out
        work = np.empty_like(q_offset) if work is None and damped else work
        posture_into(q_offset, qdot, self.posture_gain, self.posture_damping, damped, out, work)
        return out

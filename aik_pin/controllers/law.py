"""One description per law: its continuous-time structure, stated once.

Every law in aik_pin forms a task-space command that is linear in a few signals, plus at
most one nonlinear robust term:

- the signals are the task error ``e = x_d - x``, its rate ``edot`` and the law's own
  states (an integral, a sliding surface, an adaptive estimate), each of shape (m,);
- the command is ``ff + sum(gain * signal) [+ robust]``, where the feedforward ``ff`` is
  the desired acceleration (order 2: the inverse then solves ``J qddot = command - Jdot
  qdot``) or the desired velocity (order 1: ``J qdot = command``);
- each state's rate is ``sum(gain * signal)``;
- the robust term, if any, is ``gain * sign(rate of one state)`` (SOSMIK's ``Kr sign(sdot)``).

A law writes this once, as a :class:`LawDescription`, in its ``describe`` method. The
readable per-step command (:meth:`LawDescription.command`), the step loop's matrix
(:meth:`LawDescription.matrix`) and the nominal closed-loop matrix of
:mod:`aik_pin.controllers.analysis` are all derived from it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInput

#: The signals every law may read besides its states, in the order of the step matrix.
SIGNALS = ("e", "edot")


def _frozen(value: object, dim: int) -> np.ndarray:
    arr = np.array(np.broadcast_to(np.asarray(value, dtype=float), (dim,)))
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Term:
    """``gain * signal``, per task axis.

    Attributes:
        signal: ``"e"``, ``"edot"`` or the name of one of the law's states.
        gain: Per-axis gain, shape (m,).
    """

    signal: str
    gain: np.ndarray


@dataclass(frozen=True)
class LawDescription:
    """The continuous-time structure of a law bound to an ``m``-dimensional task.

    Attributes:
        order: 2 for an acceleration-level law (returns ``qddot``), 1 for a velocity-level
            one (returns ``qdot``).
        dim: Task dimension ``m``.
        command: Terms of the task command beyond the feedforward.
        states: Names of the law's states, in the order they are stored.
        rates: For each state (same order as ``states``), the terms of its rate.
        robust: ``(state, gain)`` for a term ``gain * sign(rate of state)`` in the command,
            or ``None``.
    """

    order: int
    dim: int
    command: tuple[Term, ...]
    states: tuple[str, ...] = ()
    rates: tuple[tuple[Term, ...], ...] = ()
    robust: tuple[str, np.ndarray] | None = None
    _columns: Mapping[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise InvalidInput(f"expected a law of order 1 or 2, got {self.order!r}")
        if len(self.rates) != len(self.states):
            raise InvalidInput(
                f"expected one rate per state {self.states}, got {len(self.rates)} rates"
            )
        names = (*SIGNALS, *self.states)
        if len(set(names)) != len(names):
            raise InvalidInput(f"state names must differ from each other and from {SIGNALS}")
        columns = {name: i for i, name in enumerate(names)}
        for term in (*self.command, *(t for terms in self.rates for t in terms)):
            if term.signal not in columns:
                raise InvalidInput(f"unknown signal {term.signal!r}; expected one of {names}")
            object.__setattr__(term, "gain", _frozen(term.gain, self.dim))
        if self.order == 1 and any(t.signal == "edot" for t in self.command):
            raise InvalidInput("a velocity-level law cannot use edot in its command")
        if self.robust is not None:
            if self.robust[0] not in self.states:
                raise InvalidInput(f"robust term on unknown state {self.robust[0]!r}")
            object.__setattr__(self, "robust", (self.robust[0], _frozen(self.robust[1], self.dim)))
        object.__setattr__(self, "_columns", columns)

    # ------------------------------------------------------------------ readable form
    def state_rates(
        self, e: np.ndarray, edot: np.ndarray, states: Mapping[str, np.ndarray]
    ) -> dict[str, np.ndarray]:
        """Rate of every state at ``(e, edot, states)``, by name, each shape (m,)."""
        values = {"e": e, "edot": edot, **states}
        return {
            name: sum((t.gain * values[t.signal] for t in terms), np.zeros(self.dim))
            for name, terms in zip(self.states, self.rates, strict=True)
        }

    def command_value(
        self,
        feedforward: np.ndarray,
        e: np.ndarray,
        edot: np.ndarray,
        states: Mapping[str, np.ndarray],
        rates: Mapping[str, np.ndarray],
    ) -> np.ndarray:
        """Task command ``ff + sum(gain * signal) [+ gain * sign(rate)]``, shape (m,)."""
        values = {"e": e, "edot": edot, **states}
        out = np.array(feedforward, dtype=float)
        for term in self.command:
            out = out + term.gain * values[term.signal]
        if self.robust is not None:
            out = out + self.robust[1] * np.sign(rates[self.robust[0]])
        return out

    # ------------------------------------------------------------------ matrix form
    def matrix(self) -> np.ndarray:
        """The linear part as one matrix ``L``: ``[command - ff, state rates] = L z``.

        ``z = [e, edot, ff, states...]`` in blocks of m (the step loop writes ``ff`` next
        to the errors, so the command is one product), and the output is
        ``[command, rate of each state]``. Shape ((1 + S) m, (3 + S) m).
        """
        m, n_states = self.dim, len(self.states)
        col = {"e": 0, "edot": 1, "ff": 2, **{s: 3 + i for i, s in enumerate(self.states)}}
        out = np.zeros(((1 + n_states) * m, (3 + n_states) * m))

        def put(row: int, terms: tuple[Term, ...]) -> None:
            for term in terms:
                j = col[term.signal]
                out[row * m : (row + 1) * m, j * m : (j + 1) * m] += np.diag(term.gain)

        put(0, (Term("ff", np.ones(m)), *self.command))
        for i, terms in enumerate(self.rates):
            put(1 + i, terms)
        return out

    def axis_matrix(self, axis: int) -> tuple[np.ndarray, tuple[str, ...]]:
        """Nominal closed loop of one task axis, with an exact model (robust term off).

        With an exact model the inverse cancels ``J`` and ``Jdot qdot``, so the task
        acceleration (order 2) or velocity (order 1) equals the command, and
        ``eddot = -(command - ff)`` (or ``edot = -(command - ff)``).

        Returns:
            ``(A, names)``: ``d/dt X = A X`` for ``X = (e, edot, states...)`` (order 2) or
            ``(e, states...)`` (order 1), and the name of each entry of ``X``.
        """
        names = (*(SIGNALS if self.order == 2 else SIGNALS[:1]), *self.states)
        index = {name: i for i, name in enumerate(names)}
        a = np.zeros((len(names), len(names)))

        def row(terms: tuple[Term, ...], sign: float) -> np.ndarray:
            r = np.zeros(len(names))
            for term in terms:
                r[index[term.signal]] += sign * term.gain[axis]
            return r

        if self.order == 2:
            a[0, 1] = 1.0  # d/dt e = edot
            a[1] = row(self.command, -1.0)
        else:
            a[0] = row(self.command, -1.0)
        for name, terms in zip(self.states, self.rates, strict=True):
            a[index[name]] = row(terms, 1.0)
        return a, names

"""Jacobian-level offsets ``Delta J(q)`` for uncertainty that is not a physical arm.

The controller's Jacobian becomes ``J + Delta J(q)`` and its drift ``Jdot v + dDelta J/dt v``,
so the perturbed model stays self-consistent along the motion.

- ``paper-eq45``: eq. (45) for the three-link arm. Its first two rows are the planar
  Jacobian of an arm with links (0.25, 0.3, 0.27) m; its third row is constant.
- ``paper-eq50``: eq. (50) for the anthropomorphic arm: eq. (48) with a2 = 2.75, a3 = 1.5.
- A user callable ``q -> Delta J`` (shape (m, nv)); its time derivative is a central finite
  difference along ``qdot``.
- ``expr``: a string such as ``"[[0.1*cos(q[0]), 0], [0, 0.2]]"``, evaluated with only
  ``q``, ``pi``, ``sin``, ``cos``, ``tan``, ``exp``, ``sqrt`` and arithmetic.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable

import numpy as np

from ..errors import InvalidInput, UnknownName, names_list

OffsetFn = Callable[[np.ndarray], np.ndarray]
#: ``(q, v) -> (Delta J, dDelta J/dt v)``.
OffsetWithRate = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

_EQ45_B = (0.25, 0.3, 0.27)
_EQ45_ROW3 = (0.85, 0.95, 0.87)


def paper_eq45(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (45) and its analytic ``dDelta J/dt v`` for a 3-joint planar arm.

    Rows 1-2 are the planar Jacobian of links ``b = (0.25, 0.3, 0.27)`` m: entry ``(row, j)``
    sums the links ``k >= j``; with ``w_k = qdot_1 + ... + qdot_k`` the drift of those rows
    is ``-sum_k b_k (cos, sin)(q_1 + ... + q_k) w_k^2``. Row 3 is constant.
    """
    b1, b2, b3 = _EQ45_B
    a1, a12, a123 = float(q[0]), float(q[0] + q[1]), float(q[0] + q[1] + q[2])
    w1, w12, w123 = float(v[0]), float(v[0] + v[1]), float(v[0] + v[1] + v[2])
    s1, s12, s123 = b1 * math.sin(a1), b2 * math.sin(a12), b3 * math.sin(a123)
    c1, c12, c123 = b1 * math.cos(a1), b2 * math.cos(a12), b3 * math.cos(a123)
    dj = np.array(
        [
            [-(s1 + s12 + s123), -(s12 + s123), -s123],
            [c1 + c12 + c123, c12 + c123, c123],
            _EQ45_ROW3,
        ]
    )
    rate = np.array(
        [
            -(c1 * w1 * w1 + c12 * w12 * w12 + c123 * w123 * w123),
            -(s1 * w1 * w1 + s12 * w12 * w12 + s123 * w123 * w123),
            0.0,
        ]
    )
    return dj, rate


def paper_eq50(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (50) (eq. 48 with a2 = 2.75, a3 = 1.5) and its analytic ``dDelta J/dt v``."""
    a2, a3 = 2.75, 1.5
    q1, q2, q3 = q[:3]
    w1, w2, w23 = v[0], v[1], v[1] + v[2]
    s1, c1 = math.sin(q1), math.cos(q1)
    s2, c2, s23, c23 = math.sin(q2), math.cos(q2), math.sin(q2 + q3), math.cos(q2 + q3)
    r, z = a2 * c2 + a3 * c23, a2 * s2 + a3 * s23
    dj = np.array(
        [
            [-s1 * r, -c1 * z, -a3 * c1 * s23],
            [c1 * r, -s1 * z, -a3 * s1 * s23],
            [0.0, r, a3 * c23],
        ]
    )
    r_dot = -(a2 * s2 * w2 + a3 * s23 * w23)
    r_ddot = -(a2 * c2 * w2**2 + a3 * c23 * w23**2)
    z_ddot = -(a2 * s2 * w2**2 + a3 * s23 * w23**2)
    rate = np.array(
        [
            -c1 * w1**2 * r - 2.0 * s1 * w1 * r_dot + c1 * r_ddot,
            -s1 * w1**2 * r + 2.0 * c1 * w1 * r_dot + s1 * r_ddot,
            z_ddot,
        ]
    )
    return dj, rate


BUILTIN_OFFSETS: dict[str, OffsetWithRate] = {"paper-eq45": paper_eq45, "paper-eq50": paper_eq50}


def builtin_offset(name: str) -> OffsetWithRate:
    """A built-in offset by name (see :data:`BUILTIN_OFFSETS`)."""
    try:
        return BUILTIN_OFFSETS[name]
    except KeyError:
        known = names_list(list(BUILTIN_OFFSETS))
        raise UnknownName(f"unknown Jacobian offset {name!r}; expected one of: {known}") from None


def with_finite_difference_rate(
    offset: OffsetFn, integrate: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> OffsetWithRate:
    """Add a central-difference time derivative along ``v`` to a callable ``q -> Delta J``.

    ``dDelta J/dt v ~ (Delta J(q (+) h v) - Delta J(q (-) h v)) / (2 h) v``, with ``h`` chosen
    so that ``h |v|`` is about 1e-6.
    """

    def evaluate(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dj = np.asarray(offset(q), dtype=float)
        speed = float(np.max(np.abs(v))) if v.size else 0.0
        if speed == 0.0:
            return dj, np.zeros(dj.shape[0])
        h = 1e-6 / speed
        ahead = np.asarray(offset(integrate(q, h * v)), dtype=float)
        behind = np.asarray(offset(integrate(q, -h * v)), dtype=float)
        return dj, ((ahead - behind) / (2.0 * h)) @ v

    return evaluate


_ALLOWED_FUNCS: dict[str, Callable[..., float]] = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "exp": math.exp,
    "sqrt": math.sqrt,
}
_ALLOWED_NODES = (
    ast.Expression,
    ast.List,
    ast.Tuple,
    ast.BinOp,
    ast.UnaryOp,
    ast.Constant,
    ast.Name,
    ast.Load,
    ast.Call,
    ast.Subscript,
    ast.Add,
    ast.Sub,
    ast.Mult,
    ast.Div,
    ast.Pow,
    ast.USub,
    ast.UAdd,
)


def _checked_tree(expr: str) -> ast.Expression:
    """Parse ``expr`` and refuse anything but numbers, ``q[i]``, arithmetic and the functions.

    Integer constants outside ``q[...]`` become floats, so ``9**9**9`` overflows at once
    instead of building a huge integer.
    """
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as exc:
        raise InvalidInput(f"Jacobian offset expression is not valid: {exc.msg}") from None
    except (RecursionError, MemoryError, ValueError) as exc:
        raise InvalidInput(f"Jacobian offset expression cannot be parsed: {exc}") from None
    indices = set()
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise InvalidInput(
                f"Jacobian offset expression may not contain {type(node).__name__}: {expr!r}"
            )
        if isinstance(node, ast.Name) and node.id not in (*_ALLOWED_FUNCS, "q", "pi"):
            raise InvalidInput(
                f"unknown name {node.id!r} in Jacobian offset expression; expected q, pi or "
                f"one of {', '.join(_ALLOWED_FUNCS)}"
            )
        if isinstance(node, ast.Call) and not (
            isinstance(node.func, ast.Name) and node.func.id in _ALLOWED_FUNCS
        ):
            raise InvalidInput(f"only {', '.join(_ALLOWED_FUNCS)} may be called in {expr!r}")
        if isinstance(node, ast.Constant) and (
            isinstance(node.value, bool) or not isinstance(node.value, (int, float))
        ):
            raise InvalidInput(
                f"expected only numbers as constants in {expr!r}, got {node.value!r}"
            )
        if isinstance(node, ast.Subscript):
            index = node.slice
            if not (
                isinstance(node.value, ast.Name)
                and node.value.id == "q"
                and isinstance(index, ast.Constant)
                and type(index.value) is int
            ):
                raise InvalidInput(f"expected subscripts of the form q[i] in {expr!r}")
            indices.add(id(index))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and type(node.value) is int and id(node) not in indices:
            node.value = float(node.value)
    return tree


def expression_offset(expr: str) -> OffsetFn:
    """Compile a matrix expression in ``q`` into a callable ``q -> Delta J``.

    Raises:
        InvalidInput: The string is not a matrix expression of the allowed form.
    """
    if not isinstance(expr, str) or not expr.strip():
        raise InvalidInput(f"expected a non-empty expression string, got {expr!r}")
    code = compile(_checked_tree(expr), "<jacobian-offset>", "eval")

    def offset(q: np.ndarray) -> np.ndarray:
        names = {"q": [float(x) for x in q], "pi": math.pi, **_ALLOWED_FUNCS}
        try:
            value = eval(code, {"__builtins__": {}}, names)  # noqa: S307 - AST checked above
            arr = np.array(value, dtype=float)
        except (IndexError, TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:
            raise InvalidInput(f"Jacobian offset {expr!r} failed at q = {list(q)}: {exc}") from None
        if arr.ndim != 2:
            raise InvalidInput(
                f"Jacobian offset {expr!r} must give a matrix, got shape {arr.shape}"
            )
        return arr

    return offset

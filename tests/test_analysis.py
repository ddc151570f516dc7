"""Tests of :mod:`aik_pin.controllers.analysis`: the nominal closed loop of every law.

Second opinion: the closed loops derived by hand. With an exact model, ``xddot = J qddot +
Jdot qdot = xddot_d + bracket / Kd`` (the laws cancel ``Jdot qdot`` and ``J``), so every
axis is an independent linear system.

- TIK, eq. (9)/(10), state ``(e, edot)``: ``eddot = -Kd edot - Kp e``.
- The sliding laws, state ``(w = int e, e, edot, s [, zeta_hat])``:

  - ``wdot = e``, ``sdot = -K1 s + Kd edot + Kp e + Ki w`` (eq. 12);
  - ``Kd eddot = -(Kp edot + Ki e) - sigma (K1 s + robust)``, ``sigma = +1`` for
    ``form="proof"``, ``-1`` for ``form="printed"``;
  - ``robust = Kd zeta_hat`` (eq. 26) or ``zeta_hat`` (eq. 40), ``zeta_hat' = sdot`` (eq. 38);
    SOSMIK is analysed with ``Kr = 0``.

``zeta_hat - s`` is conserved, so the 5-state CSOSM-AIK matrix has an exact eigenvalue 0; the
invariant only shifts the equilibrium of ``s`` and ``w`` (``e -> 0`` regardless). Stability is
therefore judged on the 4-state matrix reduced by that invariant (``zeta_hat = s + c``).
The hand-derived matrices are also compared with the linear map the controller objects
implement, identified numerically on a 1-D "point mass" (``J = 1``, ``drift = 0``), and with
simulations of the printed (unstable) forms.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
from conftest import THREE_LINK_Q0

from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, Arm, Controller, InvalidGain, InvalidInput, track
from aik_pin import trajectories as tr
from aik_pin.controllers.analysis import closed_loop_matrix, closed_loop_states

#: Table 1 (three-link) and Table 3 (anthropomorphic) gains (K1 = 150 for CSOSM-AIK in both).
TABLES: dict[str, dict[str, dict[str, Any]]] = {
    "table1": {
        "tik": {"Kp": 450.0, "Kd": 450.0},
        "sosmik": {"Kp": 450.0, "Kd": 250.0, "Ki": 300.0, "K1": 150.0},
        "csosm-aik": {"Kp": 450.0, "Kd": 200.0, "Ki": 400.0, "K1": 150.0},
    },
    "table3": {
        "tik": {"Kp": 500.0, "Kd": 600.0},
        "sosmik": {"Kp": 500.0, "Kd": 400.0, "Ki": 500.0, "K1": 150.0},
        "csosm-aik": {"Kp": 500.0, "Kd": 400.0, "Ki": 500.0, "K1": 150.0},
    },
}


# ----------------------------------------------------------------------- by hand
def tik_matrix(Kp: float, Kd: float) -> np.ndarray:  # noqa: N803
    """State (e, edot)."""
    return np.array([[0.0, 1.0], [-Kp, -Kd]])


def sliding_matrix(  # noqa: N803
    Kp: float, Kd: float, Ki: float, K1: float, sigma: float, robust: str | None
) -> np.ndarray:
    """State (w, e, edot, s) or (w, e, edot, s, zeta_hat) for ``robust`` in eq26/eq40."""
    n = 4 if robust is None else 5
    a = np.zeros((n, n))
    a[0, 1] = 1.0  # wdot = e
    a[1, 2] = 1.0  # edot
    a[2, :4] = [0.0, -Ki / Kd, -Kp / Kd, -sigma * K1 / Kd]  # eddot
    a[3, :4] = [Ki, Kp, Kd, -K1]  # sdot, eq. (12)
    if robust is not None:
        a[2, 4] = -sigma * (1.0 if robust == "eq26" else 1.0 / Kd)
        a[4] = a[3]  # zeta_hat' = sdot, eq. (38)
    return a


def reduced(a5: np.ndarray) -> np.ndarray:
    """Reduce the 5-state matrix by the invariant zeta_hat - s = c (set c = 0)."""
    a4 = a5[:4, :4].copy()
    a4[:, 3] += a5[:4, 4]
    return a4


def max_real(a: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(a).real))


# ----------------------------------------------------------------------- eigenvalues
@pytest.mark.parametrize("table", sorted(TABLES))
def test_corrected_forms_are_hurwitz(table: str):
    g = TABLES[table]
    assert max_real(tik_matrix(**g["tik"])) < 0
    sosmik = sliding_matrix(**g["sosmik"], sigma=1.0, robust=None)
    # slowest real parts measured: -0.900 1/s (Table 1) and -0.625 1/s (Table 3), the
    # complex surface poles of Kd s^2 + Kp s + Ki
    assert max_real(sosmik) < -0.5
    for robust in ("eq26", "eq40"):
        full = sliding_matrix(**g["csosm-aik"], sigma=1.0, robust=robust)
        eig = np.linalg.eigvals(full)
        # one exact zero (the invariant zeta_hat - s); the reduced system is Hurwitz
        assert np.min(np.abs(eig)) < 1e-9
        assert max_real(reduced(full)) < -0.5  # measured -1.125 (Table 1), -0.625 (Table 3)


@pytest.mark.parametrize("table", sorted(TABLES))
def test_printed_forms_have_a_real_unstable_eigenvalue(table: str):
    g = TABLES[table]
    measured = {}
    for law, robust in (("sosmik", None), ("csosm-aik", "eq26"), ("csosm-aik", "eq40")):
        a = sliding_matrix(**g[law], sigma=-1.0, robust=robust)
        if robust is not None:
            a = reduced(a)
        eig = np.linalg.eigvals(a)
        unstable = eig[eig.real > 0]
        assert unstable.size == 1 and abs(unstable[0].imag) < 1e-9
        measured[(law, robust)] = float(unstable[0].real)
    # Measured: SOSMIK (Kr = 0) +0.9934 1/s at both tables; CSOSM-AIK eq. (26) +2.298 1/s
    # (Table 1) and +3.581 1/s (Table 3); eq. (40) +1.000 1/s.
    assert 0.95 < measured[("sosmik", None)] < 1.0
    assert measured[("csosm-aik", "eq26")] > 2.0
    assert 0.95 < measured[("csosm-aik", "eq40")] < 1.05
    assert measured[("csosm-aik", "eq26")] > measured[("sosmik", None)]


def test_surface_mode_structure():
    """In proof form the (s, sigma_e) mode obeys ``s'' + K1 s' + (K1 + k) s = 0`` with
    k = 0 (SOSMIK, Kr = 0) or Kd (CSOSM-AIK, eq. 26), independently of Kp, Ki: with
    K1 = 150, SOSMIK keeps a pole near -1 1/s whatever the other gains."""
    for kp, kd, ki in ((450.0, 250.0, 300.0), (16000.0, 400.0, 160000.0), (1.0, 3.0, 2.0)):
        eig = np.linalg.eigvals(sliding_matrix(kp, kd, ki, 150.0, 1.0, None))
        expected = np.roots([1.0, 150.0, 150.0])
        for root in expected:
            assert np.min(np.abs(eig - root)) < 1e-6 * max(1.0, abs(root))
        eig = np.linalg.eigvals(reduced(sliding_matrix(kp, kd, ki, 150.0, 1.0, "eq26")))
        for root in np.roots([1.0, 150.0, 150.0 + kd]):
            assert np.min(np.abs(eig - root)) < 1e-6 * max(1.0, abs(root))


# ----------------------------------------------------------------------- against the code
def identify(controller: Controller, names: tuple[str | None, ...]) -> np.ndarray:
    """Linear map of a law bound to dim 1 on a point mass: x'' = qddot, J = 1, drift = 0.

    The state is (w, e, edot, s[, zeta_hat]) with ``names`` the controller state of each
    entry (None for e, edot). With x_d = 0, eddot = -qddot; state rates come from one
    explicit-Euler ``advance`` (exact for these linear updates).
    """
    controller.bind(1)
    n = len(names)
    a = np.zeros((n, n))
    dt = 1e-3
    for j in range(n):
        x = np.zeros(n)
        x[j] = 1.0
        e, edot = np.array([x[1]]), np.array([x[2]])
        controller.reset(**{nm: np.array([x[i]]) for i, nm in enumerate(names) if nm})
        qdd, lam = controller.command(
            e, edot, np.zeros(1), np.zeros(1), np.eye(1), np.zeros(1), None, np.zeros(1)
        )
        assert lam == 0.0
        before = {k: v.copy() for k, v in controller.states.items()}
        controller.advance(e, edot, dt)
        rate = np.zeros(n)
        for i, nm in enumerate(names):
            if nm:
                rate[i] = (controller.states[nm][0] - before[nm][0]) / dt
        rate[1] = x[2]  # d/dt e = edot (kinematics)
        rate[2] = -qdd[0]  # eddot = xddot_d - xddot
        a[:, j] = rate
    return a


SLIDING_NAMES: tuple[str | None, ...] = ("integral", None, None, "s")


def test_tik_matrix_matches_code():
    tik = TIK(Kp=450.0, Kd=120.0)
    tik.bind(1)
    a = np.zeros((2, 2))
    for j in range(2):
        x = np.eye(2)[j]
        qdd, _ = tik.command(x[:1], x[1:], np.zeros(1), np.zeros(1), np.eye(1), np.zeros(1))
        a[:, j] = [x[1], -qdd[0]]
    np.testing.assert_allclose(a, tik_matrix(450.0, 120.0), atol=1e-12)


@pytest.mark.parametrize("form", ["proof", "printed"])
@pytest.mark.parametrize("table", sorted(TABLES))
def test_sosmik_matrix_matches_code(form: str, table: str):
    g = TABLES[table]["sosmik"]
    law = SOSMIK(**g, Kr=0.0, form=form)
    sigma = 1.0 if form == "proof" else -1.0
    np.testing.assert_allclose(
        identify(law, SLIDING_NAMES), sliding_matrix(**g, sigma=sigma, robust=None), atol=1e-9
    )


@pytest.mark.parametrize("robust", ["eq26", "eq40"])
@pytest.mark.parametrize("form", ["proof", "printed"])
@pytest.mark.parametrize("table", sorted(TABLES))
def test_csosm_aik_matrix_matches_code(robust: str, form: str, table: str):
    g = TABLES[table]["csosm-aik"]
    law = CSOSMAIK(**g, form=form, adaptive_gain=robust)
    sigma = 1.0 if form == "proof" else -1.0
    np.testing.assert_allclose(
        identify(law, (*SLIDING_NAMES, "zeta_hat")),
        sliding_matrix(**g, sigma=sigma, robust=robust),
        atol=1e-9,
    )


def test_identified_map_is_linear():
    """Superposition: the response to a random state equals the matrix times the state."""
    g = TABLES["table1"]["csosm-aik"]
    law = CSOSMAIK(**g)
    a = identify(law, (*SLIDING_NAMES, "zeta_hat"))
    x = np.random.default_rng(1).normal(size=5)
    law.reset(integral=x[:1], s=x[3:4], zeta_hat=x[4:])
    qdd, _ = law.command(x[1:2], x[2:3], np.zeros(1), np.zeros(1), np.eye(1), np.zeros(1))
    assert abs(-qdd[0] - (a @ x)[2]) < 1e-9 * np.abs(a).max()


# ----------------------------------------------------------------------- simulations
@pytest.fixture(scope="module")
def paper_circle() -> tr.Trajectory:
    return tr.preset("paper-three-link")


def test_corrected_csosm_aik_tracks_the_circle(three_link: Arm, paper_circle):
    law = CSOSMAIK(**TABLES["table1"]["csosm-aik"])
    res = track(three_link, paper_circle, law, q0=THREE_LINK_Q0, duration=4.0, dt=1e-3)
    assert res.success, res.message
    err = np.abs(res.error).max(axis=1)
    # measured: peak 0.118 m at t = 0.37 s (slow surface poles -1.125 +- 0.857j), 0.029 m
    # in the last second
    assert err.max() < 0.15
    assert err[res.t >= 3.0].max() < 0.04
    assert err[res.t >= 3.0].max() < 0.3 * err.max()


@pytest.mark.parametrize("law_name", ["sosmik", "csosm-aik"])
def test_printed_form_diverges_and_stops_cleanly(three_link: Arm, paper_circle, law_name: str):
    g = TABLES["table1"][law_name]
    law = (
        SOSMIK(**g, Kr=0.0, form="printed")
        if law_name == "sosmik"
        else CSOSMAIK(**g, form="printed")
    )
    res = track(three_link, paper_circle, law, q0=THREE_LINK_Q0, duration=4.0, dt=1e-3)
    assert not res.success
    assert "diverged" in res.message
    # measured: stops at t = 2.6 s (SOSMIK, Kr = 0) and 1.02 s (CSOSM-AIK)
    assert res.t[-1] < 3.5
    for name in ("q", "qdot", "qddot", "x", "xdot", "error", "damping_factor"):
        assert np.all(np.isfinite(getattr(res, name))), name
    for value in res.states.values():
        assert np.all(np.isfinite(value))
    for value in res.metrics.values():
        assert np.all(np.isfinite(value))


def test_printed_growth_rate_matches_eigenvalue(three_link: Arm, paper_circle):
    """The unstable mode of printed CSOSM-AIK grows like exp(lambda t) in the simulation.

    The recorded per-axis state (w, e, edot, s, zeta_hat) is projected on the left
    eigenvector of the hand-derived matrix for its unstable eigenvalue (+2.298 1/s at
    Table 1); that modal coordinate must grow at exactly that rate, whatever the arm.
    Axes y and phi start with a velocity error (xdot_d(0) = (0, pi/4, pi/24)), which excites
    the mode; axis x starts at rest on the reference, so its mode is only driven by the
    O(dt) integration defect and is not checked. Measured slopes at dt = 5e-4 s: 2.2975 to
    2.2981 1/s.
    """
    g = TABLES["table1"]["csosm-aik"]
    law = CSOSMAIK(**g, form="printed")
    res = track(three_link, paper_circle, law, q0=THREE_LINK_Q0, duration=1.0, dt=5e-4)
    a = sliding_matrix(**g, sigma=-1.0, robust="eq26")
    eig, left = np.linalg.eig(a.T)
    k = int(np.argmax(eig.real))
    lam, vec = float(eig[k].real), left[:, k].real
    assert abs(lam - 2.298) < 1e-3
    mask = (res.t > 0.1) & (res.t < 0.6)
    edot = res.xdot_d - res.xdot
    for axis in (1, 2):
        state = np.stack(
            [
                res.states["integral"][:, axis],
                res.error[:, axis],
                edot[:, axis],
                res.states["s"][:, axis],
                res.states["zeta_hat"][:, axis],
            ],
            axis=1,
        )
        mode = np.abs(state @ vec)
        slope = np.polyfit(res.t[mask], np.log(mode[mask]), 1)[0]
        assert abs(slope - lam) < 0.005 * lam, (axis, slope)


# ----------------------------------------------------------------------- zeta_hat identity
def test_zeta_hat_is_s_shifted(three_link: Arm, paper_circle):
    """zeta_hat' = sdot (eq. 38) gives zeta_hat(t) = s(t) - s(0) + zeta_hat(0) exactly."""
    law = CSOSMAIK(**TABLES["table1"]["csosm-aik"])
    s0, z0 = np.array([0.02, -0.01, 0.005]), np.array([-0.03, 0.04, 0.01])
    res = track(
        three_link,
        paper_circle,
        law,
        q0=THREE_LINK_Q0,
        duration=2.0,
        dt=1e-3,
        initial_states={"s": s0, "zeta_hat": z0},
    )
    assert res.success
    s, z = res.states["s"], res.states["zeta_hat"]
    np.testing.assert_array_equal(s[0], s0)
    np.testing.assert_array_equal(z[0], z0)
    assert np.ptp(s, axis=0).min() > 1e-3  # s moves, so the identity is not trivial
    np.testing.assert_allclose(z, s - s0 + z0, atol=1e-9, rtol=0)
    assert math.isfinite(float(np.abs(z - (s - s0 + z0)).max()))


# ----------------------------------------------------------------------- analysis
def _same_spectrum(a: np.ndarray, b: np.ndarray) -> None:
    ea, eb = np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(np.linalg.eigvals(b))
    np.testing.assert_allclose(ea, eb, atol=1e-6 * max(1.0, float(np.max(np.abs(eb)))))


@pytest.mark.parametrize("form", ["proof", "printed"])
@pytest.mark.parametrize("table", sorted(TABLES))
def test_analysis_poles_equal_the_hand_derived_ones(form: str, table: str) -> None:
    """``aik_pin.controllers.analysis`` reads the loop off each law's description; its
    poles must be the hand-derived matrices' (the state order may differ)."""
    from aik_pin.controllers.analysis import closed_loop_matrix

    g, sigma = TABLES[table], 1.0 if form == "proof" else -1.0
    _same_spectrum(closed_loop_matrix(TIK(**g["tik"])), tik_matrix(**g["tik"]))
    sosmik = SOSMIK(**g["sosmik"], Kr=0.0, form=form)
    _same_spectrum(
        closed_loop_matrix(sosmik), sliding_matrix(**g["sosmik"], sigma=sigma, robust=None)
    )
    for robust in ("eq26", "eq40"):
        law = CSOSMAIK(**g["csosm-aik"], form=form, adaptive_gain=robust)
        _same_spectrum(
            closed_loop_matrix(law), sliding_matrix(**g["csosm-aik"], sigma=sigma, robust=robust)
        )


@pytest.mark.parametrize("omega", [5.0, 20.0, 60.0])
def test_matched_gains_put_the_nominal_poles_at_minus_bandwidth(omega: float) -> None:
    from aik_pin.controllers.analysis import closed_loop_poles

    for cls in (TIK, CSOSMAIK, CLIK):
        poles = closed_loop_poles(cls.matched(omega))
        nonzero = poles[np.abs(poles) > 1e-9]  # CSOSM-AIK's conserved zeta_hat - s
        assert nonzero.size == {TIK: 2, CSOSMAIK: 4, CLIK: 1}[cls]
        # a pole of multiplicity k moves by eps^(1/k) under rounding: 1e-3 relative
        np.testing.assert_allclose(nonzero, -omega, atol=2e-3 * omega)
    # SOSMIK: the surface pair sits at -omega, the inner loop s^2 + K1 s + K1 cannot be placed
    poles = closed_loop_poles(SOSMIK.matched(omega))
    assert np.sum(np.abs(poles + omega) < 2e-3 * omega) == 2
    inner = np.roots([1.0, 2.0 * omega, 2.0 * omega])
    for root in inner:
        assert np.min(np.abs(poles - root)) < 1e-6 * omega


def test_bandwidth_must_be_positive_and_the_sliding_laws_need_more_than_2() -> None:

    for bad in (0.0, -1.0, float("nan"), "20", True):
        with pytest.raises(InvalidGain, match="bandwidth"):
            TIK.matched(bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidGain, match="> 2"):
        CSOSMAIK.matched(2.0)


# ------------------------------------------------------- the analysis leaves the law alone
def test_closed_loop_matrix_leaves_the_controller_alone():
    law = CSOSMAIK([450, 500], 200, 400, 150)
    reference = copy.deepcopy(law)
    reference.bind(2)
    a1 = closed_loop_matrix(law, axis=1)
    assert law.dim == 0 and law.states == {} and law.gains == {}  # still unbound
    np.testing.assert_array_equal(a1, closed_loop_matrix(reference, axis=1))
    i = closed_loop_states(law).index("edot")
    assert a1[i, i] == -500.0 / 200.0  # -Kp/Kd of axis 1
    np.testing.assert_array_equal(law.gains_for(2)["Kp"], [450.0, 500.0])
    assert law.gain_dim == 2
    bound = SOSMIK(450, 250, 300, 150, 600)
    bound.bind(3)
    bound.reset(s=np.array([1.0, 2.0, 3.0]))
    closed_loop_matrix(bound, axis=2)
    np.testing.assert_array_equal(bound.states["s"], [1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match="expected axis"):
        closed_loop_matrix(bound, axis=3)

"""The balance plugin's plant gains on the triple pendulum upright, against the paper's
definitions (eqs. 11, 12, 16, 17, 23) evaluated from the masses and lengths."""

import math

import numpy as np
import pytest

import planar

G = 9.81
MASSES = np.array([0.7, 0.5, 0.3])
HEIGHTS = np.array([0.2, 0.45, 0.8])  # of the masses, upright at q = 0


def test_gains_upright_closed_form():
    system = planar.BalanceSystem(planar.models.triple_pendulum(), support="q1")
    assert system.support == "q1" and system.n_actuated == 2
    g = system.gains(np.zeros(3), np.zeros(3))
    m = MASSES.sum()
    cy = (MASSES * HEIGHTS).sum() / m
    h11 = (MASSES * HEIGHTS**2).sum()  # rotational inertia about the support
    h01 = -m * cy  # eq. 17
    # the y2 column (joint q2 at height 0.2): horizontal momentum and angular momentum per unit q2 rate
    above = HEIGHTS > 0.2
    h02 = -(MASSES[above] * (HEIGHTS[above] - 0.2)).sum()
    h12 = (MASSES[above] * HEIGHTS[above] * (HEIGHTS[above] - 0.2)).sum()
    d = h12 * h01 - h11 * h02  # eq. 12
    assert g["mass"] == pytest.approx(m, rel=1e-14)
    np.testing.assert_allclose(g["com"], [0.0, cy], atol=1e-14)
    assert g["H11"] == pytest.approx(h11, rel=1e-13)
    assert g["H01"] == pytest.approx(h01, rel=1e-13)
    assert g["H02"] == pytest.approx(h02, rel=1e-13)
    assert g["H12"] == pytest.approx(h12, rel=1e-13)
    assert g["D"] == pytest.approx(d, rel=1e-12)
    assert g["Y1"] == pytest.approx(h01 / d, rel=1e-12)  # eq. 11
    assert g["Y2"] == pytest.approx(h11 / (G * d), rel=1e-12)
    assert g["Tc"] == pytest.approx(math.sqrt(h11 / (m * G * cy)), rel=1e-12)  # eq. 16
    assert g["Gv"] == pytest.approx(-d / (m * h11), rel=1e-12)  # eq. 23
    assert g["L"] == 0.0 and g["Ldot"] == pytest.approx(0.0, abs=1e-15)
    assert len(g["Y3"]) == 1 and len(g["Gv_joints"]) == 2


def test_hanging_pendulum_has_an_imaginary_time_constant():
    system = planar.BalanceSystem(planar.models.triple_pendulum())
    g = system.gains([math.pi, 0.0, 0.0], np.zeros(3))
    assert isinstance(g["Tc"], complex) and g["Tc"].real == 0.0 and g["Tc"].imag > 0


def test_mapping_and_errors():
    model = planar.models.triple_pendulum()
    swapped = planar.BalanceSystem(model, G=[[0.0, 1.0], [1.0, 0.0]])
    direct = planar.BalanceSystem(model)
    q = [0.05, 0.1, -0.2]
    # with y2 = q3 the velocity gain is that of joint q3 alone
    assert swapped.gains(q, np.zeros(3))["Gv"] == pytest.approx(direct.gains(q, np.zeros(3))["Gv_joints"][1], rel=1e-12)
    with pytest.raises(planar.InputError, match=r"^G: expected shape \(2, 2\)"):
        planar.BalanceSystem(model, G=np.eye(3))
    with pytest.raises(planar.BalanceError, match="singular"):
        planar.BalanceSystem(model, G=np.zeros((2, 2)))
    with pytest.raises(planar.ModelError, match="unknown joint `hip`"):
        planar.BalanceSystem(model, support="hip")
    with pytest.raises(planar.BalanceError):
        planar.BalanceSystem(model, support="q2")
    with pytest.raises(planar.InputError, match=r"^qd: expected shape \(3,\)"):
        direct.gains(np.zeros(3), np.zeros(2))
    assert issubclass(planar.BalanceError, planar.PlanarError)

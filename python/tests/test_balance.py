"""The balance plugin's plant gains on the triple pendulum upright, against the paper's
definitions (eqs. 11, 12, 16, 17, 23) evaluated from the masses and lengths."""

import math
import pickle

import numpy as np
import pytest

import planar
from conftest import DATA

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


def test_balanced_puts_the_centre_of_mass_over_the_support(rng):
    model = planar.models.triple_pendulum()
    system = planar.BalanceSystem(model)
    data = model.data()
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, size=3)
        qb = system.balanced(q)
        c0, c1 = planar.center_of_mass(model, data, q), planar.center_of_mass(model, data, qb)
        # the support joint turns the whole pendulum about the support point: the other joints
        # stay, the centre of mass keeps its distance and ends straight above
        np.testing.assert_array_equal(qb[1:], q[1:])
        assert c1[0] == pytest.approx(0.0, abs=1e-12)
        assert c1[1] == pytest.approx(math.hypot(*c0), rel=1e-12)
        assert system.gains(qb, np.zeros(3))["L"] == 0.0
    with pytest.raises(planar.InputError, match=r"^q: expected shape \(3,\)"):
        system.balanced(np.zeros(2))


def test_reroot_bolt_on_a_point_foot():
    bolt = planar.Model.from_urdf(
        str(DATA / "robots" / "bolt" / "bolt.urdf"), lock_nonplanar=True, floating=True
    )
    robot = bolt.reroot("FR_FOOT")
    assert robot.joint_names == ["support", "FR_KFE", "FR_HFE", "FL_HFE", "FL_KFE"]
    assert robot.total_mass == pytest.approx(bolt.total_mass, rel=1e-14)
    # standing straight on the foot's origin: the support point is the world origin, and the
    # foot's own pose is the support joint's
    q = np.array([0.0, 0.3, 0.3, 0.6, -1.2])
    data = robot.data()
    poses = planar.forward_kinematics(robot, data, q)
    np.testing.assert_allclose(poses[1], [0.0, 0.0, 0.0], atol=1e-15)
    # a rerooted model pickles (as its description): the same poses, H to rounding, and a
    # second round trip changes nothing
    again = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(planar.forward_kinematics(again, again.data(), q), poses)
    h = planar.crba(again, again.data(), q)
    np.testing.assert_allclose(h, planar.crba(robot, data, q), rtol=1e-14, atol=1e-16)
    twice = pickle.loads(pickle.dumps(again))
    np.testing.assert_array_equal(planar.crba(twice, twice.data(), q), h)
    with pytest.raises(planar.ModelError, match="FR_TOE"):
        bolt.reroot("FR_TOE")

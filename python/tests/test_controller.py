"""The balance controller one step at a time: the gains of eq. 30, the torques of eqs. 42-43
against the inertia matrix and the plant gains, the settings, and every error."""

import math

import numpy as np
import pytest

import planar

G = 9.81


@pytest.fixture
def model():
    return planar.models.triple_pendulum()


@pytest.fixture
def system(model):
    return planar.BalanceSystem(model, support="q1")


def test_defaults_are_the_engines(system):
    c = planar.Controller(system)
    assert c.p == 7.0 and c.poles is None
    np.testing.assert_array_equal(c.polynomial, [28.0, 294.0, 1372.0, 2401.0])  # (l + 7)^4
    assert c.feedforward == "paper" and c.y1dot == "exact"
    assert c.y3_poles == (14.0, 14.0) and c.y3_filter is None and c.friction is None
    assert c.settings == {
        "p": 7.0,
        "feedforward": "paper",
        "y1dot": "exact",
        "y3_poles": (14.0, 14.0),
        "y3_filter": None,
        "friction": None,
    }
    c = planar.Controller(system, p=5.0, feedforward="ramp", y1dot="neglect", y3_poles=[10, 12],
                          y3_filter=(0.05, 0.001), friction=0.8)
    assert (c.p, c.feedforward, c.y1dot, c.y3_poles, c.y3_filter, c.friction) == (
        5.0, "ramp", "neglect", (10.0, 12.0), (0.05, 0.001), 0.8)
    again = planar.Controller(system, **c.settings)
    assert again.settings == c.settings


def test_balanced_upright_holds_with_no_torque(system):
    """The CLI test's numbers: eq. 30 with p = 7, no torque, the ground carries the weight."""
    c = planar.Controller(system)
    out = c.step(0.0, np.zeros(3), np.zeros(3))
    y1 = system.gains(np.zeros(3), np.zeros(3))["Y1"]
    k = out["gains"]
    assert k["kdd"] == pytest.approx(-28.0, abs=1e-12)
    assert k["kL"] == pytest.approx(-1372.0, abs=1e-9)
    assert k["kq"] == pytest.approx(-2401.0 / y1, rel=1e-12)
    np.testing.assert_allclose(out["tau"], 0.0, atol=1e-12)
    assert out["tau"][0] == 0.0  # the support is passive
    assert out["ground_reaction"]["fy"] == pytest.approx(1.5 * G, rel=1e-12)
    assert out["ground_reaction"]["moment"] == pytest.approx(0.0, abs=1e-12)
    assert out["warnings"] == [] and not out["diagnostics"]["lifts_off"]
    # holding the current y and holding zero are the same reference here
    held = c.step(0.0, np.zeros(3), np.zeros(3), planar.Reference.zero(2))
    np.testing.assert_array_equal(held["tau"], out["tau"])
    assert c.plant_gains["Y1"] == pytest.approx(y1, rel=1e-15)


def test_step_command_at_rest_against_eq_42(model, system):
    """At rest upright with y2c = delta: L = L dot = L ddot = 0, so L ddd = -kq delta and
    tau0 = kq delta / g (eq. 26, eq. 4); qdd solves rows 0 and 1 of eq. 42 with y3 held, and the
    torques are H qdd (no gravity or velocity terms upright at rest)."""
    delta = 0.1
    c = planar.Controller(system)
    out = c.step(0.0, np.zeros(3), np.zeros(3), planar.Reference(y2=delta, y3=[0.0]))
    g = system.gains(np.zeros(3), np.zeros(3))
    kq = -(7.0**4) / g["Y1"]
    assert out["Lddd"] == pytest.approx(-kq * delta, rel=1e-12)
    assert out["tau0"] == pytest.approx(kq * delta / G, rel=1e-12)
    qdd = out["qdd"]
    assert qdd[2] == pytest.approx(0.0, abs=1e-12)  # ydd3 = 0 with y3 held at 0
    # row 0 (the fictitious x joint): tau0 = H01 qdd1 + H02 ydd2; row 1 (the passive support): 0
    assert g["H01"] * qdd[0] + g["H02"] * qdd[1] == pytest.approx(out["tau0"], rel=1e-12)
    assert g["H11"] * qdd[0] + g["H12"] * qdd[1] == pytest.approx(0.0, abs=1e-12)
    H = planar.crba(model, model.data(), np.zeros(3))
    tau = H @ qdd
    assert tau[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(out["tau"][1:], tau[1:], rtol=1e-12, atol=1e-12)
    assert out["ground_reaction"]["fx"] == pytest.approx(out["tau0"], rel=1e-12)
    assert out["ground_reaction"]["fy"] == pytest.approx(1.5 * G, rel=1e-12)
    np.testing.assert_allclose(out["ydd"], [qdd[1], 0.0], atol=1e-12)


def test_three_ways_to_give_the_poles(system):
    q, qd = [0.05, -0.1, 0.2], [0.1, 0.3, -0.2]
    ref = planar.Reference(y2=[0.2, 0.1, 0.0, 0.0], y3=[[0.1, 0.0, 0.0]])
    outs = [
        planar.Controller(system, p=7.0).step(0.0, q, qd, ref),
        planar.Controller(system, poles=[-7.0, -7.0, -7.0, -7.0]).step(0.0, q, qd, ref),
        planar.Controller(system, polynomial=[28.0, 294.0, 1372.0, 2401.0]).step(0.0, q, qd, ref),
    ]
    for out in outs[1:]:
        np.testing.assert_allclose(out["tau"], outs[0]["tau"], rtol=1e-12, atol=1e-12)
    roots = [-5 + 2j, -5 - 2j, -8.0, -9.0]
    c = planar.Controller(system, poles=roots)
    np.testing.assert_allclose(c.polynomial, np.poly(roots)[1:].real, rtol=1e-14)
    assert c.p is None and c.poles == roots
    k = c.step(0.0, q, qd, ref)["gains"]
    a3, a2, a1, a0 = np.poly(roots)[1:].real
    y1, y2 = c.plant_gains["Y1"], c.plant_gains["Y2"]
    # eq. 28 matched to the polynomial: kdd = -a3, kL = -a1, kq = -a0 / Y1, kd = -a2 - kq Y2
    assert (k["kdd"], k["kL"]) == (pytest.approx(-a3), pytest.approx(-a1))
    assert k["kq"] == pytest.approx(-a0 / y1, rel=1e-12)
    assert k["kd"] == pytest.approx(-a2 - k["kq"] * y2, rel=1e-12)


def test_set_mapping_equals_a_system_with_that_mapping(model, system):
    g2 = [[1.0, 0.0], [-1.0, 1.0]]
    q, qd = [0.05, -0.1, 0.2], [0.1, 0.3, -0.2]
    c = planar.Controller(system)
    c.set_mapping(g2)
    np.testing.assert_array_equal(c.G, g2)
    np.testing.assert_array_equal(system.G, np.eye(2))  # the caller's system is not changed
    direct = planar.Controller(planar.BalanceSystem(model, G=g2))
    np.testing.assert_array_equal(c.step(0.3, q, qd)["tau"], direct.step(0.3, q, qd)["tau"])
    np.testing.assert_array_equal(c.system.G, g2)
    with pytest.raises(planar.BalanceError, match="singular"):
        c.set_mapping(np.zeros((2, 2)))
    np.testing.assert_array_equal(c.G, g2)
    with pytest.raises(planar.InputError, match=r"^G: expected shape \(2, 2\), got \(3, 3\)"):
        c.set_mapping(np.eye(3))


def test_reference():
    r = planar.Reference(y2=0.5, y3=[1.0, 2.0])
    np.testing.assert_array_equal(r.y2, [0.5, 0, 0, 0])
    np.testing.assert_array_equal(r.y3, [[1, 0, 0], [2, 0, 0]])
    r = planar.Reference(y2=[1, 2, 3, 4], y3=[[5, 6, 7]])
    np.testing.assert_array_equal(r.y2, [1, 2, 3, 4])
    np.testing.assert_array_equal(r.y3, [[5, 6, 7]])
    assert planar.Reference.hold([0.3, -0.2]) == planar.Reference(0.3, [-0.2])
    assert planar.Reference.zero(1).y3.shape == (0, 3)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"p": -1.0}, planar.BalanceError, r"invalid setting p = -1: must be positive"),
        ({"p": math.nan}, planar.BalanceError, r"invalid setting p = NaN"),
        ({"p": 7.0, "poles": [-1, -2, -3, -4]}, planar.InputError, "give at most one"),
        ({"poles": [-1, -2, -3]}, planar.InputError, "expected four poles, got 3"),
        ({"poles": "abcd"}, planar.InputError, "expected four numbers"),
        ({"poles": [-1 + 1j, -2, -3, -4]}, planar.BalanceError, "has no conjugate partner"),
        ({"polynomial": [1, 2, 3]}, planar.InputError, r"^polynomial: expected shape \(4,\), got \(3,\)"),
        ({"polynomial": [1, 2, 3, math.inf]}, planar.BalanceError, "non-finite coefficient"),
        ({"feedforward": "fast"}, planar.InputError,
         r'^feedforward: expected one of "none", "ramp", "parabola", "paper", got "fast"'),
        ({"y1dot": "approx"}, planar.InputError, r'^y1dot: expected one of "exact", "neglect"'),
        ({"y3_poles": [1, 2, 3]}, planar.InputError, r"^y3_poles: expected shape \(2,\), got \(3,\)"),
        ({"y3_poles": (0.0, 14.0)}, planar.BalanceError, "invalid setting y3 pole a = 0"),
        ({"y3_filter": (0.05,)}, planar.InputError, r"^y3_filter: expected shape \(2,\)"),
        ({"y3_filter": (-1.0, 0.001)}, planar.BalanceError, "filter time constant = -1"),
        ({"friction": -0.5}, planar.BalanceError, "invalid setting friction = -0.5"),
    ],
)
def test_bad_settings(system, kwargs, error, message):
    with pytest.raises(error, match=message):
        planar.Controller(system, **kwargs)


def test_bad_steps(system):
    c = planar.Controller(system)
    z = np.zeros(3)
    with pytest.raises(planar.InputError, match=r"^q: expected shape \(3,\), got \(2,\)"):
        c.step(0.0, np.zeros(2), z)
    with pytest.raises(planar.InputError, match=r"^qd: expected shape \(3,\), got \(3, 1\)"):
        c.step(0.0, z, np.zeros((3, 1)))
    with pytest.raises(planar.InputError, match="non-finite value in q"):
        c.step(0.0, [0.0, math.nan, 0.0], z)
    with pytest.raises(planar.InputError, match="time"):
        c.step(math.inf, z, z)
    with pytest.raises(planar.InputError, match=r"reference: y3 has 0 row\(s\), this system has 1"):
        c.step(0.0, z, z, planar.Reference(0.0))
    # links 2 and 3 folded down until the centre of mass is level with the support
    # (0.3 + 0.2 cos q2 + 0.105 cos(q2 + q3) = 0): Y1 = 0, no gains place the poles
    folded = [0.0, math.pi, math.acos(-0.3 / 0.315) - math.pi]
    assert planar.center_of_mass(system.model, system.model.data(), folded)[1] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(planar.BalanceError, match=r"Y1 = .* is near zero \(c_y = .*\): no gains can place"):
        c.step(0.0, folded, z)
    # lying flat D vanishes too: y2 cannot move the centre of mass
    with pytest.raises(planar.BalanceError, match="D = .* is near zero"):
        c.step(0.0, [math.pi / 2, 0.0, 0.0], z)
    with pytest.raises(TypeError):
        c.step(0.0, z, z, reference={"y2": 0.0})


def test_bad_references():
    with pytest.raises(planar.InputError, match=r"^y2: expected a number or shape \(4,\)"):
        planar.Reference(y2=[1.0, 2.0])
    with pytest.raises(planar.InputError, match=r"^y3: expected shape \(k,\) \(positions\) or \(k, 3\)"):
        planar.Reference(y3=np.zeros((2, 2)))
    with pytest.raises(planar.InputError, match="non-finite"):
        planar.Reference(y2=math.nan)
    with pytest.raises(planar.InputError, match=r"^y: expected shape \(n_a,\)"):
        planar.Reference.hold([])
    with pytest.raises(planar.InputError, match="n_a: a balance system has 1 to 1000000 actuated joints, got 0"):
        planar.Reference.zero(0)
    with pytest.raises(planar.InputError, match="got 10000000000"):
        planar.Reference.zero(10**10)

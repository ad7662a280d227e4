"""Values against closed forms (point-mass pendulums), identities between the algorithms, and
Pinocchio's values from the reference file that the Rust tests also use."""

import json
import math

import numpy as np
import pytest

import planar
from conftest import DATA

LENGTHS = [0.2, 0.25, 0.35]
MASSES = [0.7, 0.5, 0.3]
G = 9.81


def pendulum_points(q):
    """Joint positions, mass positions and absolute angles of the upright point-mass chain."""
    joints, points, angles = [], [], []
    p = np.zeros(2)
    theta = 0.0
    for qi, length in zip(q, LENGTHS):
        theta += qi
        joints.append(p.copy())
        p = p + length * np.array([-math.sin(theta), math.cos(theta)])
        points.append(p.copy())
        angles.append(theta)
    return joints, points, angles


def pendulum_h(q):
    """H of the point-mass chain: sum over masses k of m_k J_k^T J_k, J_k[:, j] = z x (r_k - p_j)."""
    joints, points, _ = pendulum_points(q)
    n = len(q)
    h = np.zeros((n, n))
    for k, (m, r) in enumerate(zip(MASSES, points)):
        for i in range(k + 1):
            for j in range(k + 1):
                h[i, j] += m * np.dot(r - joints[i], r - joints[j])
    return h


def pendulum_g(q):
    """G of the point-mass chain: dV/dq with V = sum m_k g y_k; dy_k/dq_j = (r_k - p_j).x."""
    joints, points, _ = pendulum_points(q)
    g = np.zeros(len(q))
    for k, (m, r) in enumerate(zip(MASSES, points)):
        for j in range(k + 1):
            g[j] += m * G * (r - joints[j])[0]
    return g


@pytest.fixture
def pendulum():
    model = planar.models.triple_pendulum()
    return model, model.data()


def test_triple_pendulum_h_upright_from_masses_and_lengths(pendulum):
    model, data = pendulum
    h = planar.crba(model, data, np.zeros(3))
    # heights of the masses 0.2, 0.45, 0.8 m; of the joints 0, 0.2, 0.45 m
    h11 = 0.7 * 0.2**2 + 0.5 * 0.45**2 + 0.3 * 0.8**2
    h22 = 0.5 * 0.25**2 + 0.3 * 0.6**2
    h33 = 0.3 * 0.35**2
    h12 = 0.5 * 0.45 * 0.25 + 0.3 * 0.8 * 0.6
    h13 = 0.3 * 0.8 * 0.35
    h23 = 0.3 * 0.6 * 0.35
    expected = np.array([[h11, h12, h13], [h12, h22, h23], [h13, h23, h33]])
    assert h.shape == (3, 3)
    assert h.dtype == np.float64
    np.testing.assert_allclose(h, expected, rtol=0, atol=1e-14)


def test_triple_pendulum_h_and_g_at_random_states(pendulum, rng):
    model, data = pendulum
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 3)
        np.testing.assert_allclose(planar.crba(model, data, q), pendulum_h(q), atol=1e-13)
        np.testing.assert_allclose(planar.gravity_forces(model, data, q), pendulum_g(q), atol=1e-12)


def test_forward_kinematics_and_center_of_mass_closed_form(pendulum, rng):
    model, data = pendulum
    q = rng.uniform(-2, 2, 3)
    joints, points, angles = pendulum_points(q)
    poses = planar.forward_kinematics(model, data, q)
    assert poses.shape == (model.nb, 3) == (4, 3)
    np.testing.assert_array_equal(poses[0], [0.0, 0.0, 0.0])
    for i in range(3):
        assert poses[i + 1, 0] == pytest.approx(math.remainder(angles[i], 2 * math.pi), abs=1e-14)
        np.testing.assert_allclose(poses[i + 1, 1:], joints[i], atol=1e-14)
    com = planar.center_of_mass(model, data, q)
    expected = sum(m * r for m, r in zip(MASSES, points)) / sum(MASSES)
    np.testing.assert_allclose(com, expected, atol=1e-14)


def test_identities_on_the_biped(rng):
    model = planar.models.sagittal_biped()
    data = model.data()
    n = model.nq
    assert n == 13
    for _ in range(4):
        q, qd, qdd = rng.normal(size=(3, n))
        h = planar.crba(model, data, q)
        c = planar.bias_forces(model, data, q, qd)
        tau = planar.rnea(model, data, q, qd, qdd)
        # H is symmetric positive definite, and RNEA is H qdd + C
        np.testing.assert_allclose(h, h.T, atol=1e-12)
        assert np.linalg.eigvalsh(h).min() > 0
        np.testing.assert_allclose(tau, h @ qdd + c, atol=1e-10)
        # forward dynamics inverts inverse dynamics
        np.testing.assert_allclose(planar.aba(model, data, q, qd, tau), qdd, atol=1e-9)
        # RNEA at rest is the gravity force; C at rest too
        g = planar.gravity_forces(model, data, q)
        np.testing.assert_allclose(planar.rnea(model, data, q, np.zeros(n), np.zeros(n)), g, atol=1e-12)
        np.testing.assert_allclose(planar.bias_forces(model, data, q, np.zeros(n)), g, atol=1e-12)


def test_energy_identities(pendulum, rng):
    model, data = pendulum
    q, qd = rng.normal(size=(2, 3))
    h = planar.crba(model, data, q)
    assert planar.kinetic_energy(model, data, q, qd) == pytest.approx(0.5 * qd @ h @ qd, rel=1e-13)
    com = planar.center_of_mass(model, data, q)
    assert planar.potential_energy(model, data, q) == pytest.approx(sum(MASSES) * G * com[1], rel=1e-13)


def test_passive_motion_conserves_energy(pendulum):
    """RK4 on qdd = aba(q, qd, 0): the total energy stays put to the integrator's accuracy."""
    model, data = pendulum
    q, qd, zero = np.array([0.3, -0.2, 0.5]), np.zeros(3), np.zeros(3)

    def energy(q, qd):
        return planar.kinetic_energy(model, data, q, qd) + planar.potential_energy(model, data, q)

    def f(q, qd):
        return qd, planar.aba(model, data, q, qd, zero)

    e0, dt = energy(q, qd), 1e-3
    for _ in range(1000):
        k1 = f(q, qd)
        k2 = f(q + dt / 2 * k1[0], qd + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], qd + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    assert np.abs(qd).max() > 1.0  # it really fell
    # RK4's error over this fall is a few parts in 1e9; a wrong C or H drifts by far more
    assert energy(q, qd) == pytest.approx(e0, rel=1e-7)


REFERENCE = json.loads((DATA / "reference" / "pinocchio.json").read_text())
MECHANISMS = {
    "triple_pendulum": planar.models.triple_pendulum,
    "revolute_chain_6": lambda: planar.models.revolute_chain(6),
    "sagittal_biped": planar.models.sagittal_biped,
}


# the built-in models' cases; the random trees and the URDFs of the same file are checked by
# tests/pinocchio_reference.rs
MODEL_CASES = [c for c in REFERENCE["cases"] if c["mechanism"] in MECHANISMS]


def test_reference_holds_every_built_in_model():
    assert {c["mechanism"] for c in MODEL_CASES} == set(MECHANISMS)


@pytest.mark.parametrize("case", MODEL_CASES, ids=lambda c: c["mechanism"])
def test_against_pinocchio_reference_values(case):
    model = MECHANISMS[case["mechanism"]]()
    data = model.data()
    q, qd = case["q"], case["qd"]
    tol = dict(rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(planar.crba(model, data, q), case["H"], **tol)
    np.testing.assert_allclose(planar.bias_forces(model, data, q, qd), case["C"], **tol)
    np.testing.assert_allclose(planar.rnea(model, data, q, qd, case["qdd"]), case["rnea_tau"], **tol)
    np.testing.assert_allclose(planar.aba(model, data, q, qd, case["tau_in"]), case["aba_qdd"], **tol)
    np.testing.assert_allclose(planar.center_of_mass(model, data, q), case["com"], **tol)


def test_inputs_of_any_layout_and_dtype(pendulum):
    model, data = pendulum
    q = np.array([0.1, -0.4, 0.7])
    expected = planar.crba(model, data, q)
    wide = np.zeros((3, 2))
    wide[:, 1] = q
    strided = wide[:, 1]
    assert not strided.flags.c_contiguous
    np.testing.assert_array_equal(planar.crba(model, data, strided), expected)
    np.testing.assert_array_equal(planar.crba(model, data, list(q)), expected)
    np.testing.assert_array_equal(planar.crba(model, data, q.astype(np.float32).astype(np.float64)),
                                  planar.crba(model, data, q.astype(np.float32)))
    np.testing.assert_array_equal(planar.crba(model, data, [0, 0, 0]), planar.crba(model, data, np.zeros(3)))


@pytest.mark.skipif(
    __import__("importlib").util.find_spec("pinocchio") is None, reason="pinocchio is not installed"
)
def test_against_pinocchio_live(rng):
    """The triple pendulum built in Pinocchio (axes along z, gravity -y) against ours."""
    import pinocchio as pin

    pm = pin.Model()
    pm.gravity.linear = np.array([0.0, -G, 0.0])
    parent, offset = 0, 0.0
    for k, (length, m) in enumerate(zip(LENGTHS, MASSES)):
        placement = pin.SE3(np.eye(3), np.array([0.0, offset, 0.0]))
        parent = pm.addJoint(parent, pin.JointModelRZ(), placement, f"q{k + 1}")
        inertia = pin.Inertia(m, np.array([0.0, length, 0.0]), np.zeros((3, 3)))
        pm.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        offset = length
    pd = pm.createData()
    model = planar.models.triple_pendulum()
    data = model.data()
    for _ in range(3):
        q, qd, tau = rng.normal(size=(3, 3))
        np.testing.assert_allclose(planar.aba(model, data, q, qd, tau), pin.aba(pm, pd, q, qd, tau), atol=1e-10)
        m = pin.crba(pm, pd, q)
        m = np.triu(m) + np.triu(m, 1).T
        np.testing.assert_allclose(planar.crba(model, data, q), m, atol=1e-12)


def test_frame_poses_closed_form(rng):
    # one revolute joint at (0.2, -0.1) and a frame on its link at (0.3, 0.1) turned by 0.4
    b = planar.ModelBuilder()
    b.add_body("link", "world", planar.JointSpec.revolute("j", at=(0.2, -0.1)), mass=1.0, com=(0.5, 0.0), inertia=0.1)
    b.add_frame("tip", "link", at=(0.3, 0.1), theta=0.4)
    model = b.build()
    data = model.data()
    assert model.frame_names == ["tip"]
    for q in rng.uniform(-3.0, 3.0, size=5):
        (angle, x, y), = planar.frame_poses(model, data, [q])
        c, s = np.cos(q), np.sin(q)
        assert angle == pytest.approx(q + 0.4, abs=1e-14)
        np.testing.assert_allclose([x, y], [0.2 + c * 0.3 - s * 0.1, -0.1 + s * 0.3 + c * 0.1], atol=1e-15)
    with pytest.raises(planar.InputError, match=r"^q: expected shape \(1,\)"):
        planar.frame_poses(model, data, [0.0, 0.0])

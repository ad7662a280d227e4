"""Our dynamics against Pinocchio's Python bindings (the PyPI package `pin`) on the repository's
URDF robots and on the ready-made chains: H, RNEA and ABA at random states, each joint matched
by name (Pinocchio keeps a continuous joint as (cos, sin)). Skipped when pinocchio is missing."""

import numpy as np
import pytest

import planar
from conftest import DATA

try:
    import pinocchio as pin
except ImportError as e:  # not installed, or installed but broken
    pytest.skip(f"pinocchio (PyPI package `pin`) is not importable: {e}", allow_module_level=True)

ROBOTS = DATA / "robots"
# each URDF with the options that make it planar; the loop mechanisms' files give their trees
URDFS = {
    "triple_pendulum_pos_y": (DATA / "triple_pendulum_pos_y.urdf", {}),
    "triple_pendulum_neg_y": (DATA / "triple_pendulum_neg_y.urdf", {}),
    "fixed_inertials": (DATA / "fixed_inertials.urdf", {}),
    "gripper": (DATA / "gripper.urdf", {}),
    "mesh_shapes": (DATA / "mesh_shapes.urdf", {}),
    "four_bar_tree": (DATA / "four_bar.urdf", {}),
    "slider_crank_tree": (DATA / "slider_crank.urdf", {}),
    "double_pendulum": (ROBOTS / "double_pendulum" / "double_pendulum.urdf", {}),
    "solo": (ROBOTS / "solo" / "solo.urdf", {}),
    "bolt_sagittal": (ROBOTS / "bolt" / "bolt.urdf", {"lock_nonplanar": True}),
}


def pinocchio_model(path, ours):
    """Pinocchio's model of the file, with the joints that ours locked locked at 0."""
    full = pin.buildModelFromUrdf(str(path))
    locked = [full.getJointId(n) for n in list(full.names)[1:] if n not in ours.joint_names]
    return pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full


class Mapping:
    """Our joint k is Pinocchio's joint of the same name: its q entries and its v index."""

    def __init__(self, pm, ours):
        assert sorted(list(pm.names)[1:]) == sorted(ours.joint_names)
        assert pm.nv == ours.nq
        self.pm = pm
        self.joints = [pm.joints[pm.getJointId(name)] for name in ours.joint_names]
        self.v = np.array([j.idx_v for j in self.joints])

    def q(self, q):
        out = pin.neutral(self.pm)
        for j, x in zip(self.joints, q):
            if j.nq == 1:
                out[j.idx_q] = x
            else:  # a continuous joint: (cos, sin)
                out[j.idx_q : j.idx_q + 2] = np.cos(x), np.sin(x)
        return out

    def v_of(self, x):
        out = np.zeros(self.pm.nv)
        out[self.v] = x
        return out

    def ours(self, x):
        return np.asarray(x)[self.v]


def compare(ours, pm, rng, states=4):
    mapping = Mapping(pm, ours)
    pd, data = pm.createData(), ours.data()
    n = ours.nq
    scale = []
    for _ in range(states):
        q, qd, qdd, tau = rng.uniform(-1.5, 1.5, size=(4, n))
        pq, pv = mapping.q(q), mapping.v_of(qd)
        h_pin = pin.crba(pm, pd, pq)
        h_pin = np.triu(h_pin) + np.triu(h_pin, 1).T
        h = planar.crba(ours, data, q)
        np.testing.assert_allclose(h, h_pin[np.ix_(mapping.v, mapping.v)], rtol=1e-11, atol=1e-11 * np.abs(h).max())
        tau_pin = mapping.ours(pin.rnea(pm, pd, pq, pv, mapping.v_of(qdd)))
        tau_ours = planar.rnea(ours, data, q, qd, qdd)
        np.testing.assert_allclose(tau_ours, tau_pin, rtol=1e-10, atol=1e-10 * (1 + np.abs(tau_pin).max()))
        qdd_pin = mapping.ours(pin.aba(pm, pd, pq, pv, mapping.v_of(tau)))
        qdd_ours = planar.aba(ours, data, q, qd, tau)
        np.testing.assert_allclose(qdd_ours, qdd_pin, rtol=1e-8, atol=1e-8 * (1 + np.abs(qdd_pin).max()))
        scale.append(np.abs(h).max())
    # the comparison is not vacuous: the robot has inertia
    assert min(scale) > 0


@pytest.mark.parametrize("name", URDFS)
def test_urdf_robots_against_pinocchio(name, rng):
    path, options = URDFS[name]
    ours = planar.Model.from_urdf(path, **options)
    compare(ours, pinocchio_model(path, ours), rng)


def revolute_chain(n):
    """planar.models.revolute_chain(n) in Pinocchio: revolute-z joints 0.3 m apart along x, 1 kg
    links with the centre mid-link and 0.01 kg m^2 about it, gravity along -y."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    parent = 0
    for k in range(n):
        placement = pin.SE3(np.eye(3), np.array([0.0 if k == 0 else 0.3, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{k + 1}")
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.array([0.15, 0.0, 0.0]), np.eye(3) * 0.01), pin.SE3.Identity())
    return model


@pytest.mark.parametrize("n", [3, 12, 48])
def test_revolute_chains_against_pinocchio(n, rng):
    compare(planar.models.revolute_chain(n), revolute_chain(n), rng, states=2)

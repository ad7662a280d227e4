"""Models pickle as their recipe and unpickle into the same model."""

import pickle
import shutil

import numpy as np
import pytest

import planar
from conftest import DATA

READY = {
    "triple_pendulum": planar.models.triple_pendulum,
    "double_pendulum": planar.models.double_pendulum,
    "upright_chain": lambda: planar.models.upright_chain([0.3, 0.5], [1.5, 0.25]),
    "revolute_chain": lambda: planar.models.revolute_chain(5),
    "sagittal_biped": planar.models.sagittal_biped,
    "bolt": lambda: planar.Model.from_urdf(
        DATA / "robots" / "bolt" / "bolt.urdf", plane=(0, -1, 0), lock={"FL_KFE": 0.2}, lock_nonplanar=True,
        floating=True,
    ),
}


def same_dynamics(a, b, rng):
    assert a.nq == b.nq and a.joint_names == b.joint_names and a.body_names == b.body_names
    da, db = a.data(), b.data()
    q, qd, tau = rng.normal(size=(3, a.nq))
    np.testing.assert_array_equal(planar.crba(a, da, q), planar.crba(b, db, q))
    np.testing.assert_array_equal(planar.aba(a, da, q, qd, tau), planar.aba(b, db, q, qd, tau))


@pytest.mark.parametrize("name", READY)
def test_round_trip(name, rng):
    model = READY[name]()
    again = pickle.loads(pickle.dumps(model))
    assert isinstance(again, planar.Model)
    same_dynamics(model, again, rng)


def test_urdf_model_keeps_its_text(tmp_path, rng):
    path = tmp_path / "pendulum.urdf"
    shutil.copy(DATA / "triple_pendulum_pos_y.urdf", path)
    model = planar.Model.from_urdf(path)
    blob = pickle.dumps(model)
    path.unlink()
    same_dynamics(model, pickle.loads(blob), rng)


def test_state_is_checked():
    _, (state,) = planar.models.triple_pendulum().__reduce__()
    assert state == {"format": 1, "kind": "triple_pendulum"}
    with pytest.raises(planar.ModelError, match="format 2"):
        planar.Model._from_state({**state, "format": 2})
    with pytest.raises(planar.ModelError, match="unknown kind `pendulum`"):
        planar.Model._from_state({**state, "kind": "pendulum"})
    with pytest.raises(planar.ModelError, match="no `n`"):
        planar.Model._from_state({"format": 1, "kind": "revolute_chain"})

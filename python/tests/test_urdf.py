"""Models from the repository's URDF files and their load options."""

import numpy as np
import pytest

import planar
from conftest import DATA

BOLT = DATA / "robots" / "bolt" / "bolt.urdf"


@pytest.mark.parametrize("name", ["triple_pendulum_neg_y.urdf", "triple_pendulum_pos_y.urdf"])
def test_urdf_pendulum_equals_the_code_model(name, rng):
    urdf = planar.Model.from_urdf(DATA / name)
    code = planar.models.triple_pendulum()
    assert urdf.nq == 3
    assert urdf.joint_names == code.joint_names == ["q1", "q2", "q3"]
    du, dc = urdf.data(), code.data()
    for _ in range(3):
        q, qd = rng.normal(size=(2, 3))
        np.testing.assert_allclose(planar.crba(urdf, du, q), planar.crba(code, dc, q), atol=1e-12)
        np.testing.assert_allclose(
            planar.bias_forces(urdf, du, q, qd), planar.bias_forces(code, dc, q, qd), atol=1e-12
        )


def test_plane_given_as_name_or_normal_is_the_detected_one():
    auto = planar.Model.from_urdf(str(DATA / "triple_pendulum_neg_y.urdf"))
    for plane in ["xz", (0.0, -1.0, 0.0), [0, -1, 0]]:
        m = planar.Model.from_urdf(DATA / "triple_pendulum_neg_y.urdf", plane=plane)
        q = [0.3, 0.2, -0.1]
        np.testing.assert_allclose(planar.crba(m, m.data(), q), planar.crba(auto, auto.data(), q), atol=1e-14)


def test_bolt_options():
    with pytest.raises(planar.UrdfError, match="not planar"):
        planar.Model.from_urdf(BOLT)
    sagittal = planar.Model.from_urdf(BOLT, lock_nonplanar=True)
    assert sagittal.nq == 4
    assert sagittal.joint_names == ["FL_HFE", "FL_KFE", "FR_HFE", "FR_KFE"]
    floating = planar.Model.from_urdf(BOLT, lock_nonplanar=True, floating=True)
    assert floating.nq == 7
    locked = planar.Model.from_urdf(BOLT, lock={"FL_HAA": 0.0, "FR_HAA": 0.0})
    assert locked.joint_names == sagittal.joint_names
    by_name = planar.Model.from_urdf(BOLT, lock=["FL_HAA", "FR_HAA"])
    q = [0.1, -0.5, 0.2, 0.4]
    h = planar.crba(locked, locked.data(), q)
    np.testing.assert_array_equal(planar.crba(by_name, by_name.data(), q), h)
    np.testing.assert_allclose(planar.crba(sagittal, sagittal.data(), q), h, atol=1e-14)
    knee_locked = planar.Model.from_urdf(BOLT, lock_nonplanar=True, lock={"FL_KFE": 0.3})
    assert knee_locked.joint_names == ["FL_HFE", "FR_HFE", "FR_KFE"]
    assert knee_locked.joint_index("FR_KFE") == 2


def test_from_urdf_string_equals_from_file():
    path = DATA / "triple_pendulum_neg_y.urdf"
    a = planar.Model.from_urdf(path)
    b = planar.Model.from_urdf_string(path.read_text())
    q = [0.4, -0.3, 1.2]
    np.testing.assert_array_equal(planar.crba(a, a.data(), q), planar.crba(b, b.data(), q))

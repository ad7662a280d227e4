"""Every error path: shapes, non-finite entries, data of another model, bad models and URDFs.
Every exception is a ValueError and carries the engine's message."""

import numpy as np
import pytest

import planar
from conftest import DATA


@pytest.fixture
def pendulum():
    model = planar.models.triple_pendulum()
    return model, model.data()


def test_hierarchy():
    for e in [planar.ModelError, planar.UrdfError, planar.InputError, planar.DynamicsError, planar.LoopError]:
        assert issubclass(e, planar.PlanarError)
    assert issubclass(planar.UrdfError, planar.ModelError)
    assert issubclass(planar.PlanarError, ValueError)
    assert planar.UrdfError.__module__ == "planar"


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda m, d, bad, ok: planar.crba(m, d, bad), "q"),
        (lambda m, d, bad, ok: planar.rnea(m, d, ok, bad, ok), "qd"),
        (lambda m, d, bad, ok: planar.rnea(m, d, ok, ok, bad), "qdd"),
        (lambda m, d, bad, ok: planar.aba(m, d, ok, ok, bad), "tau"),
        (lambda m, d, bad, ok: planar.bias_forces(m, d, bad, ok), "q"),
        (lambda m, d, bad, ok: planar.gravity_forces(m, d, bad), "q"),
        (lambda m, d, bad, ok: planar.center_of_mass(m, d, bad), "q"),
        (lambda m, d, bad, ok: planar.forward_kinematics(m, d, bad), "q"),
        (lambda m, d, bad, ok: planar.kinetic_energy(m, d, ok, bad), "qd"),
    ],
)
@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((3, 1)), np.zeros(4), 0.5])
def test_wrong_shape_names_the_argument_and_the_shape(pendulum, call, name, bad):
    model, data = pendulum
    with pytest.raises(planar.InputError) as info:
        call(model, data, bad, np.zeros(3))
    message = str(info.value)
    assert message.startswith(f"{name}: expected shape (3,), got ")
    assert isinstance(info.value, ValueError)


def test_not_an_array(pendulum):
    model, data = pendulum
    with pytest.raises(planar.InputError, match=r"^q: expected a float64 array of shape \(3,\)"):
        planar.crba(model, data, ["a", "b", "c"])


def test_non_finite_entry_is_the_engines_error(pendulum):
    model, data = pendulum
    with pytest.raises(planar.InputError, match=r"^non-finite value in qd at index 1$"):
        planar.aba(model, data, np.zeros(3), [0.0, np.nan, 0.0], np.zeros(3))
    with pytest.raises(planar.InputError, match="non-finite value in q at index 2"):
        planar.crba(model, data, [0.0, 0.0, np.inf])


def test_data_of_another_model(pendulum):
    model, _ = pendulum
    other = planar.models.triple_pendulum().data()
    with pytest.raises(planar.InputError, match="^data: this Data was made by another model"):
        planar.crba(model, other, np.zeros(3))
    with pytest.raises(TypeError):
        planar.crba(model, "not data", np.zeros(3))


def test_batch_shapes(pendulum):
    model, _ = pendulum
    q = np.zeros((5, 3))
    with pytest.raises(planar.InputError, match=r"^Q: expected shape \(N, 3\), got \(5, 2\)$"):
        planar.crba_batch(model, np.zeros((5, 2)))
    with pytest.raises(planar.InputError, match=r"^Q: expected shape \(N, 3\), got \(3,\)$"):
        planar.aba_batch(model, np.zeros(3), q, q)
    with pytest.raises(planar.InputError, match=r"^QD: expected shape \(5, 3\), got \(4, 3\)$"):
        planar.aba_batch(model, q, np.zeros((4, 3)), q)
    with pytest.raises(planar.InputError, match=r"^TAU: expected shape \(5, 3\)"):
        planar.aba_batch(model, q, q, np.zeros((5, 4)))
    with pytest.raises(planar.InputError, match=r"^QDD: expected shape \(5, 3\)"):
        planar.rnea_batch(model, q, q, np.zeros((5, 3, 1)))


def test_batch_error_names_the_lowest_bad_row(pendulum):
    model, _ = pendulum
    q = np.zeros((64, 3))
    q[40, 1] = np.nan
    q[17, 0] = np.inf
    with pytest.raises(planar.InputError, match=r"^row 17: non-finite value in q at index 0$"):
        planar.aba_batch(model, q, np.zeros((64, 3)), np.zeros((64, 3)))


def test_bad_urdf_path():
    with pytest.raises(planar.UrdfError, match="no_such_robot.urdf"):
        planar.Model.from_urdf(DATA / "no_such_robot.urdf")


@pytest.mark.parametrize(
    "name, fragment",
    [
        ("bad_xml.urdf", "malformed URDF"),
        ("cycle.urdf", "cycle"),
        ("two_roots.urdf", "root"),
        ("negative_mass.urdf", "mass"),
        ("nonplanar.urdf", "not planar"),
        ("robot.urdf.xacro", "xacro"),
    ],
)
def test_malformed_urdfs(name, fragment):
    with pytest.raises(planar.UrdfError) as info:
        planar.Model.from_urdf(DATA / "malformed" / name)
    assert fragment in str(info.value)


def test_urdf_options():
    path = DATA / "triple_pendulum_neg_y.urdf"
    with pytest.raises(planar.UrdfError, match="invalid option plane"):
        planar.Model.from_urdf(path, plane="sideways")
    with pytest.raises(planar.UrdfError, match="invalid option plane"):
        planar.Model.from_urdf(path, plane=(0.0, 0.0, 0.0))
    with pytest.raises(planar.UrdfError, match="invalid option lock"):
        planar.Model.from_urdf(path, lock="q1")
    with pytest.raises(planar.UrdfError, match="invalid option locks"):
        planar.Model.from_urdf(path, lock={"q1": float("nan")})
    with pytest.raises(planar.UrdfError, match="nosuch"):
        planar.Model.from_urdf(path, lock={"nosuch": 0.0})
    with pytest.raises(planar.UrdfError, match="must start with"):
        planar.Model.from_urdf_string(str(path))


def test_bad_ready_made_models():
    with pytest.raises(planar.ModelError, match="zero mass"):
        planar.models.upright_chain([1.0, 1.0], [1.0, 0.0])
    with pytest.raises(planar.ModelError, match="of one length"):
        planar.models.upright_chain([1.0, 1.0], [1.0])
    with pytest.raises(planar.ModelError, match="non-finite"):
        planar.models.upright_chain([float("nan")], [1.0])
    with pytest.raises(planar.ModelError, match=r"1\.\.=10000"):
        planar.models.revolute_chain(0)
    with pytest.raises(planar.ModelError, match="unknown joint `nope`"):
        planar.models.triple_pendulum().joint_index("nope")

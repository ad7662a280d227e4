"""ModelBuilder and JointSpec: models composed in Python equal the ready-made ones, each joint
type and edit against a closed form or an identity, pickling of built models, and every error."""

import math
import pickle

import numpy as np
import pytest

import planar
from conftest import DATA
from planar import JointSpec, ModelBuilder

G = 9.81


def triple_pendulum_builder():
    """The paper's triple pendulum as planar.models builds it: point masses at the link ends."""
    b = ModelBuilder()
    parent, prev = "world", 0.0
    for k, (length, mass) in enumerate(zip([0.2, 0.25, 0.35], [0.7, 0.5, 0.3])):
        b.add_body(f"link{k + 1}", parent, JointSpec.revolute(f"q{k + 1}").at(0.0, prev), mass=mass, com=(0.0, length))
        parent, prev = f"link{k + 1}", length
    return b.add_frame("tip", parent, at=(0.0, prev))


def same_model(a, b, rng, exact=True):
    assert a.nq == b.nq and a.joint_names == b.joint_names and a.body_names == b.body_names
    assert a.frame_names == b.frame_names and a.parents == b.parents and a.gravity == b.gravity
    da, db = a.data(), b.data()
    check = np.testing.assert_array_equal if exact else lambda x, y: np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14)
    for _ in range(3):
        q, qd, qdd = rng.normal(size=(3, a.nq))
        check(planar.crba(a, da, q), planar.crba(b, db, q))
        check(planar.rnea(a, da, q, qd, qdd), planar.rnea(b, db, q, qd, qdd))
        check(planar.aba(a, da, q, qd, qdd), planar.aba(b, db, q, qd, qdd))


def test_triple_pendulum_from_the_builder_is_the_ready_made_one(rng):
    same_model(triple_pendulum_builder().build(), planar.models.triple_pendulum(), rng)


@pytest.mark.parametrize("n", [1, 5, 12])
def test_revolute_chain_from_the_builder_is_the_ready_made_one(n, rng):
    b = ModelBuilder(gravity=(0.0, -9.81))
    parent = "world"
    for k in range(n):
        joint = JointSpec.revolute(f"j{k + 1}", at=(0.0 if k == 0 else 0.3, 0.0))
        b.add_body(f"b{k + 1}", parent, joint, mass=1.0, com=(0.15, 0.0), inertia=0.01)
        parent = f"b{k + 1}"
    same_model(b.build(), planar.models.revolute_chain(n), rng)


def test_methods_chain_and_build_leaves_the_builder_usable():
    b = ModelBuilder()
    assert b.add_body("a", "world", JointSpec.revolute("ja"), mass=1.0, com=(0.5, 0.0)) is b
    assert b.add_frame("f", "a", at=(1.0, 0.0)) is b
    first = b.build()
    b.add_body("c", "a", JointSpec.revolute("jc", at=(1.0, 0.0)), mass=2.0, com=(0.5, 0.0))
    assert first.nq == 1 and b.build().nq == 2
    assert b.has_link("a") and b.has_link("world") and not b.has_link("zzz")
    copy = b.copy()
    copy.add_body("d", "c", JointSpec.revolute("jd"), mass=1.0, com=(0.1, 0.0))
    assert b.build().nq == 2 and copy.build().nq == 3


def test_joint_spec_values():
    j = JointSpec.prismatic("s", (0.0, 2.0), at=(1.0, 2.0), theta=0.5, lower=-1.0, upper=1.0, effort=10.0,
                            velocity=3.0, damping=0.2, friction=0.1, armature=0.05)
    assert j.name == "s" and j.kind == "prismatic" and j.axis == [0.0, 2.0]
    assert j.origin == pytest.approx((1.0, 2.0, 0.5), abs=1e-15)
    assert (j.lower, j.upper, j.effort, j.velocity) == (-1.0, 1.0, 10.0, 3.0)
    assert (j.damping, j.friction, j.armature) == (0.2, 0.1, 0.05)
    moved = j.at(3.0, 4.0)
    assert moved.origin == pytest.approx((3.0, 4.0, 0.5), abs=1e-15) and j.origin[0] == 1.0
    assert j.at_pose(0.0, 0.0, -1.0).origin == pytest.approx((0.0, 0.0, -1.0), abs=1e-15)
    r = JointSpec.revolute("r")
    assert r.kind == "revolute" and r.axis is None and r.lower == -math.inf and r.effort == math.inf
    assert JointSpec.revolute_cw("r").kind == "revolute_cw" and JointSpec.fixed("w").kind == "fixed"
    assert JointSpec.revolute("r") == r and JointSpec.revolute("r", damping=1.0) != r
    assert repr(r) == 'JointSpec.revolute("r", at=(0, 0), theta=0)'


def test_prismatic_joint_closed_form():
    # a 2 kg slider along y with a 0.1 kg m^2 rotor: H = m + armature, G = m g, aba = (tau - m g) / H
    model = ModelBuilder().add_body("s", "world", JointSpec.prismatic("y", (0.0, 5.0), armature=0.1), mass=2.0).build()
    d = model.data()
    assert planar.crba(model, d, [0.3])[0, 0] == pytest.approx(2.1, rel=1e-15)
    assert planar.gravity_forces(model, d, [0.3])[0] == pytest.approx(2.0 * G, rel=1e-15)
    assert planar.aba(model, d, [0.3], [1.0], [30.0])[0] == pytest.approx((30.0 - 2.0 * G) / 2.1, rel=1e-14)
    assert planar.potential_energy(model, d, [0.3]) == pytest.approx(2.0 * G * 0.3, rel=1e-14)


def test_revolute_cw_mirrors_revolute(rng):
    ccw = planar.models.triple_pendulum()
    b = ModelBuilder.from_model(ccw).set_joint_type("q1", "revolute_cw")
    cw = b.build()
    flip = np.diag([-1.0, 1.0, 1.0])
    dc, dw = ccw.data(), cw.data()
    for _ in range(3):
        q = rng.normal(size=3)
        np.testing.assert_allclose(planar.crba(cw, dw, q), flip @ planar.crba(ccw, dc, flip @ q) @ flip, atol=1e-15)
        np.testing.assert_allclose(planar.gravity_forces(cw, dw, q), flip @ planar.gravity_forces(ccw, dc, flip @ q),
                                   atol=1e-14)


def test_fixed_joint_welds_the_inertia_and_names_a_frame(rng):
    # a rod of two welded halves equals one body with the combined mass properties
    welded = (
        ModelBuilder()
        .add_body("a", "world", JointSpec.revolute("j"), mass=1.0, com=(0.25, 0.0), inertia=0.02)
        .add_body("b", "a", JointSpec.fixed("weld", at=(0.5, 0.0), theta=math.pi / 2), mass=3.0, com=(0.0, -0.1),
                  inertia=0.05)
        .build()
    )
    # b's centre in a's coordinates: (0.5, 0) + R(pi/2) (0, -0.1) = (0.6, 0)
    m, cx = 4.0, (1.0 * 0.25 + 3.0 * 0.6) / 4.0
    i_c = 0.02 + 1.0 * (0.25 - cx) ** 2 + 0.05 + 3.0 * (0.6 - cx) ** 2
    single = ModelBuilder().add_body("a", "world", JointSpec.revolute("j"), mass=m, com=(cx, 0.0), inertia=i_c).build()
    assert welded.nq == 1 and "b" in welded.frame_names
    q = rng.normal(size=1)
    np.testing.assert_allclose(planar.crba(welded, welded.data(), q), planar.crba(single, single.data(), q), rtol=1e-14)
    np.testing.assert_allclose(planar.gravity_forces(welded, welded.data(), q),
                               planar.gravity_forces(single, single.data(), q), rtol=1e-14)


def test_floating_base_closed_form():
    model = ModelBuilder(gravity=(0.0, -2.0)).add_floating_base("torso", mass=3.0, com=(0.1, 0.2), inertia=0.4).build()
    assert model.joint_names == ["torso_x", "torso_y", "torso_theta"]
    assert model.body_names == ["world", "torso_x", "torso_y", "torso"]
    d = model.data()
    theta = 0.7
    h = planar.crba(model, d, [1.0, 2.0, theta])
    # the body's origin moves with (x, y); its centre at R(theta) c
    c = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]]) @ [0.1, 0.2]
    expected = np.array([[3.0, 0.0, -3.0 * c[1]], [0.0, 3.0, 3.0 * c[0]],
                         [-3.0 * c[1], 3.0 * c[0], 0.4 + 3.0 * (0.1**2 + 0.2**2)]])
    np.testing.assert_allclose(h, expected, atol=1e-15)
    np.testing.assert_allclose(planar.gravity_forces(model, d, [1.0, 2.0, theta]), [0.0, 6.0, 6.0 * c[0]], atol=1e-14)


def test_gravity_property():
    b = ModelBuilder(gravity=[1.0, -3.0])
    assert b.gravity == [1.0, -3.0]
    b.gravity = (0.0, -1.62)
    b.add_body("a", "world", JointSpec.prismatic("y", (0, 1)), mass=2.0)
    model = b.build()
    assert model.gravity == [0.0, -1.62]
    assert ModelBuilder.from_model(model).gravity == [0.0, -1.62]


def test_armature_adds_to_the_diagonal(rng):
    base = planar.models.revolute_chain(3)
    b = ModelBuilder.from_model(base)
    model = (
        ModelBuilder()
        .add_body("b1", "world", JointSpec.revolute("j1", armature=0.5), mass=1.0, com=(0.15, 0.0), inertia=0.01)
        .add_body("b2", "b1", JointSpec.revolute("j2", at=(0.3, 0.0)), mass=1.0, com=(0.15, 0.0), inertia=0.01)
        .add_body("b3", "b2", JointSpec.revolute("j3", at=(0.3, 0.0), armature=0.25), mass=1.0, com=(0.15, 0.0),
                  inertia=0.01)
        .build()
    )
    q = rng.normal(size=3)
    np.testing.assert_allclose(planar.crba(model, model.data(), q),
                               planar.crba(base, base.data(), q) + np.diag([0.5, 0.0, 0.25]), atol=1e-15)
    same_model(b.build(), base, rng)


def test_scale_lengths_scales_h_by_the_square(rng):
    base = planar.models.revolute_chain(4)
    big = ModelBuilder.from_model(base).scale_lengths(2.0).build()
    q = rng.normal(size=4)
    np.testing.assert_allclose(planar.crba(big, big.data(), q), 4.0 * planar.crba(base, base.data(), q), rtol=1e-14)
    np.testing.assert_allclose(planar.gravity_forces(big, big.data(), q),
                               2.0 * planar.gravity_forces(base, base.data(), q), rtol=1e-13, atol=1e-14)


def test_insert_base_joint_puts_a_carriage_under_the_robot(rng):
    pendulum = planar.models.triple_pendulum()
    cart = ModelBuilder.from_model(pendulum).insert_base_joint("cart", JointSpec.prismatic("x", (1.0, 0.0))).build()
    assert cart.joint_names == ["x", "q1", "q2", "q3"] and cart.body_names[1] == "cart"
    q = rng.normal(size=3)
    h = planar.crba(cart, cart.data(), np.concatenate([[0.4], q]))
    np.testing.assert_allclose(h[1:, 1:], planar.crba(pendulum, pendulum.data(), q), atol=1e-15)
    assert h[0, 0] == pytest.approx(pendulum.total_mass, rel=1e-15)


def test_set_inertia_and_limits():
    b = ModelBuilder.from_model(planar.models.triple_pendulum())
    b.set_inertia("link3", mass=0.6, com=(0.0, 0.35)).set_joint_limits("q2", lower=-1.0, upper=2.0)
    b.set_joint_limits("q2", effort=5.0)
    model = b.build()
    assert model.total_mass == pytest.approx(0.7 + 0.5 + 0.6, rel=1e-15)
    _, (state,) = model.__reduce__()
    limits = {body[2]: body[7] for body in state["bodies"]}
    assert limits["q2"] == [-1.0, 2.0, math.inf, 5.0]
    assert limits["q1"] == [-math.inf, math.inf, math.inf, math.inf]


def rich_builder():
    """Every kind of joint, frames, a loop joint with a motor and a coupling."""
    b = ModelBuilder(gravity=(0.3, -9.0))
    b.add_floating_base("torso", mass=5.0, com=(0.0, 0.1), inertia=0.2)
    b.add_body("arm", "torso", JointSpec.revolute_cw("shoulder", at=(0.1, 0.2), theta=0.3, lower=-1.0, upper=1.0,
                                                     damping=0.1, armature=0.01), mass=1.0, com=(0.2, 0.0), inertia=0.01)
    b.add_body("hand", "arm", JointSpec.fixed("wrist", at=(0.4, 0.0), theta=0.2), mass=0.3, com=(0.05, 0.0))
    b.add_body("slide", "hand", JointSpec.prismatic("finger", (0.6, 0.8), friction=0.2), mass=0.1, com=(0.01, 0.0),
               inertia=1e-4)
    b.add_body("leg", "torso", JointSpec.revolute("hip"), mass=2.0, com=(0.0, -0.3), inertia=0.05)
    b.add_frame("tool", "hand", at=(0.1, 0.0), theta=-0.4)
    b.add_loop_joint("strut", "revolute", "leg", "arm", at_a=(0.0, -0.5), at_b=(0.3, 0.0))
    b.set_loop_joint_actuated("strut", effort=20.0)
    b.add_coupling("finger", "hip", 0.5, 0.1)
    return b


def test_built_models_pickle_as_their_description(rng):
    model = rich_builder().build()
    assert model.frame_names == ["hand", "tool"]
    blob = pickle.dumps(model)
    again = pickle.loads(blob)
    same_model(model, again, rng)
    _, (state,) = model.__reduce__()
    _, (state_again,) = again.__reduce__()
    assert state["kind"] == "description" and state == state_again
    assert state["loop_joints"][0][0] == "strut" and state["loop_joints"][0][7] is True
    assert state["couplings"] == [(model.joint_index("finger"), model.joint_index("hip"), 0.5, 0.1)]
    loops, loops_again = planar.Loops(model), planar.Loops(again)
    q = rng.normal(size=model.nq)
    np.testing.assert_array_equal(loops.residual(q), loops_again.residual(q))
    # a builder-made triple pendulum pickles into the same dynamics as the ready-made one
    same_model(pickle.loads(pickle.dumps(triple_pendulum_builder().build())), planar.models.triple_pendulum(), rng)


def test_description_state_is_checked():
    _, (state,) = planar.models.four_bar().__reduce__()
    with pytest.raises(planar.ModelError, match="format"):
        planar.Model._from_state({**state, "format": 9})
    with pytest.raises(planar.ModelError, match="no `bodies`"):
        planar.Model._from_state({k: v for k, v in state.items() if k != "bodies"})
    with pytest.raises(planar.ModelError, match="`frames` has the wrong type"):
        planar.Model._from_state({**state, "frames": 3})
    bad_parent = [list(b) for b in state["bodies"]]
    bad_parent[0][1] = 5
    with pytest.raises(planar.ModelError, match="parent 5 is not an earlier body"):
        planar.Model._from_state({**state, "bodies": [tuple(b) for b in bad_parent]})
    bad_kind = [list(b) for b in state["bodies"]]
    bad_kind[1][3] = "helical"
    with pytest.raises(planar.ModelError, match="unknown joint type `helical`"):
        planar.Model._from_state({**state, "bodies": [tuple(b) for b in bad_kind]})
    negative = [list(b) for b in state["bodies"]]
    negative[0][6] = [-1.0, 0.0, 0.0, 0.0]
    with pytest.raises(planar.ModelError, match="negative mass"):
        planar.Model._from_state({**state, "bodies": [tuple(b) for b in negative]})


def one_body():
    return ModelBuilder().add_body("a", "world", JointSpec.revolute("ja"), mass=1.0, com=(0.5, 0.0))


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda b: b.add_body("a", "world", JointSpec.revolute("jb"), mass=1.0), "duplicate body name `a`"),
        (lambda b: b.add_body("b", "world", JointSpec.revolute("ja"), mass=1.0), "duplicate joint name `ja`"),
        (lambda b: b.add_body("b", "nowhere", JointSpec.revolute("jb"), mass=1.0), "body `b`: unknown parent `nowhere`"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb"), mass=-1.0), "body `b`: invalid inertia: negative mass"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb"), mass=1.0, inertia=-0.1),
         "body `b`: invalid inertia: negative rotational inertia"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb"), mass=math.nan), "non-finite value in inertia at body `b`"),
        (lambda b: b.add_body("b", "a", JointSpec.prismatic("jb", (0.0, 0.0)), mass=1.0),
         "joint `jb`: zero-length prismatic axis"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb", lower=1.0, upper=0.0), mass=1.0),
         "joint `jb`: lower limit 1 above upper limit 0"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb", damping=-1.0), mass=1.0), "joint `jb`: negative damping"),
        (lambda b: b.add_body("b", "a", JointSpec.revolute("jb", at=(math.inf, 0.0)), mass=1.0),
         "non-finite value in joint origin at joint `jb`"),
        (lambda b: b.add_frame("f", "nowhere"), "unknown link `nowhere`"),
        (lambda b: b.add_frame("f", "a").add_frame("f", "a"), "duplicate frame name `f`"),
        (lambda b: b.add_loop_joint("l", "helical", "a", "world"), 'unknown loop joint type "helical"'),
        (lambda b: b.add_loop_joint("l", "prismatic", "a", "world"), "a prismatic loop joint needs an axis"),
        (lambda b: b.add_loop_joint("l", "revolute", "a", "world", axis=(1, 0)), "a revolute loop joint takes no axis"),
        (lambda b: b.add_loop_joint("l", "revolute", "a", "a"), "both sides of the loop joint are on the same body"),
        (lambda b: b.add_loop_joint("l", "weld", "a", "world").set_loop_joint_actuated("l"), "a weld cannot be actuated"),
        (lambda b: b.set_loop_joint_actuated("nope"), "unknown loop joint `nope`"),
        (lambda b: b.add_coupling("ja", "nope"), "unknown joint `nope`"),
        (lambda b: b.add_coupling("ja", "ja"), "a joint cannot mimic itself"),
        (lambda b: b.set_joint_limits("nope", lower=0.0), "unknown joint `nope`"),
        (lambda b: b.set_joint_limits("ja", lower=2.0, upper=1.0), "lower limit 2 above upper limit 1"),
        (lambda b: b.set_joint_type("ja", "helical"), 'unknown joint type "helical"'),
        (lambda b: b.set_joint_type("ja", "prismatic"), "a prismatic joint needs an axis"),
        (lambda b: b.set_inertia("nope", mass=1.0), "unknown body `nope`"),
        (lambda b: b.scale_lengths(-2.0), "length scale: must be positive and finite, got -2"),
        (lambda b: b.insert_base_joint("cart", JointSpec.fixed("x")), "a base joint must move"),
        (lambda b: b.insert_base_joint("a", JointSpec.revolute("x")), "duplicate body name `a`"),
        (lambda b: b.add_floating_base("a", mass=1.0), "duplicate body name `a_x`|duplicate"),
    ],
)
def test_builder_errors_are_model_errors_naming_the_culprit(edit, message):
    with pytest.raises(planar.ModelError, match=message):
        edit(one_body())


def test_a_floating_base_that_fails_adds_nothing():
    b = one_body()
    with pytest.raises(planar.ModelError, match="torso"):
        b.add_floating_base("torso", mass=-1.0)
    assert not (b.has_link("torso_x") or b.has_link("torso_y") or b.has_link("torso"))
    assert b.build().nq == 1
    assert b.add_floating_base("torso", mass=2.0, inertia=0.1).build().joint_names[1:] == [
        "torso_x",
        "torso_y",
        "torso_theta",
    ]


def test_build_errors():
    massless = ModelBuilder().add_body("a", "world", JointSpec.revolute("ja"))
    with pytest.raises(planar.ModelError, match="joint `ja`: the subtree it moves has zero mass"):
        massless.build()
    point = ModelBuilder().add_body("a", "world", JointSpec.revolute("ja"), mass=1.0)
    with pytest.raises(planar.ModelError, match="zero rotational inertia"):
        point.build()
    b = one_body()
    b.gravity = (math.nan, 0.0)
    with pytest.raises(planar.ModelError, match="non-finite value in gravity"):
        b.build()


def test_wrong_argument_types_are_type_errors():
    with pytest.raises(TypeError, match="com"):
        ModelBuilder().add_body("a", "world", JointSpec.revolute("ja"), mass=1.0, com="xy")
    with pytest.raises(TypeError, match="joint"):
        ModelBuilder().add_body("a", "world", "revolute", mass=1.0)
    with pytest.raises((TypeError, ValueError), match="com"):
        ModelBuilder().add_body("a", "world", JointSpec.revolute("ja"), mass=1.0, com=(1.0, 2.0, 3.0))


URDF_ROBOTS = {
    "fixed_inertials": ("fixed_inertials.urdf", {}),
    "gripper (a mimic coupling)": ("gripper.urdf", {}),
    "four_bar (a loop joint)": ("four_bar.urdf", {}),
    "mesh_shapes (seven frames)": ("mesh_shapes.urdf", {}),
    "solo": ("robots/solo/solo.urdf", {}),
    "bolt, floating": ("robots/bolt/bolt.urdf", {"lock_nonplanar": True, "floating": True}),
}


@pytest.mark.parametrize("name", URDF_ROBOTS)
def test_urdf_robots_through_the_builder_and_pickle_are_the_same_model(name, rng):
    path, options = URDF_ROBOTS[name]
    robot = planar.Model.from_urdf(DATA / path, **options)
    rebuilt = ModelBuilder.from_model(robot).build()
    again = pickle.loads(pickle.dumps(rebuilt))
    same_model(robot, rebuilt, rng)
    same_model(robot, again, rng)
    assert rebuilt.__reduce__()[1][0] == again.__reduce__()[1][0]
    q = rng.normal(size=robot.nq)
    np.testing.assert_array_equal(planar.Loops(again).residual(q), planar.Loops(robot).residual(q))

"""Kinematic loops from Python: assembly and velocities against the linkages' closed forms, the
projection's identities, forward dynamics by projection against KKT and against the tree's own
equation of motion, energy, inverse dynamics against virtual work, and every error."""

import math
import pickle

import numpy as np
import pytest

import planar

A, B, C, D = 1.0, 3.0, 2.5, 2.8


def freudenstein(theta2, open=True):
    """The four-bar's configuration at crank angle theta2 from the two circles' intersection."""
    p = np.array([A * math.cos(theta2), A * math.sin(theta2)])  # the crank's tip
    o = np.array([D, 0.0])  # the rocker's pivot
    dist = np.linalg.norm(o - p)
    along = (B**2 - C**2 + dist**2) / (2 * dist)
    h = math.sqrt(B**2 - along**2)
    u = (o - p) / dist
    normal = np.array([-u[1], u[0]])
    # the open branch has the coupler's tip above the line from the crank's tip to the pivot
    tip = p + along * u + (h if open else -h) * normal
    theta3 = math.atan2(tip[1] - p[1], tip[0] - p[0])
    theta4 = math.atan2(tip[1] - o[1], tip[0] - o[0])
    return np.array([theta2, math.remainder(theta3 - theta2, 2 * math.pi), theta4])


def slider(theta, r=0.3, l=1.0, e=0.1):
    """The slider-crank's q = [theta, rod relative to the crank, s] with the slider ahead."""
    dy = e - r * math.sin(theta)
    s = r * math.cos(theta) + math.sqrt(l**2 - dy**2)
    rod = math.atan2(dy, s - r * math.cos(theta))
    return np.array([theta, rod - theta, s])


@pytest.fixture
def four_bar():
    model = planar.models.four_bar()
    return model, planar.Loops(model, independent=["crank"])


def wrapped(q):
    return np.array([math.remainder(x, 2 * math.pi) for x in q])


def test_four_bar_shape(four_bar):
    model, loops = four_bar
    assert model.joint_names == ["crank", "coupler", "rocker"]
    assert loops.n_constraints == 2 and loops.row_names == ["loop", "loop"] and loops.dof == 1
    assert loops.independent == []
    assert loops.model.joint_names == model.joint_names
    assert repr(loops) == "Loops(nq=3, constraints=2, loop_joints=1)"


@pytest.mark.parametrize("theta2", [0.3, 1.2, 2.5, -2.0])
@pytest.mark.parametrize("open_branch", [True, False])
def test_assembly_reaches_the_closed_form_of_the_guessed_branch(four_bar, theta2, open_branch):
    model, loops = four_bar
    exact = freudenstein(theta2, open_branch)
    np.testing.assert_allclose(planar.models.four_bar_closed_form(theta2, open_branch), exact, atol=1e-12)
    guess = exact + np.array([0.0, 0.2, -0.15])
    q = loops.assemble(guess)
    assert q[0] == theta2  # the independent coordinate is held
    assert loops.independent == ["crank"]
    np.testing.assert_allclose(wrapped(q), exact, atol=1e-10)
    assert np.abs(loops.residual(q)).max() < 1e-12
    np.testing.assert_array_equal(guess, exact + np.array([0.0, 0.2, -0.15]))  # the input is not changed


def test_slider_crank_assembly_and_closed_form():
    model = planar.models.slider_crank()
    loops = planar.Loops(model, ["crank"])
    assert model.joint_names == ["crank", "rod", "slider"] and loops.row_names == ["wrist_pin"] * 2
    for theta in [0.0, 0.8, 2.0, -1.3]:
        exact = slider(theta)
        s, rod = planar.models.slider_crank_closed_form(theta)
        np.testing.assert_allclose([s, rod - theta], exact[[2, 1]], atol=1e-14)
        q = loops.assemble(exact + [0.0, 0.1, 0.05])
        np.testing.assert_allclose(wrapped(q), wrapped(exact), atol=1e-10)
    assert planar.models.slider_crank_closed_form(0.0, r=1.0, l=0.5, e=2.0) is None
    assert planar.models.four_bar_closed_form(0.0, a=1.0, b=0.5, c=0.5, d=3.0) is None
    with pytest.raises(planar.InputError, match="theta2: must be finite, got NaN"):
        planar.models.four_bar_closed_form(math.nan)
    with pytest.raises(planar.InputError, match="l: must be finite, got inf"):
        planar.models.slider_crank_closed_form(0.1, l=math.inf)


def test_velocities_follow_the_closed_form(four_bar):
    model, loops = four_bar
    theta, omega, h = 0.9, 1.7, 1e-6
    q = loops.assemble(freudenstein(theta) + [0.0, 0.05, 0.05])
    qd = loops.assemble_velocities(q, [omega, 5.0, -3.0])
    derivative = (freudenstein(theta + h) - freudenstein(theta - h)) / (2 * h) * omega
    np.testing.assert_allclose(qd, derivative, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(loops.jacobian(q) @ qd, 0.0, atol=1e-13)


def test_projection_identities(four_bar):
    model, loops = four_bar
    theta, omega, h = 0.4, 2.0, 1e-4
    q = loops.assemble(freudenstein(theta))
    qd = loops.assemble_velocities(q, [omega, 0.0, 0.0])
    G, g = loops.projection(q, qd)
    assert G.shape == (3, 1) and g.shape == (3,)
    assert G[0, 0] == 1.0 and g[0] == 0.0
    k = loops.jacobian(q)
    assert k.shape == (2, 3)
    np.testing.assert_allclose(k @ G, 0.0, atol=1e-13)
    # at constant crank rate qdd = g, the second derivative of the closed form
    second = (freudenstein(theta + h) - 2 * freudenstein(theta) + freudenstein(theta - h)) / h**2 * omega**2
    np.testing.assert_allclose(g, second, rtol=1e-5, atol=1e-6)


def test_minimal_change_projections(four_bar, rng):
    model, loops = four_bar
    q0 = loops.assemble(freudenstein(1.0))
    off = q0 + rng.normal(scale=0.01, size=3)
    q = loops.project_positions(off)
    assert np.abs(loops.residual(q)).max() < 1e-12
    assert np.linalg.norm(q - off) < 0.05 and q[0] != off[0]  # every coordinate moves
    qd0 = rng.normal(size=3)
    qd = loops.project_velocities(q, qd0)
    G, _ = loops.projection(q, qd)
    np.testing.assert_allclose(loops.jacobian(q) @ qd, 0.0, atol=1e-13)
    # the change is orthogonal to the feasible velocities: the smallest one
    np.testing.assert_allclose(G.T @ (qd - qd0), 0.0, atol=1e-13)


@pytest.mark.parametrize("name", ["four_bar", "slider_crank", "five_bar"])
def test_forward_dynamics_projection_equals_kkt_and_the_equation_of_motion(name, rng):
    model = getattr(planar.models, name)()
    loops = planar.Loops(model)
    data = model.data()
    guesses = {"four_bar": freudenstein(0.7), "slider_crank": slider(0.7), "five_bar": [1.9, -1.2, 1.2, 1.2]}
    q = loops.assemble(guesses[name])
    qd = loops.assemble_velocities(q, rng.normal(size=model.nq))
    tau = rng.normal(size=model.nq)
    qdd, lam = loops.forward_dynamics(q, qd, tau)
    qdd_kkt, lam_kkt = loops.forward_dynamics(q, qd, tau, method="kkt")
    np.testing.assert_allclose(qdd_kkt, qdd, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lam_kkt, lam, rtol=1e-9, atol=1e-9)
    # the tree's equation of motion with the loop forces, and the acceleration constraint
    h, c, k = planar.crba(model, data, q), planar.bias_forces(model, data, q, qd), loops.jacobian(q)
    np.testing.assert_allclose(h @ qdd + c, tau + k.T @ lam, atol=1e-9)
    _, g = loops.projection(q, qd)
    np.testing.assert_allclose(k @ (qdd - g), 0.0, atol=1e-9)


def test_passive_four_bar_conserves_energy(four_bar):
    """RK4 on the constrained dynamics: energy and loop closure hold to the integrator's accuracy."""
    model, loops = four_bar
    data = model.data()
    q = loops.assemble(freudenstein(0.5))
    qd = loops.assemble_velocities(q, [3.0, 0.0, 0.0])
    zero = np.zeros(3)

    def energy(q, qd):
        return planar.kinetic_energy(model, data, q, qd) + planar.potential_energy(model, data, q)

    def f(q, qd):
        return qd, loops.forward_dynamics(q, qd, zero)[0]

    e0, ke0, dt = energy(q, qd), planar.kinetic_energy(model, data, q, qd), 1e-3
    for _ in range(500):
        k1 = f(q, qd)
        k2 = f(q + dt / 2 * k1[0], qd + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], qd + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    # it really moved: a fifth of the kinetic energy or more went into (or came from) gravity
    assert abs(q[0] - 0.5) > 0.2 and abs(planar.kinetic_energy(model, data, q, qd) - ke0) > 0.2 * ke0
    assert energy(q, qd) == pytest.approx(e0, rel=1e-8)
    assert np.abs(loops.residual(q)).max() < 1e-8


def test_inverse_dynamics_holds_the_slider_crank_by_virtual_work():
    """The crank torque that holds the mechanism still is dV/dtheta along the closed form."""
    model = planar.models.slider_crank()
    loops = planar.Loops(model, ["crank"])
    data = model.data()
    theta, h = 0.6, 1e-5
    q = loops.assemble(slider(theta))
    result = loops.inverse_dynamics(q, np.zeros(3), [0.0], actuated=["crank"])
    v = lambda t: planar.potential_energy(model, data, slider(t))  # noqa: E731
    assert result["u"].shape == (1,)
    assert result["u"][0] == pytest.approx((v(theta + h) - v(theta - h)) / (2 * h), rel=1e-8)
    assert result["feasible"] and result["rank"] == 1 and result["residual"] < 1e-12
    # and the forward dynamics with that torque stays still
    qdd, _ = loops.forward_dynamics(q, np.zeros(3), [result["u"][0], 0.0, 0.0])
    np.testing.assert_allclose(qdd, 0.0, atol=1e-10)
    np.testing.assert_allclose(result["qdd"], 0.0, atol=1e-14)


def test_inverse_dynamics_of_the_five_bar_inverts_its_forward_dynamics(rng):
    model = planar.models.five_bar()
    loops = planar.Loops(model, ["motor_left", "motor_right"])
    q = loops.assemble([1.9, -1.2, 1.2, 1.2])
    qd = loops.assemble_velocities(q, rng.normal(size=4))
    ydd = np.array([0.7, -1.1])
    both = loops.inverse_dynamics(q, qd, ydd, actuated=["motor_left", "motor_right"])
    assert both["feasible"] and both["rank"] == 2
    tau = np.zeros(4)
    tau[model.joint_index("motor_left")], tau[model.joint_index("motor_right")] = both["u"]
    qdd, lam = loops.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(qdd[[0, 2]], ydd, atol=1e-9)
    np.testing.assert_allclose(qdd, both["qdd"], atol=1e-9)
    np.testing.assert_allclose(lam, both["lambda"], atol=1e-8)
    # one motor cannot give two independent accelerations: least squares, not feasible
    one = loops.inverse_dynamics(q, qd, ydd, actuated=["motor_left"])
    assert not one["feasible"] and one["rank"] == 1 and one["residual"] > 1e-3


def test_loop_motor_efforts_enter_through_tau_loop(rng):
    """A motor in the four-bar's loop joint acts like the equal and opposite joint torques on the
    coupler and the rocker."""
    b = planar.ModelBuilder.from_model(planar.models.four_bar()).set_loop_joint_actuated("loop", effort=10.0)
    model = b.build()
    loops = planar.Loops(model, ["crank"])
    q = loops.assemble(freudenstein(0.8))
    qd = loops.assemble_velocities(q, [1.0, 0.0, 0.0])
    with_motor, _ = loops.forward_dynamics(q, qd, np.zeros(3), [2.0])
    # the motor turns B (the coupler, at the angle crank + coupler) against A (the rocker)
    as_torques, _ = loops.forward_dynamics(q, qd, [2.0, 2.0, -2.0])
    np.testing.assert_allclose(with_motor, as_torques, atol=1e-10)


def test_redundant_loops_raise_or_are_dropped():
    b = planar.ModelBuilder.from_model(planar.models.four_bar())
    b.add_loop_joint("again", "revolute", "rocker", "coupler", at_a=(C, 0.0), at_b=(B, 0.0))
    model = b.build()
    q = planar.models.four_bar_closed_form(0.5)
    with pytest.raises(planar.LoopError, match="redundant constraints: rank 2 < 4 rows"):
        planar.Loops(model).forward_dynamics(q, np.zeros(3), np.zeros(3))
    tolerant = planar.Loops(model, allow_redundant=True)
    qdd, lam = tolerant.forward_dynamics(q, np.zeros(3), np.zeros(3))
    reference, _ = planar.Loops(planar.models.four_bar()).forward_dynamics(q, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(qdd, reference, atol=1e-10)


def test_couplings_are_constraint_rows():
    b = planar.ModelBuilder.from_model(planar.models.revolute_chain(3)).add_coupling("j3", "j1", 2.0, 0.25)
    loops = planar.Loops(b.build())
    assert loops.row_names == ["coupling j3"] and loops.n_constraints == 1 and loops.dof == 2
    q = np.array([0.3, 0.1, -0.4])
    assert abs(loops.residual(q)[0]) == pytest.approx(abs(-0.4 - (2.0 * 0.3 + 0.25)), rel=1e-14)
    fixed = loops.assemble(q)
    assert fixed[2] == pytest.approx(2.0 * fixed[0] + 0.25, abs=1e-12)


def test_singular_configuration_of_the_chosen_coordinates():
    """Driven from the rocker, the crank-rocker is singular where crank and coupler align."""
    model = planar.models.four_bar()
    cos4 = ((A + B) ** 2 - D**2 - C**2) / (2 * D * C)
    q4 = math.acos(cos4)
    tip = np.array([D + C * math.cos(q4), C * math.sin(q4)])
    toggle = planar.Loops(model, ["crank"]).assemble([math.atan2(tip[1], tip[0]), 0.0, q4])
    with pytest.raises(planar.LoopError, match="singular configuration for the independent coordinates"):
        planar.Loops(model, ["rocker"]).projection(toggle, np.zeros(3))
    # the engine's own choice moves to other coordinates there
    G, _ = planar.Loops(model).projection(toggle, np.zeros(3))
    assert G.shape == (3, 1)


def test_loop_models_pickle(four_bar, rng):
    model, loops = four_bar
    again = pickle.loads(pickle.dumps(model))
    q = rng.normal(size=3)
    np.testing.assert_array_equal(planar.Loops(again).residual(q), loops.residual(q))
    np.testing.assert_array_equal(planar.crba(again, again.data(), q), planar.crba(model, model.data(), q))


def test_loops_of_a_tree_are_empty():
    loops = planar.Loops(planar.models.triple_pendulum())
    assert loops.n_constraints == 0 and loops.row_names == []
    q = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(loops.assemble(q), q)
    assert loops.residual(q).shape == (0,)


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda l: l.residual(np.zeros(2)), planar.InputError, r"^q: expected shape \(3,\), got \(2,\)"),
        (lambda l: l.jacobian([0.0, math.nan, 0.0]), planar.InputError, "non-finite value in q at index 1"),
        (lambda l: l.assemble(np.zeros(3), tol=0.0), planar.InputError, "tol: must be positive"),
        (lambda l: l.assemble(np.zeros(3), max_iterations=0), planar.InputError, "max_iterations: must be at least 1"),
        (lambda l: l.project_positions(np.zeros(3), max_iterations=-2), planar.InputError,
         "max_iterations: must be at least 1, got -2"),
        (lambda l: l.assemble_velocities(np.zeros(3), np.zeros(4)), planar.InputError, r"^qd: expected shape \(3,\)"),
        (lambda l: l.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), method="lu"), planar.InputError,
         'method: expected "projection" or "kkt"'),
        (lambda l: l.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), [1.0]), planar.InputError,
         "tau_loop: effort 1 on the passive loop joint `loop`"),
        (lambda l: l.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), [0.0, 0.0]), planar.InputError,
         r"^tau_loop: expected shape \(1,\)"),
        (lambda l: l.forward_dynamics(np.zeros(3), np.zeros(3), np.ones(2)), planar.InputError, r"^tau: expected shape"),
        (lambda l: l.inverse_dynamics(freudenstein(0.5), np.zeros(3), [0.0, 0.0], ["crank"]), planar.InputError,
         r"^ydd: expected shape \(1,\)"),
        (lambda l: l.inverse_dynamics(freudenstein(0.5), np.zeros(3), [0.0], ["nope"]), planar.ModelError,
         "unknown joint `nope`"),
        (lambda l: l.inverse_dynamics(freudenstein(0.5), np.zeros(3), [0.0], [], ["loop"]), planar.ModelError,
         "loop joint is not actuated"),
        (lambda l: l.assemble([0.5, 3.0, 2.0], max_iterations=1), planar.LoopError,
         "loop joint `loop` cannot be closed"),
    ],
)
def test_errors(four_bar, call, error, message):
    _, loops = four_bar
    with pytest.raises(error, match=message):
        call(loops)


def test_construction_errors():
    model = planar.models.four_bar()
    with pytest.raises(planar.ModelError, match="unknown joint `nope`"):
        planar.Loops(model, ["nope"])
    with pytest.raises(planar.InputError, match="independent coordinates: expected length 1, got 2"):
        planar.Loops(model, ["crank", "rocker"]).assemble(freudenstein(0.5))
    with pytest.raises(planar.InputError, match="rank_tol: must be in"):
        planar.Loops(model, rank_tol=-1.0)
    with pytest.raises(TypeError):
        planar.Loops("four_bar")
    short = planar.models.four_bar(a=1.0, b=0.5, c=0.5, d=3.0)
    with pytest.raises(planar.LoopError, match="cannot be closed"):
        planar.Loops(short, ["crank"]).assemble([0.3, 1.0, 2.0])
    with pytest.raises(planar.ModelError, match="negative mass"):
        planar.models.four_bar(a=-1.0)
    with pytest.raises(planar.ModelError):
        planar.models.slider_crank(r=math.nan)

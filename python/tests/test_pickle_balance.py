"""Balance systems, controllers, references and scenario results pickle and come back equal."""

import pickle

import numpy as np
import pytest

import planar
from conftest import REPO

Q, QD = [0.05, -0.1, 0.2], [0.1, 0.3, -0.2]


def test_balance_system(rng):
    model = planar.models.upright_chain([0.3, 0.4, 0.2], [1.0, 0.8, 0.5])
    system = planar.BalanceSystem(model, support="q1", G=[[1.0, 0.0], [1.0, 1.0]])
    again = pickle.loads(pickle.dumps(system))
    assert again.support == "q1" and again.model.joint_names == model.joint_names
    np.testing.assert_array_equal(again.G, system.G)
    q, qd = rng.normal(scale=0.1, size=(2, 3))
    a, b = system.gains(q, qd), again.gains(q, qd)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(
    "settings",
    [
        {},
        {"p": 5.5, "feedforward": "parabola", "y1dot": "neglect", "friction": 0.7},
        {"poles": [-5 + 2j, -5 - 2j, -8.0, -9.0], "y3_poles": (10.0, 12.0)},
        {"polynomial": [20.0, 150.0, 500.0, 625.0], "y3_filter": (0.05, 0.001)},
    ],
)
def test_controller(settings):
    system = planar.BalanceSystem(planar.models.triple_pendulum())
    c = planar.Controller(system, **settings)
    c.set_mapping([[1.0, 0.0], [-1.0, 1.0]])  # kept: the pickle carries the current G
    again = pickle.loads(pickle.dumps(c))
    assert again.settings == c.settings
    np.testing.assert_array_equal(again.G, c.G)
    ref = planar.Reference([0.1, 0.2, 0.0, 0.0], [[0.3, 0.0, 0.0]])
    a, b = c.step(0.0, Q, QD, ref), again.step(0.0, Q, QD, ref)
    np.testing.assert_array_equal(a["tau"], b["tau"])
    np.testing.assert_array_equal(a["qdd"], b["qdd"])


def test_reference():
    for r in [planar.Reference(0.5), planar.Reference([1, 2, 3, 4], [[5, 6, 7], [8, 9, 10]])]:
        again = pickle.loads(pickle.dumps(r))
        assert again == r
        np.testing.assert_array_equal(again.y3, r.y3)


def test_scenario_result():
    text = (REPO / "scenarios" / "double_pendulum_step_ramp.toml").read_text()
    r = planar.run_scenario(text.replace("duration = 8.0", "duration = 0.6"))
    assert len(r) == 601 and r.summary["duration"] == pytest.approx(0.6)
    again = pickle.loads(pickle.dumps(r))
    assert again.name == r.name and again.summary == r.summary and again.columns == r.columns
    for c in r.columns:
        np.testing.assert_array_equal(again.trace[c], r.trace[c])

"""Scenarios from Python: the paper's section 5 against the numbers the Rust tests check, the
summary against the CLI's summary.json, the trace against the controller, paths and text, and
the parser's errors with their lines."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import planar
from conftest import REPO

SECTION5 = REPO / "scenarios" / "section5.toml"
PAPER_Y1 = [26.0, 33.0, 282.0, 311.0, 88.0]  # the paper's Y1 figures (section 5)


def shortened(text, duration, compare=False):
    """The scenario text with another duration and, where it has the key, the comparison run on
    or off."""
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {duration}", text)
    assert n == 1
    # a scenario without the key runs the comparison (the default)
    return re.sub(r"(?m)^compare_without_feedforward = \w+", f"compare_without_feedforward = {str(compare).lower()}", text)


def within(ours, paper, tol):
    return abs((ours - paper) / paper) <= tol


@pytest.fixture(scope="module")
def section5():
    return planar.run_scenario(SECTION5)


def test_section5_reproduces_the_paper(section5):
    """The figures of the Rust test of the paper's section 5 (Tc, Y1, no fall)."""
    s = section5.summary
    assert section5.name == "paper section 5 (triple pendulum)" == s["scenario"]
    assert s["fallen"] is False and s["outcome"] == "balanced" and "comparison_fall_time" not in s
    assert within(s["tc_min"], 0.21, 0.02) and within(s["tc_max"], 0.233, 0.02)
    a, b = s["segments"]
    assert b["t_start"] == pytest.approx(13.5, abs=1e-9)
    for ours, paper in zip([a["y1_min"], a["y1_max"], b["y1_start"], b["y1_max"], b["y1_min"]], PAPER_Y1):
        assert within(ours, paper, 0.05), (ours, paper)
    assert s["min_reaction_y"] > 0
    # the comparison without feed-forward tracks worse
    assert b["max_tracking_error_without_feedforward"] > b["max_tracking_error"]
    assert s["actuated_joints"] == ["q2", "q3"] and s["duration"] == pytest.approx(18.0)
    trace = section5.trace
    assert len(section5) == 18001 and list(trace) == section5.columns
    for c in ["t", "y2c", "y2", "y2o", "y3c", "y3", "q1", "q2", "q3", "Tc", "Y1", "Gv_y2", "tau_q2", "tau_q3",
              "reaction_x", "reaction_y"]:
        assert trace[c].shape == (18001,) and np.isfinite(trace[c]).all(), c
    np.testing.assert_allclose(trace["t"], np.arange(18001) * 1e-3, atol=1e-9)
    assert s["tc_min"] == trace["Tc"].min() and s["tc_max"] == trace["Tc"].max()
    # y3 = q2 + q3 is held at 1.5 over the final ramp; q2 ends at 1.5, q3 at 0
    late = trace["t"] >= 14.0
    assert np.abs(trace["y3"][late] - 1.5).max() < 0.02
    assert abs(trace["q2"][-1] - 1.5) < 0.01 and abs(trace["q3"][-1]) < 0.01
    with pytest.raises(ValueError, match="read-only"):
        trace["t"][0] = 1.0


def test_trace_torques_are_the_controllers():
    """The first recorded row (t = 0, at rest at q0, commands at 0) holds the torques that
    Controller.step gives at that state with the scenario's settings."""
    q0 = [0.05, -0.1, 0.2]
    text = shortened(SECTION5.read_text(), 0.01).replace("q0 = [0.0, 0.0, 0.0]", f"q0 = {q0}")
    r = planar.run_scenario(text)
    system = planar.BalanceSystem(planar.models.triple_pendulum(), "q1")
    c = planar.Controller(system, p=7.0, feedforward="paper", y1dot="neglect", y3_poles=(14, 14))
    out = c.step(0.0, q0, np.zeros(3), planar.Reference.zero(2))
    assert abs(out["tau"][1]) > 0.1  # a real torque, not a trivial zero
    np.testing.assert_allclose([r.trace["tau_q2"][0], r.trace["tau_q3"][0]], out["tau"][1:], rtol=1e-12)
    assert r.trace["reaction_x"][0] == pytest.approx(out["ground_reaction"]["fx"], rel=1e-9)
    np.testing.assert_array_equal([r.trace[j][0] for j in ("q1", "q2", "q3")], q0)


def planar_binary():
    """The `planar` CLI built by cargo for this repository, if any."""
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    for profile in ("release", "debug"):
        path = os.path.join(target, profile, "planar")
        if os.path.isfile(path):
            return path
    return None


@pytest.mark.skipif(planar_binary() is None, reason="the planar CLI is not built (cargo build --bin planar)")
def test_summary_is_the_clis_summary_json(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(shortened(SECTION5.read_text(), 3.0, compare=True).replace("plots = true", "plots = false")
                        .replace("gif = true", "gif = false").replace("paper_table = true", "paper_table = false"))
    out = tmp_path / "out"
    subprocess.run([planar_binary(), "simulate", str(scenario), "--out", str(out)], check=True,
                   capture_output=True)
    ours = planar.run_scenario(scenario)
    cli = (out / "summary.json").read_text()
    assert json.loads(cli) == ours.summary
    assert cli == ours.summary_json
    header, *rows = (out / "trace.csv").read_text().splitlines()
    assert header.split(",") == ours.columns
    np.testing.assert_array_equal(np.array([r.split(",") for r in rows], dtype=float).T,
                                  np.array([ours.trace[c] for c in ours.columns]))


def test_paths_and_text_and_no_files(tmp_path, monkeypatch):
    text = shortened(SECTION5.read_text(), 0.5)
    monkeypatch.chdir(tmp_path)
    from_text = planar.run_scenario(text)
    path = tmp_path / "p=7.toml"  # a path with `=` in it is still a path when the file exists
    path.write_text(text)
    from_path = planar.run_scenario(path)
    from_str = planar.run_scenario("p=7.toml")
    assert from_text.summary_json == from_path.summary_json == from_str.summary_json
    np.testing.assert_array_equal(from_text.trace["tau_q2"], from_str.trace["tau_q2"])
    # the scenario names output.dir = "results/section5": nothing was written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p=7.toml"]
    # trace=False keeps no rows and gives the same summary
    bare = planar.run_scenario(text, trace=False)
    assert bare.summary_json == from_text.summary_json and len(bare) == 0 and bare.columns == from_text.columns
    with pytest.raises(planar.ScenarioError, match="missing.toml"):
        planar.run_scenario("missing.toml")
    with pytest.raises(TypeError, match="expected a path or TOML text"):
        planar.run_scenario(3)


def test_relative_paths_in_text_are_from_the_working_directory(monkeypatch):
    text = shortened((REPO / "scenarios" / "urdf_triple_pendulum.toml").read_text(), 0.2)
    assert 'urdf = "../tests/data/' in text
    monkeypatch.chdir(REPO / "scenarios")
    r = planar.run_scenario(text)
    assert r.summary["outcome"] == "balanced"
    monkeypatch.chdir(REPO)
    with pytest.raises(planar.ScenarioError, match="robot.urdf"):
        planar.run_scenario(text)


@pytest.mark.parametrize(
    "text, message",
    [
        ('[robot]\nmodel = "triple-pendulum"\nmass = 3.0\n', r"^<string>: line 3: unknown field `mass`"),
        ('[robot]\nmodel = "triple-pendulum"\n[simulation]\ndt = -1.0\n',
         r"^<string>: line 4: key `simulation.dt`: must be in \(0, 0.1\] s"),
        ('[robot]\nmodel = "triple-pendulum"\n[controller]\np = 7.0\npoles = [[-1.0, 0.0]]\n',
         r"key `controller.poles`: give either controller.p or controller.poles"),
        ('[robot]\nmodel = "triple-pendulum"\n[robot.model_error]\nmass_scale = [1.0, 2.0]\n',
         r"key `robot.model_error.mass_scale`: expected 1 or 3 factors, got 2"),
        ("[robot\n", r"^<string>: line 1: "),
    ],
)
def test_parser_errors_have_the_line(text, message):
    with pytest.raises(planar.ScenarioError, match=message):
        planar.run_scenario(text)


def test_file_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\n[robot]\nmodel = "triple-pendulum"\nstance_ = 1\n')
    with pytest.raises(planar.ScenarioError, match=re.escape(f"{path}: line 4: unknown field `stance_`")):
        planar.run_scenario(path)
    assert issubclass(planar.ScenarioError, planar.PlanarError)


def test_trace_cap(tmp_path):
    text = shortened(SECTION5.read_text(), 1.0).replace("max_trace_mb = 1000.0", "max_trace_mb = 0.01")
    with pytest.raises(planar.ScenarioError, match="more than output.max_trace_mb = 0.01"):
        planar.run_scenario(text)
    assert planar.run_scenario(text, trace=False).summary["outcome"] == "balanced"


def test_pandas(monkeypatch):
    r = planar.run_scenario(shortened(SECTION5.read_text(), 0.05))
    try:
        import pandas  # noqa: F401
    except ImportError:
        pass
    else:
        df = r.to_pandas()
        assert list(df.columns) == r.columns and len(df) == len(r) == 51
        np.testing.assert_array_equal(df["tau_q2"].to_numpy(), r.trace["tau_q2"])
        assert r.dataframe.equals(df)
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if pandas were not installed
    with pytest.raises(ImportError, match="needs pandas, which is not installed: pip install pandas"):
        r.to_pandas()


def test_ctrl_c_stops_a_run_that_released_the_gil():
    """A thread raises Ctrl-C a moment after the start: it can only run if the run released
    the GIL, and the run must then stop with KeyboardInterrupt long before its end."""
    import _thread
    import threading
    import time

    text = shortened(SECTION5.read_text(), 1000.0)  # a million steps: minutes of work
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            planar.run_scenario(text, trace=False)
    finally:
        timer.cancel()
    assert time.monotonic() - start < 10.0


def test_runs_in_threads_equal_runs_in_turn():
    from concurrent.futures import ThreadPoolExecutor

    texts = [shortened(SECTION5.read_text(), 0.8).replace("p = 7.0", f"p = {p}") for p in (5.0, 7.0, 9.0)]
    in_turn = [planar.run_scenario(t).summary_json for t in texts]
    with ThreadPoolExecutor(max_workers=3) as pool:
        in_threads = list(pool.map(lambda t: planar.run_scenario(t).summary_json, texts))
    assert in_threads == in_turn and len(set(in_turn)) == 3

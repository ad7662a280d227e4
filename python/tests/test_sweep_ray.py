"""The Ray sweep example on a small grid and a local Ray instance: its rows are the single runs'."""

import csv
import importlib.util
import sys

import pytest

import planar
from conftest import REPO

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install ray)")


def load_example():
    path = REPO / "python" / "examples" / "sweep_ray.py"
    spec = importlib.util.spec_from_file_location("sweep_ray", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["sweep_ray"] = module
    spec.loader.exec_module(module)
    return module


def test_small_sweep_matches_single_runs(tmp_path):
    sweep = load_example()
    ps, scales, duration = [5.0, 9.0], [0.8, 1.25], 1.0
    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False)
    try:
        rows = sweep.sweep(ps, scales, duration=duration)
    finally:
        ray.shutdown()
    base = sweep.SECTION5.read_text()
    assert [(r["p"], r["mass_scale"]) for r in rows] == [(p, s) for p in ps for s in scales]
    for r in rows:
        text = sweep.scenario_text(base, r["p"], r["mass_scale"], duration)
        direct = planar.run_scenario(text, trace=False).summary
        assert r == sweep.row(r["p"], r["mass_scale"], direct)
        # a run ends at its duration, or where the robot fell
        assert direct["duration"] == pytest.approx(duration) if r["outcome"] != "fell" else r["fall_time"] < duration
    # the mass error reaches the controller: the peak torques differ along the scale axis
    assert rows[0]["peak_torque"] != rows[1]["peak_torque"]
    sweep.write_csv(rows, tmp_path / "sweep.csv")
    with open(tmp_path / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and list(table[0]) == sweep.COLUMNS
    assert float(table[3]["peak_torque"]) == rows[3]["peak_torque"]

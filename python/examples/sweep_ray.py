"""The paper's section-5 experiment swept over the controller's pole p and a mass error of its
model, on Ray: one task per grid point, gathered into one CSV table and one PNG plot.

The controller believes the top mass is `scale` times the true 0.3 kg (`robot.model_error`,
`mass_scale = [1, 1, scale]`) and places its four poles at -p (`controller.p`); the plant is the
true pendulum. Every run is the scenario file's, with those two values changed.

    python python/examples/sweep_ray.py --p 4 12 --scale 0.5 1.5 --grid 6 5 --out results/sweep

Ray starts locally on all cores, or joins the cluster that RAY_ADDRESS names (see the Ray
section of docs/python.md). Needs `pip install ray`; the plot needs matplotlib and is skipped
with a message without it.
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import sys
from pathlib import Path

import numpy as np

import planar

SECTION5 = Path(__file__).resolve().parents[2] / "scenarios" / "section5.toml"

# the CSV's columns: the grid point, then numbers from the run's summary
COLUMNS = [
    "p",
    "mass_scale",
    "outcome",
    "fall_time",
    "fall_reason",
    "tc_min",
    "tc_max",
    "peak_torque",
    "max_tracking_error",
    "final_cx",
]


def _replace(text: str, pattern: str, line: str) -> str:
    """`text` with the one line that matches `pattern` replaced by `line`."""
    text, n = re.subn(pattern, line, text, flags=re.M)
    if n != 1:
        raise ValueError(f"the scenario has {n} lines matching {pattern!r}, expected one")
    return text


def scenario_text(base: str, p: float, scale: float, duration: float | None = None) -> str:
    """The scenario `base` with the poles at -p, the controller's top mass `scale` times the true
    one, no comparison run and, if given, another duration."""
    text = _replace(base, r"^p = .*$", f"p = {p!r}")
    text = _replace(text, r"^compare_without_feedforward = .*$", "compare_without_feedforward = false")
    if duration is not None:
        text = _replace(text, r"^duration = .*$", f"duration = {duration!r}")
    # a sub-table of [robot] may come after the other tables
    return text + f"\n[robot.model_error]\nmass_scale = [1.0, 1.0, {scale!r}]\n"


def row(p: float, scale: float, summary: dict) -> dict:
    """One CSV row from a run's summary."""
    return {
        "p": p,
        "mass_scale": scale,
        "outcome": summary["outcome"],
        # None (an empty cell) without a fall
        "fall_time": summary.get("fall_time"),
        "fall_reason": summary.get("fall_reason"),
        "tc_min": summary["tc_min"],
        "tc_max": summary["tc_max"],
        "peak_torque": summary["peak_torque"],
        "max_tracking_error": max(s["max_tracking_error"] for s in summary["segments"]),
        "final_cx": summary["final_cx"],
    }


def run_point(text: str) -> dict:
    """One run (a Ray task): the summary of the scenario, without the trace."""
    return planar.run_scenario(text, trace=False).summary


def sweep(ps, scales, base: str | None = None, duration: float | None = None) -> list[dict]:
    """Runs every (p, scale) of the grid as a Ray task and returns the rows, p-major. Ray must be
    initialised (`ray.init()`); the scenario's text goes to the tasks, so the workers need only
    the planar package."""
    import ray

    # the tasks are pickled by value, so workers that cannot import this script run them too
    if __name__ != "__main__":
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    base = SECTION5.read_text() if base is None else base
    task = ray.remote(run_point)
    grid = [(float(p), float(s)) for p in ps for s in scales]
    futures = [task.remote(scenario_text(base, p, s, duration)) for p, s in grid]
    return [row(p, s, summary) for (p, s), summary in zip(grid, ray.get(futures))]


def write_csv(rows: list[dict], path: Path) -> None:
    """The rows as one CSV table."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


def plot(rows: list[dict], path: Path) -> bool:
    """The largest tracking error over the grid, falls marked with a cross; False (and a message)
    without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot (pip install matplotlib)")
        return False
    ps = sorted({r["p"] for r in rows})
    scales = sorted({r["mass_scale"] for r in rows})
    err = np.full((len(scales), len(ps)), np.nan)
    fig, ax = plt.subplots(figsize=(7, 5))
    for r in rows:
        i, j = scales.index(r["mass_scale"]), ps.index(r["p"])
        if r["outcome"] == "fell":
            ax.plot(r["p"], r["mass_scale"], "kx", markersize=10)
        else:
            err[i, j] = r["max_tracking_error"]
    mesh = ax.pcolormesh(ps, scales, err, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="max |y2 - y2c| (rad)")
    ax.set_xlabel("controller pole p (rad/s)")
    ax.set_ylabel("controller's top mass / true top mass")
    ax.set_title("section 5: tracking error, falls marked x")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--p", nargs=2, type=float, default=[4.0, 12.0], metavar=("MIN", "MAX"),
                        help="range of the pole p (rad/s)")
    parser.add_argument("--scale", nargs=2, type=float, default=[0.5, 1.5], metavar=("MIN", "MAX"),
                        help="range of the top mass factor of the controller's model")
    parser.add_argument("--grid", nargs=2, type=int, default=[5, 5], metavar=("NP", "NSCALE"),
                        help="grid points over p and over the mass factor")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time (s; default: the scenario's, 18 s)")
    parser.add_argument("--scenario", type=Path, default=SECTION5, help="the scenario file to sweep")
    parser.add_argument("--out", type=Path, default=Path("results/sweep_ray"), help="output directory")
    parser.add_argument("--num-cpus", type=int, default=None,
                        help="CPUs of a local Ray instance (default: all); ignored on a cluster")
    args = parser.parse_args(argv)
    if min(args.grid) < 1:
        parser.error("--grid: at least one point each")
    import ray

    # ray.init() joins the cluster of RAY_ADDRESS when it is set, else starts Ray here
    if os.environ.get("RAY_ADDRESS"):
        if args.num_cpus is not None:
            print("--num-cpus is ignored: joining the cluster of RAY_ADDRESS")
        ray.init()
    else:
        ray.init(num_cpus=args.num_cpus)
    ps = np.linspace(*args.p, args.grid[0])
    scales = np.linspace(*args.scale, args.grid[1])
    rows = sweep(ps, scales, args.scenario.read_text(), args.duration)
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, args.out / "sweep.csv")
    print(f"{len(rows)} runs: {args.out / 'sweep.csv'}")
    if plot(rows, args.out / "sweep.png"):
        print(f"plot: {args.out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Speed of the `planar` Python package against Pinocchio's Python bindings (PyPI `pin`).

    python python/bench/bench.py                 # the full run (a few minutes)
    python python/bench/bench.py --quick         # fewer repeats and states, for a smoke test

Needs `planar` (pip install ./python) and `pin` in the same environment. It builds, in
Pinocchio, the same mechanisms as `planar.models`: the triple pendulum (point masses at the link
ends) and revolute-z chains of N = 3, 6, 12, 24, 48 links (0.3 m, 1 kg, centre of mass
mid-link, 0.01 kg m^2 about it, gravity (0, -9.81, 0)), checks that both give the same H and
RNEA at random states, then measures

1. the time per call of `planar.aba`, `crba`, `rnea` and `pinocchio.aba`, `crba`, `rnea`, each
   called from a Python loop over 64 stored states (timeit: `--repeat` rounds of enough calls
   for 20 ms each, ours and Pinocchio's rounds alternating so that both see the same load; the
   median round), so both include the same interpreter overhead. Pinocchio's
   `crba` fills the upper triangle of H, ours the whole matrix;
2. batched forward dynamics (states per second): `planar.aba_batch` on all cores against a
   Python loop over `pinocchio.aba` and against a `multiprocessing` pool of one Pinocchio worker
   per core (the time includes sending the states to the workers and the results back, not the
   pool's start).

It prints one markdown table: per-call cells are "ours / Pinocchio's (ratio)", a ratio below 1
meaning that ours is faster; batch cells are "ours / loop / pool" with our speed-ups.
"""

import argparse
import datetime
import multiprocessing
import os
import platform
import statistics
import subprocess
import timeit

import numpy as np
import pinocchio as pin

import planar

CHAINS = [3, 6, 12, 24, 48]
PER_CALL_STATES = 64


def pin_new_model():
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    return model


def pin_revolute_chain(n):
    """planar.models.revolute_chain(n) in Pinocchio."""
    model = pin_new_model()
    parent = 0
    for k in range(n):
        placement = pin.SE3(np.eye(3), np.array([0.0 if k == 0 else 0.3, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{k + 1}")
        # only Izz acts in the plane; Ixx = Iyy = Izz keeps the inertia physical
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.array([0.15, 0.0, 0.0]), np.eye(3) * 0.01), pin.SE3.Identity())
    return model


def pin_triple_pendulum():
    """planar.models.triple_pendulum() in Pinocchio: upright links along +y, point masses."""
    model = pin_new_model()
    parent, offset = 0, 0.0
    for k, (length, mass) in enumerate(zip([0.2, 0.25, 0.35], [0.7, 0.5, 0.3])):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, offset, 0.0])), f"q{k + 1}")
        model.appendBodyToJoint(parent, pin.Inertia(mass, np.array([0.0, length, 0.0]), np.zeros((3, 3))), pin.SE3.Identity())
        offset = length
    return model


def mechanisms():
    """(label, planar model, Pinocchio model builder) for every mechanism."""
    out = [("triple pendulum", planar.models.triple_pendulum(), pin_triple_pendulum)]
    out += [(f"chain N={n}", planar.models.revolute_chain(n), (lambda n=n: pin_revolute_chain(n))) for n in CHAINS]
    return out


def check_agreement(label, ours, pm, rng):
    """H and RNEA equal at random states, before anything is timed."""
    data, pd = ours.data(), pm.createData()
    for _ in range(5):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, ours.nq))
        h_pin = pin.crba(pm, pd, q)
        h_pin = np.triu(h_pin) + np.triu(h_pin, 1).T
        h = planar.crba(ours, data, q)
        tau, tau_pin = planar.rnea(ours, data, q, qd, qdd), pin.rnea(pm, pd, q, qd, qdd)
        err_h = np.abs(h - h_pin).max() / np.abs(h_pin).max()
        err_tau = np.abs(tau - tau_pin).max() / (1.0 + np.abs(tau_pin).max())
        if err_h > 1e-12 or err_tau > 1e-12:
            raise SystemExit(f"{label}: the models differ (H by {err_h:.1e}, RNEA by {err_tau:.1e} relative)")


def per_call_pair(ours, theirs, repeat):
    """Median time per call (s) of each of two (function, argument tuples) pairs, measured in
    alternating rounds so that both see the same load on a shared machine."""

    def timer(fn, args_list):
        def loop():
            for args in args_list:
                fn(*args)

        t = timeit.Timer(loop)
        number = 1
        while t.timeit(number) < 0.02:
            number *= 2
        return t, number * len(args_list)

    (t_a, n_a), (t_b, n_b) = timer(*ours), timer(*theirs)
    rounds_a, rounds_b = [], []
    for _ in range(repeat):
        rounds_a.append(t_a.timeit(n_a // len(ours[1])) / n_a)
        rounds_b.append(t_b.timeit(n_b // len(theirs[1])) / n_b)
    return statistics.median(rounds_a), statistics.median(rounds_b)


def time_text(t):
    if t < 1e-6:
        return f"{t * 1e9:.0f} ns"
    if t < 1e-3:
        return f"{t * 1e6:.2f} us"
    return f"{t * 1e3:.2f} ms"


def rate_text(r):
    return f"{r / 1e6:.2f} M/s" if r >= 1e6 else f"{r / 1e3:.0f} k/s"


# the pool's workers: one Pinocchio model each, made once by the initializer
_WORKER = {}


def _worker_init(n):
    pm = pin_triple_pendulum() if n == 0 else pin_revolute_chain(n)
    _WORKER["model"], _WORKER["data"] = pm, pm.createData()


def _worker_aba(chunk):
    q, qd, tau = chunk
    pm, pd = _WORKER["model"], _WORKER["data"]
    return np.array([pin.aba(pm, pd, q[i], qd[i], tau[i]) for i in range(len(q))])


def median_time(fn, repeat):
    """The median wall time of fn() over `repeat` calls after one warm-up (s)."""
    fn()
    times = []
    for _ in range(repeat):
        start = timeit.default_timer()
        fn()
        times.append(timeit.default_timer() - start)
    return statistics.median(times)


def batch_rates(label, ours, pm, n_key, states, repeat, rng, pool_size):
    n = ours.nq
    q, qd, tau = rng.uniform(-1.0, 1.0, size=(3, states, n))
    pd = pm.createData()
    ours_qdd = planar.aba_batch(ours, q, qd, tau)

    def pin_loop():
        return [pin.aba(pm, pd, q[i], qd[i], tau[i]) for i in range(states)]

    np.testing.assert_allclose(np.array(pin_loop()), ours_qdd, rtol=1e-8, atol=1e-8)
    t_ours = median_time(lambda: planar.aba_batch(ours, q, qd, tau), repeat)
    t_loop = median_time(pin_loop, max(3, repeat // 3))
    chunks = [(a, b, c) for a, b, c in zip(*(np.array_split(x, 4 * pool_size) for x in (q, qd, tau)))]
    with multiprocessing.get_context("spawn").Pool(pool_size, initializer=_worker_init, initargs=(n_key,)) as pool:
        np.testing.assert_allclose(np.concatenate(pool.map(_worker_aba, chunks)), ours_qdd, rtol=1e-8, atol=1e-8)
        t_pool = median_time(lambda: pool.map(_worker_aba, chunks), max(3, repeat // 3))
    return states / t_ours, states / t_loop, states / t_pool


def cpu_name():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown CPU"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=21, help="timing rounds (the median is reported)")
    parser.add_argument("--states", type=int, default=20000, help="states per batch")
    parser.add_argument("--quick", action="store_true", help="5 rounds and 2000 states")
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.states = 5, 2000
    rng = np.random.default_rng(2015)
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{cpu_name()}, {cores} cores, load average {load:.2f} at the start; "
          f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; Python {platform.python_version()}, "
          f"numpy {np.__version__}, pinocchio {pin.__version__}; {args.repeat} rounds, medians\n")

    print(f"| ours / Pinocchio's per call (ratio); ABA of {args.states} states in states/s | ABA | CRBA | RNEA "
          f"| `aba_batch` ({cores} threads) / loop over `pinocchio.aba` / pool of {cores} Pinocchio processes |")
    print("|---|---:|---:|---:|---:|")
    warmed = False
    for n_key, (label, ours, make_pin) in zip([0] + CHAINS, mechanisms()):
        pm = make_pin()
        check_agreement(label, ours, pm, rng)
        data, pd = ours.data(), pm.createData()
        states = rng.uniform(-1.0, 1.0, size=(PER_CALL_STATES, 4, ours.nq))
        cells = []
        for name in ["aba", "crba", "rnea"]:
            if name == "crba":
                ours_args = [(ours, data, s[0]) for s in states]
                pin_args = [(pm, pd, s[0]) for s in states]
            else:
                ours_args = [(ours, data, s[0], s[1], s[2]) for s in states]
                pin_args = [(pm, pd, s[0], s[1], s[2]) for s in states]
            if not warmed:
                # one discarded measurement first: the first rounds of a run read slow (caches, clock)
                per_call_pair((getattr(planar, name), ours_args), (getattr(pin, name), pin_args), 3)
                warmed = True
            t_ours, t_pin = per_call_pair((getattr(planar, name), ours_args), (getattr(pin, name), pin_args), args.repeat)
            cells.append(f"{time_text(t_ours)} / {time_text(t_pin)} (**{t_ours / t_pin:.2f}**)")
        r_ours, r_loop, r_pool = batch_rates(label, ours, pm, n_key, args.states, args.repeat, rng, cores)
        cells.append(f"{rate_text(r_ours)} / {rate_text(r_loop)} / {rate_text(r_pool)} "
                     f"(**{r_ours / r_loop:.1f}x**, **{r_ours / r_pool:.1f}x**)")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()

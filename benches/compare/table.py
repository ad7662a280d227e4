#!/usr/bin/env python3
"""Aggregates the output of `ours` and `pinocchio_compare` (see run.sh).

    table.py check  CHECK_FILE                 -> compares H, tau, ABA(tau) of both; exit 1 on mismatch
    table.py table  RAW_FILE MEMORY_FILE CSV   -> prints the markdown tables, writes the CSV
    table.py phases PHASE_FILE                 -> our forward dynamics phase by phase

RAW_FILE holds `RESULT,<lib>,<algo>,<mech>,<median_ns>,<min_ns>` lines from several interleaved
rounds; a cell is the median over rounds of the per-round medians (CSV `*_ns`), beside the
fastest round's median (the fast-state table, CSV `*_fast_ns`) and the minimum of minima
(`*_min_ns`).
Standard library only.
"""

import csv
import statistics
import sys
from collections import defaultdict

ALGOS = ["fk", "crba", "rnea", "aba", "fd_chol", "com", "rnea_deriv", "aba_deriv", "sincos", "sincos_libm"]
ALGO_NAMES = {
    "fk": "forward kinematics",
    "crba": "CRBA (full symmetric H)",
    "rnea": "RNEA",
    "aba": "ABA",
    "fd_chol": "H + Cholesky FD",
    "com": "centre of mass",
    "rnea_deriv": "RNEA derivatives (d tau / d q, d tau / d qd)",
    "aba_deriv": "ABA derivatives (d qdd / d q, d qd, d tau)",
    "sincos": "floor: n sin_cos (ours: spatial::trig; Pinocchio: libm sincos)",
    "sincos_libm": "floor: n sin_cos (both: the C library's)",
}
MECHS = ["chain3", "chain6", "chain12", "chain24", "chain48", "biped", "triple"]
MECH_NAMES = {
    "chain3": "N=3",
    "chain6": "N=6",
    "chain12": "N=12",
    "chain24": "N=24",
    "chain48": "N=48",
    "biped": "biped (13)",
    "triple": "triple pendulum",
}
DOFS = {"chain3": 3, "chain6": 6, "chain12": 12, "chain24": 24, "chain48": 48, "biped": 13, "triple": 3}


def check(path):
    vals = {}
    for line in open(path):
        if not line.startswith("CHECK,"):
            continue
        _, lib, mech, what, nums = line.strip().split(",", 4)
        vals[(lib, mech, what)] = [float(x) for x in nums.split()]
    ok = True
    for mech in MECHS:
        for what in ["H", "tau", "qdd_from_tau"]:
            a, b = vals.get(("ours", mech, what)), vals.get(("pinocchio", mech, what))
            if a is None or b is None or len(a) != len(b):
                print(f"check {mech} {what}: missing or different size")
                ok = False
                continue
            scale = max(1.0, max(abs(x) for x in b))
            err = max(abs(x - y) for x, y in zip(a, b)) / scale
            # qdd = ABA(tau) inherits the conditioning of H (condition number 9e5 for the 48-link chain)
            good = err < (1e-6 if what == "qdd_from_tau" else 1e-12)
            ok &= good
            print(f"check {mech:8} {what:13} max rel. difference {err:.1e} {'ok' if good else 'MISMATCH'}")
    return ok


def fmt_ns(ns):
    if ns >= 10000:
        return f"{ns / 1000:.1f} us"
    if ns >= 1000:
        return f"{ns / 1000:.2f} us"
    return f"{ns:.0f} ns"


def table(raw, memory, out_csv):
    med = defaultdict(list)
    mins = defaultdict(list)
    for line in open(raw):
        if not line.startswith("RESULT,"):
            continue
        _, lib, algo, mech, m, mn = line.strip().split(",")
        med[(lib, algo, mech)].append(float(m))
        mins[(lib, algo, mech)].append(float(mn))
    rows = []
    for algo in ALGOS:
        for mech in MECHS:
            o, p = med.get(("ours", algo, mech)), med.get(("pinocchio", algo, mech))
            if not o or not p:
                continue
            om, pm = statistics.median(o), statistics.median(p)
            rows.append(
                {
                    "algo": algo,
                    "mech": mech,
                    "dofs": DOFS[mech],
                    "ours_ns": round(om, 2),
                    "pinocchio_ns": round(pm, 2),
                    "ratio_ours_over_pinocchio": round(om / pm, 4),
                    "speedup": round(pm / om, 3),
                    "ours_min_ns": round(min(mins[("ours", algo, mech)]), 2),
                    "pinocchio_min_ns": round(min(mins[("pinocchio", algo, mech)]), 2),
                    # the fast-state table's cells: the fastest round's median
                    "ours_fast_ns": round(min(o), 2),
                    "pinocchio_fast_ns": round(min(p), 2),
                    "rounds": min(len(o), len(p)),
                }
            )
    with open(out_csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)

    # algorithm x mechanism; a cell: ours / Pinocchio (their ratio)
    by = {(r["algo"], r["mech"]): r for r in rows}
    mechs = [m for m in MECHS if any((a, m) in by for a in ALGOS)]

    def cell(ours, pin, ratio):
        return f"{fmt_ns(ours)} / {fmt_ns(pin)} (**{ratio:.2f}**)"

    def print_table(title, table_rows):
        print(f"| {title} | " + " | ".join(MECH_NAMES[m] for m in mechs) + " |")
        print("|---|" + "---:|" * len(mechs))
        for name, cells in table_rows:
            print(f"| {name} | " + " | ".join(c or "" for c in cells) + " |")

    table_rows = []
    for algo in ALGOS:
        if not any((algo, m) in by for m in mechs):
            continue
        cells = [
            cell(r["ours_ns"], r["pinocchio_ns"], r["ratio_ours_over_pinocchio"]) if (r := by.get((algo, m))) else None
            for m in mechs
        ]
        table_rows.append((ALGO_NAMES[algo], cells))
    # the floor of CRBA's arithmetic (ours only, where it applies), against Pinocchio's CRBA
    floors = [
        ("crba_floor", "floor: CRBA's bare arithmetic (ours, `crba_floor`) / Pinocchio's CRBA"),
        ("crba_floor_sum", "floor, rotations from the summed angles (`crba_floor_sum`) / Pinocchio's CRBA"),
    ]
    for key, title in floors:
        cells = []
        for m in mechs:
            o, p = med.get(("ours", key, m)), by.get(("crba", m))
            if o and p:
                f = statistics.median(o)
                cells.append(cell(f, p["pinocchio_ns"], f / p["pinocchio_ns"]))
            else:
                cells.append(None)
        if any(cells):
            table_rows.append((title, cells))
    print_table("ours / Pinocchio (ratio)", table_rows)
    print()
    print(f"(median over {rows[0]['rounds']} interleaved rounds of the per-round medians; CSV: {out_csv})")

    # the same cells from each library's fastest round: on a machine that switches between a
    # fast and a slow state, the median of a column depends on how many of its rounds fell into
    # the slow state; the minimum over rounds of the per-round medians is each library in the
    # fast state, and the same statistic for both
    print()
    fast_rows = []
    for algo in ALGOS[:8]:
        cells = []
        for m in mechs:
            o, p = med.get(("ours", algo, m)), med.get(("pinocchio", algo, m))
            cells.append(cell(min(o), min(p), min(o) / min(p)) if o and p else None)
        fast_rows.append((ALGO_NAMES[algo], cells))
    print_table("fast state: min over rounds of the per-round medians", fast_rows)

    if memory:
        mem = {}
        for line in open(memory):
            if not line.startswith("MEMORY,"):
                continue
            _, lib, mech, bodies, size, heap, allocs = line.strip().split(",")
            mem[(lib, mech)] = (int(bodies), int(size), int(heap), int(allocs))
        print()
        print("| mechanism | ours: size_of + heap | ours per body | Pinocchio: sizeof + heap | Pinocchio per body | Pinocchio / ours |")
        print("|---|---:|---:|---:|---:|---:|")
        for mech in MECHS:
            if ("ours", mech) not in mem or ("pinocchio", mech) not in mem:
                continue
            nb, os_, oh, oa = mem[("ours", mech)]
            _, ps, ph, pa = mem[("pinocchio", mech)]
            ot, pt = os_ + oh, ps + ph
            print(
                f"| {MECH_NAMES[mech]} | {os_} + {oh} = {ot} B ({oa} allocations) | {ot / nb:.0f} B | "
                f"{ps} + {ph} = {pt} B ({pa} allocations) | {pt / nb:.0f} B | {pt / ot:.1f} |"
            )


PHASES = [
    ("poses", "poses (FK, incl. sin_cos)"),
    ("sincos", "n sin_cos alone"),
    ("crba", "CRBA"),
    ("crba_rows01", "rows 0, 1 of H only (`crba_rows`)"),
    ("balance_update", "balance plant gains (`gains::plant_gains`)"),
    ("bias", "bias C (RNEA, qdd = 0)"),
    ("copy_h", "copy H"),
    ("copy_h+ltdl_factor", "copy H + LTDL factor"),
    ("ltdl_solve", "LTDL solve"),
    ("fd_crba_total", "H + LTDL FD, total"),
]


def phases(path):
    """Ours only: the phases of CRBA forward dynamics timed one by one (medians)."""
    t = {}
    for line in open(path):
        if line.startswith("PHASE,"):
            _, _, phase, mech, m, _ = line.strip().split(",")
            t[(phase, mech)] = float(m)
    mechs = [m for m in MECHS if ("poses", m) in t]
    print("| phase (ours) | " + " | ".join(MECH_NAMES[m] for m in mechs) + " |")
    print("|---|" + "---:|" * len(mechs))
    for key, name in PHASES:
        print(f"| {name} | " + " | ".join(fmt_ns(t[(key, m)]) if (key, m) in t else "-" for m in mechs) + " |")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "check":
        sys.exit(0 if check(sys.argv[2]) else 1)
    elif len(sys.argv) >= 3 and sys.argv[1] == "phases":
        phases(sys.argv[2])
    elif len(sys.argv) >= 5 and sys.argv[1] == "table":
        table(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        print(__doc__)
        sys.exit(2)

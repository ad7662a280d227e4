//! Our side of the side-by-side comparison with Pinocchio (see `benches/compare/README.md`).
//!
//! Times forward kinematics, CRBA, RNEA, ABA, CRBA + tree-sparse LTDL forward dynamics and the
//! centre of mass on the same mechanisms and the same cycled pseudo-random states as
//! `pinocchio.cpp` (the same splitmix64 stream, drawn in the same order), with the same batch
//! timing (`std::time::Instant`; batches of at least 200 us, 41 batches, median and minimum of
//! the per-call times), and prints the same line format:
//!
//! ```text
//! cargo bench --bench compare                    # time, 1 round
//! cargo bench --bench compare -- time 5 [algo]   # 5 rounds (only one algorithm if given)
//! cargo bench --bench compare -- check           # H, tau and ABA(tau) at the shared state
//! cargo bench --bench compare -- memory          # bytes of Data (counting allocator)
//! cargo bench --bench compare -- phases          # forward dynamics phase by phase (ours)
//! cargo bench --bench compare -- count crba chain3 10000  # fixed calls, for callgrind
//! ```
//!
//! `count` runs one algorithm a fixed number of times on one mechanism and nothing else, so
//! that `valgrind --tool=callgrind` gives instructions per call (the inclusive count of the
//! algorithm's function divided by its calls): a measure that does not care about the load of
//! a shared machine, used for A/B decisions.
//!
//! Lines: `RESULT,ours,<algo>,<mech>,<median_ns>,<min_ns>`; `CHECK,ours,<mech>,<what>,<values>`;
//! `MEMORY,ours,<mech>,<bodies>,<size_of Data>,<heap bytes>,<allocations>`. The extra algorithm
//! `sincos` is the floor set by the joint angles: the engine's `sin_cos_slice` over the `n`
//! joint angles alone, as the algorithms call it first (`sincos_libm`: `n` calls of the C
//! library's, `f64::sin_cos`).
//!
//! The workspace's counting global allocator ([`planar_testkit::Counting`]) measures `Data`'s
//! heap and checks that no timed loop allocates.

use planar::balance::{BalanceSystem, Workspace, plant_gains};
use planar::multibody::{
    AbaDerivatives, Data, ExternalForces, Model, RneaDerivatives, aba, aba_derivatives, bias_forces,
    center_of_mass, crba, crba_rows, forward_dynamics_crba, forward_kinematics, ltdl_factor, ltdl_solve,
    models, rnea, rnea_derivatives, spatial::trig,
};
use planar_testkit::SplitMix64;
use std::hint::black_box;
use std::time::Instant;

#[global_allocator]
static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;

/// The mechanisms of the comparison, named as in `pinocchio.cpp`.
fn mechanisms() -> Vec<(String, Model)> {
    let mut m: Vec<(String, Model)> =
        [3, 6, 12, 24, 48].iter().map(|&n| (format!("chain{n}"), models::revolute_chain(n))).collect();
    m.push(("biped".into(), models::sagittal_biped()));
    m.push(("triple".into(), models::triple_pendulum()));
    m
}

/// States cycled in every timed loop (a power of two).
const K: usize = 32;
/// Timed batches per measurement.
const BATCHES: usize = 41;

/// `K` states `(q, qd, qdd, tau)`: q uniform in [-pi, pi), the rest in [-1, 1).
struct States {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    qdd: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
}

fn make_states(n: usize) -> States {
    // splitmix64, the same stream as `pinocchio.cpp`
    let mut rng = SplitMix64(0x5EED_0000 + n as u64);
    let mut st = States { q: vec![], qd: vec![], qdd: vec![], tau: vec![] };
    for _ in 0..K {
        st.q.push((0..n).map(|_| std::f64::consts::PI * rng.uniform(-1.0, 1.0)).collect());
        st.qd.push((0..n).map(|_| rng.uniform(-1.0, 1.0)).collect());
        st.qdd.push((0..n).map(|_| rng.uniform(-1.0, 1.0)).collect());
        st.tau.push((0..n).map(|_| rng.uniform(-1.0, 1.0)).collect());
    }
    st
}

/// Median and minimum per-call time in ns; also the number of allocations during the batches.
fn measure(mut f: impl FnMut(usize)) -> (f64, f64, usize) {
    let mut iters = 1usize;
    loop {
        let t0 = Instant::now();
        for i in 0..iters {
            f(i & (K - 1));
        }
        if t0.elapsed().as_nanos() >= 200_000 {
            break;
        }
        iters *= 2;
    }
    let mut per_call = Vec::with_capacity(BATCHES);
    let calls0 = planar_testkit::count();
    for _ in 0..BATCHES {
        let t0 = Instant::now();
        for i in 0..iters {
            f(i & (K - 1));
        }
        per_call.push(t0.elapsed().as_nanos() as f64 / iters as f64);
    }
    // the Vec above was allocated before `calls0`; pushes stay within its capacity
    let allocs = planar_testkit::count() - calls0;
    per_call.sort_by(f64::total_cmp);
    (per_call[BATCHES / 2], per_call[0], allocs)
}

fn report(algo: &str, mech: &str, (median, min, allocs): (f64, f64, usize)) {
    println!("RESULT,ours,{algo},{mech},{median:.2},{min:.2}");
    if allocs != 0 {
        eprintln!("warning: {algo} on {mech} allocated {allocs} times in the timed loop");
    }
}

fn time_all(mechs: &[(String, Model)], only: Option<&str>) {
    let want = |a: &str| only.is_none_or(|o| o == a);
    for (name, model) in mechs {
        let mut data = Data::new(model);
        let st = make_states(model.nv());
        let d = &mut data;
        if want("fk") {
            report(
                "fk",
                name,
                measure(|k| {
                    forward_kinematics(model, d, &st.q[k]).unwrap();
                    black_box(&d.x_world());
                }),
            );
        }
        if want("crba") {
            report(
                "crba",
                name,
                measure(|k| {
                    black_box(crba(model, d, &st.q[k]).unwrap());
                }),
            );
        }
        if want("rnea") {
            report(
                "rnea",
                name,
                measure(|k| {
                    black_box(rnea(model, d, &st.q[k], &st.qd[k], &st.qdd[k], ExternalForces::None).unwrap());
                }),
            );
        }
        if want("aba") {
            report(
                "aba",
                name,
                measure(|k| {
                    black_box(aba(model, d, &st.q[k], &st.qd[k], &st.tau[k], ExternalForces::None).unwrap());
                }),
            );
        }
        if want("rnea_deriv") {
            let mut out = RneaDerivatives::new(model);
            report(
                "rnea_deriv",
                name,
                measure(|k| {
                    let f_ext = ExternalForces::None;
                    rnea_derivatives(model, d, &mut out, &st.q[k], &st.qd[k], &st.qdd[k], f_ext).unwrap();
                    black_box(out.dtau_dq()[(0, 0)]);
                }),
            );
        }
        if want("aba_deriv") {
            let mut out = AbaDerivatives::new(model);
            report(
                "aba_deriv",
                name,
                measure(|k| {
                    let f_ext = ExternalForces::None;
                    aba_derivatives(model, d, &mut out, &st.q[k], &st.qd[k], &st.tau[k], f_ext).unwrap();
                    black_box(out.dqdd_dq()[(0, 0)]);
                }),
            );
        }
        if want("fd_chol") {
            report(
                "fd_chol",
                name,
                measure(|k| {
                    black_box(
                        forward_dynamics_crba(
                            model,
                            d,
                            &st.q[k],
                            &st.qd[k],
                            &st.tau[k],
                            ExternalForces::None,
                        )
                        .unwrap(),
                    );
                }),
            );
        }
        if want("com") {
            report(
                "com",
                name,
                measure(|k| {
                    black_box(center_of_mass(model, d, &st.q[k]).unwrap());
                }),
            );
        }
        if want("crba_floor") {
            // the arithmetic floor of CRBA on a short revolute chain (see `FloorChain`)
            match model.nv() {
                3 => time_floor::<3>(name, model, &st, &data),
                6 => time_floor::<6>(name, model, &st, &data),
                _ => {}
            }
        }
        if want("sincos") {
            // the floor: one sine-cosine pair per joint angle, with the engine's
            // `spatial::trig::sin_cos_slice` (what the algorithms call first) ...
            let (mut sb, mut cb) = (vec![0.0; model.nv()], vec![0.0; model.nv()]);
            report(
                "sincos",
                name,
                measure(|k| {
                    trig::sin_cos_slice(black_box(&st.q[k]), &mut sb, &mut cb);
                    black_box((&sb, &cb));
                }),
            );
        }
        if want("sincos_libm") {
            // ... and with the C library's, through `f64::sin_cos`
            report(
                "sincos_libm",
                name,
                measure(|k| {
                    black_box(sum_sin_cos(black_box(&st.q[k]), f64::sin_cos));
                }),
            );
        }
    }
}

/// Where the time of forward dynamics goes: its phases timed one by one (ours only), as
/// `PHASE,ours,<phase>,<mech>,<median_ns>,<min_ns>` lines.
fn phases(mechs: &[(String, Model)]) {
    let line = |phase: &str, mech: &str, (median, min, _): (f64, f64, usize)| {
        println!("PHASE,ours,{phase},{mech},{median:.2},{min:.2}");
    };
    for (name, model) in mechs {
        let mut data = Data::new(model);
        let st = make_states(model.nv());
        let d = &mut data;
        line(
            "poses",
            name,
            measure(|k| {
                black_box(forward_kinematics(model, d, &st.q[k]).unwrap());
            }),
        );
        line(
            "crba",
            name,
            measure(|k| {
                black_box(crba(model, d, &st.q[k]).unwrap());
            }),
        );
        line(
            "bias",
            name,
            measure(|k| {
                black_box(bias_forces(model, d, &st.q[k], &st.qd[k], ExternalForces::None).unwrap());
            }),
        );
        // factor and solve on the H of one state (a fresh copy per call; the copy timed apart)
        crba(model, d, &st.q[0]).unwrap();
        let h = d.h().clone();
        let mut l = h.clone();
        line("copy_h", name, measure(|_| l.copy_from(black_box(&h))));
        line(
            "copy_h+ltdl_factor",
            name,
            measure(|_| {
                l.copy_from(black_box(&h));
                ltdl_factor(model, &mut l).unwrap();
            }),
        );
        let mut b = st.tau[0].clone();
        line(
            "ltdl_solve",
            name,
            measure(|k| {
                b.copy_from_slice(&st.tau[k]);
                ltdl_solve(model, &l, black_box(&mut b)).unwrap();
            }),
        );
        line(
            "fd_crba_total",
            name,
            measure(|k| {
                black_box(
                    forward_dynamics_crba(model, d, &st.q[k], &st.qd[k], &st.tau[k], ExternalForces::None)
                        .unwrap(),
                );
            }),
        );
        let (mut sb, mut cb) = (vec![0.0; model.nv()], vec![0.0; model.nv()]);
        line(
            "sincos",
            name,
            measure(|k| {
                trig::sin_cos_slice(black_box(&st.q[k]), &mut sb, &mut cb);
                black_box((&sb, &cb));
            }),
        );
        // what the balance model needs of H: rows 0 and 1, in O(n), against the full CRBA above
        let mut rows = nalgebra::DMatrix::zeros(2, model.nv());
        line(
            "crba_rows01",
            name,
            measure(|k| {
                crba_rows(model, d, &st.q[k], &[0, 1], &mut rows).unwrap();
                black_box(&rows);
            }),
        );
        // the balance crate's whole plant-gain update (eqs. 5, 8-12, 18-25, 35-40), where the
        // mechanism stands on a revolute joint on the fixed base (not the floating biped)
        if let Ok(sys) = BalanceSystem::with_identity(model, &model.joint_names()[1]) {
            let mut ws = Workspace::new(&sys);
            line(
                "balance_update",
                name,
                measure(|k| {
                    black_box(plant_gains(&sys, &mut ws, &st.q[k], &st.qd[k]).unwrap());
                }),
            );
        }
    }
}

/// `calls` calls of one algorithm on one mechanism (for instruction counts under callgrind).
fn count(mechs: &[(String, Model)], algo: &str, mech: &str, calls: usize) {
    // the mechanisms of the comparison, or `chainN`: a revolute chain of any N (for cutoffs)
    let extra = mech.strip_prefix("chain").and_then(|n| n.parse().ok()).map(models::revolute_chain);
    let Some(model) = mechs.iter().find(|(n, _)| n == mech).map(|(_, m)| m).or(extra.as_ref()) else {
        eprintln!("unknown mechanism `{mech}`");
        std::process::exit(2);
    };
    let mut data = Data::new(model);
    let st = make_states(model.nv());
    let d = &mut data;
    let none = ExternalForces::None;
    let (mut sb, mut cb) = (vec![0.0; model.nv()], vec![0.0; model.nv()]);
    let (mut rd, mut ad) = (RneaDerivatives::new(model), AbaDerivatives::new(model));
    for i in 0..calls {
        let k = i & (K - 1);
        match algo {
            "fk" => {
                black_box(forward_kinematics(model, d, &st.q[k]).unwrap());
            }
            "crba" => {
                black_box(crba(model, d, &st.q[k]).unwrap());
            }
            "rnea" => {
                black_box(rnea(model, d, &st.q[k], &st.qd[k], &st.qdd[k], none).unwrap());
            }
            "aba" => {
                black_box(aba(model, d, &st.q[k], &st.qd[k], &st.tau[k], none).unwrap());
            }
            "fd_chol" => {
                black_box(forward_dynamics_crba(model, d, &st.q[k], &st.qd[k], &st.tau[k], none).unwrap());
            }
            "com" => {
                black_box(center_of_mass(model, d, &st.q[k]).unwrap());
            }
            "rnea_deriv" => {
                rnea_derivatives(model, d, &mut rd, &st.q[k], &st.qd[k], &st.qdd[k], none).unwrap();
                black_box(rd.dtau_dq()[(0, 0)]);
            }
            "aba_deriv" => {
                aba_derivatives(model, d, &mut ad, &st.q[k], &st.qd[k], &st.tau[k], none).unwrap();
                black_box(ad.dqdd_dq()[(0, 0)]);
            }
            "sincos" => {
                trig::sin_cos_slice(black_box(&st.q[k]), &mut sb, &mut cb);
                black_box((&sb, &cb));
            }
            other => {
                eprintln!("unknown algorithm `{other}`");
                std::process::exit(2);
            }
        }
    }
    black_box(&d.x_world());
}

/// The floor of CRBA's arithmetic on a chain of N revolute-z joints: H written straight from
/// the joint angles with nothing but the operations the algorithm cannot avoid, all bounds
/// known at compile time and every intermediate in local arrays (no `Data`, no joint types, no
/// composites or axes kept, no checks of the input):
///
/// 1. the N sines and cosines (`sin_cos_slice`, as the engine calls it);
/// 2. outward: the body rotations by composition, the joint positions `p_i` and the centres
///    of mass `g_i` in world coordinates;
/// 3. inward: the composite's first moment `h = sum m g` and rotational inertia about the
///    world origin `J = sum (I_com + m |g|^2)` (its mass is a constant of the model), and
///    `F_i = I^c_i S_i` with `S_i = (1, p_iy, -p_ix)`;
/// 4. `H_rc = H_cr = S_r . F_c` for r <= c.
///
/// Applies to chains whose joint placements are pure translations (the benchmark chains and
/// the triple pendulum); `time_floor` checks it against `crba` before timing it.
struct FloorChain<const N: usize> {
    t: [[f64; 2]; N],
    m: [f64; N],
    m_sub: [f64; N],
    com: [[f64; 2]; N],
    i_com: [f64; N],
}

impl<const N: usize> FloorChain<N> {
    fn new(model: &Model) -> Option<Self> {
        if model.nv() != N || !model.is_chain() {
            return None;
        }
        let mut f = FloorChain {
            t: [[0.0; 2]; N],
            m: [0.0; N],
            m_sub: [0.0; N],
            com: [[0.0; 2]; N],
            i_com: [0.0; N],
        };
        for k in 0..N {
            let (x, b) = (model.x_tree()[k + 1], model.inertias()[k + 1]);
            if x.c != 1.0
                || x.s != 0.0
                || model.armature()[k + 1] != 0.0
                || !model.joint_types()[k + 1].is_revolute()
            {
                return None;
            }
            f.t[k] = x.r;
            f.m[k] = b.m;
            f.com[k] = [b.h[0] / b.m, b.h[1] / b.m];
            f.i_com[k] = b.i_o - (b.h[0] * b.h[0] + b.h[1] * b.h[1]) / b.m;
        }
        for k in (0..N).rev() {
            f.m_sub[k] = f.m[k] + if k + 1 < N { f.m_sub[k + 1] } else { 0.0 };
        }
        Some(f)
    }

    /// H into `h`. With `SUM_ANGLES` the body rotations come from the sines and cosines of the
    /// summed joint angles (no chain of rotation products, another rounding of the angles)
    /// instead of composing the joints' rotations.
    #[inline(never)]
    fn crba<const SUM_ANGLES: bool>(&self, q: &[f64; N], h: &mut [[f64; N]; N]) {
        // the engine's fixed-size sine-cosine (one padded block below 4 angles); the states
        // are in its range
        let (sq, cq) = if SUM_ANGLES {
            let (mut sum, mut a) = ([0.0; N], 0.0);
            for i in 0..N {
                a += q[i];
                sum[i] = a;
            }
            trig::sin_cos_in_range(&sum)
        } else {
            trig::sin_cos_in_range(q)
        }
        .unwrap_or(([0.0; N], [1.0; N]));
        let (mut px, mut py, mut gx, mut gy) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
        let (mut c, mut s, mut x, mut y) = (1.0, 0.0, 0.0, 0.0);
        for i in 0..N {
            let t = self.t[i];
            x += c * t[0] - s * t[1];
            y += s * t[0] + c * t[1];
            (c, s) = if SUM_ANGLES { (cq[i], sq[i]) } else { (c * cq[i] - s * sq[i], s * cq[i] + c * sq[i]) };
            let g = self.com[i];
            (px[i], py[i]) = (x, y);
            (gx[i], gy[i]) = (x + c * g[0] - s * g[1], y + s * g[0] + c * g[1]);
        }
        let (mut fnn, mut fx, mut fy) = ([0.0; N], [0.0; N], [0.0; N]);
        let (mut hx, mut hy, mut j) = (0.0, 0.0, 0.0);
        for i in (0..N).rev() {
            let m = self.m[i];
            hx += m * gx[i];
            hy += m * gy[i];
            j += self.i_com[i] + m * (gx[i] * gx[i] + gy[i] * gy[i]);
            let mc = self.m_sub[i];
            fnn[i] = j - (hx * px[i] + hy * py[i]);
            fx[i] = mc * py[i] - hy;
            fy[i] = hx - mc * px[i];
        }
        for c in 0..N {
            for r in 0..=c {
                let v = fnn[c] + py[r] * fx[c] - px[r] * fy[c];
                h[c][r] = v;
                h[r][c] = v;
            }
        }
    }
}

/// Times [`FloorChain`] as `crba_floor` (rotations composed, as the engine does) and
/// `crba_floor_sum` (from the summed angles) after checking both against `crba` at the first
/// state.
fn time_floor<const N: usize>(name: &str, model: &Model, st: &States, data: &Data) {
    let Some(floor) = FloorChain::<N>::new(model) else {
        return;
    };
    let mut d = data.clone();
    let q: Vec<[f64; N]> = st.q.iter().map(|q| q.as_slice().try_into().expect("N angles")).collect();
    let want = crba(model, &mut d, &st.q[0]).expect("crba").clone();
    check_and_time_floor::<N, false>("crba_floor", name, &floor, &q, &want);
    check_and_time_floor::<N, true>("crba_floor_sum", name, &floor, &q, &want);
}

/// One variant of [`FloorChain::crba`]: checked against `want` (H from `crba` at `q[0]`), then
/// timed on the cycled states as `algo`.
fn check_and_time_floor<const N: usize, const SUM_ANGLES: bool>(
    algo: &str,
    name: &str,
    floor: &FloorChain<N>,
    q: &[[f64; N]],
    want: &nalgebra::DMatrix<f64>,
) {
    let mut h = [[0.0; N]; N];
    floor.crba::<SUM_ANGLES>(&q[0], &mut h);
    for c in 0..N {
        for r in 0..N {
            let err = (h[c][r] - want[(r, c)]).abs();
            assert!(err <= 1e-13 * (1.0 + want[(r, c)].abs()), "{algo} on {name} at ({r}, {c}): {err:e}");
        }
    }
    report(
        algo,
        name,
        measure(|k| {
            floor.crba::<SUM_ANGLES>(black_box(&q[k]), &mut h);
            black_box(&h);
        }),
    );
}

/// `sum(sin q_i + cos q_i)` with the given `sin_cos`.
#[inline(always)]
fn sum_sin_cos(q: &[f64], sin_cos: impl Fn(f64) -> (f64, f64)) -> f64 {
    q.iter().map(|&x| sin_cos(x)).fold(0.0, |acc, (s, c)| acc + s + c)
}

/// The shared check state (the same formula as `pinocchio.cpp`).
fn check_state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nf = n as f64;
    let q = (0..n).map(|i| 0.1 * (i as f64 + 1.0) - 0.3 * (i * i) as f64 / nf).collect();
    let qd = (0..n).map(|i| 0.5 - 0.07 * i as f64).collect();
    let qdd = (0..n).map(|i| 0.2 + 0.03 * i as f64).collect();
    (q, qd, qdd)
}

fn print_vec(mech: &str, what: &str, v: &[f64]) {
    let s: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    println!("CHECK,ours,{mech},{what},{}", s.join(" "));
}

fn check_all(mechs: &[(String, Model)]) {
    for (name, model) in mechs {
        let mut data = Data::new(model);
        let (q, qd, qdd) = check_state(model.nv());
        let h = crba(model, &mut data, &q).unwrap().clone();
        print_vec(name, "H", h.as_slice());
        let tau = rnea(model, &mut data, &q, &qd, &qdd, ExternalForces::None).unwrap().clone();
        print_vec(name, "tau", tau.as_slice());
        let qdd2 = aba(model, &mut data, &q, &qd, tau.as_slice(), ExternalForces::None).unwrap();
        print_vec(name, "qdd_from_tau", qdd2.as_slice());
    }
}

fn memory_all(mechs: &[(String, Model)]) {
    for (name, model) in mechs {
        let (b0, c0) = (planar_testkit::bytes(), planar_testkit::count());
        let data = black_box(Data::new(model));
        let (b1, c1) = (planar_testkit::bytes(), planar_testkit::count());
        println!("MEMORY,ours,{name},{},{},{},{}", model.nv(), std::mem::size_of::<Data>(), b1 - b0, c1 - c0);
        drop(data);
    }
}

fn main() {
    // `cargo bench` passes `--bench`; ignore flags
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let mechs = mechanisms();
    match args.first().map(String::as_str) {
        None | Some("time") => {
            let rounds = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(1);
            let only = args.get(2).map(String::as_str);
            for _ in 0..rounds {
                time_all(&mechs, only);
            }
        }
        Some("check") => check_all(&mechs),
        Some("memory") => memory_all(&mechs),
        Some("phases") => phases(&mechs),
        Some("count") => {
            let algo = args.get(1).map_or("crba", String::as_str);
            let mech = args.get(2).map_or("chain3", String::as_str);
            let calls: usize = args.get(3).and_then(|r| r.parse().ok()).unwrap_or(10_000);
            count(&mechs, algo, mech, calls);
        }
        Some(other) => {
            eprintln!(
                "unknown mode `{other}`: use time [rounds [algo]] | check | memory | phases | count algo mech calls"
            );
            std::process::exit(2);
        }
    }
}

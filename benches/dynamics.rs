//! Criterion benchmarks of the core engine: forward kinematics, CRBA, RNEA, ABA,
//! CRBA + LTDL + solve, centre of mass and momentum on revolute chains (N = 3 .. 48), the
//! sagittal biped and the paper's triple pendulum, and the derivatives of the RNEA and the ABA (`rnea_derivatives`, `aba_derivatives`).
//! States are cycled from a fixed random set.
//! `simulator_step`: one RK4 step of the triple pendulum with its joint limits ignored,
//! enforced without a contact, and enforced with all three joints resting on their stops.
//!
//! Run: `cargo bench --bench dynamics` (add `-- crba` to filter).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use planar::multibody::*;
use std::hint::black_box;
use std::time::Duration;

struct States {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
}

fn states(n: usize) -> States {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut make = |k: f64| (0..64).map(|_| (0..n).map(|_| k * r()).collect()).collect();
    States { q: make(3.0), qd: make(2.0), u: make(5.0) }
}

fn mechanisms() -> Vec<(String, Model)> {
    let mut v: Vec<(String, Model)> =
        [3, 6, 12, 24, 48].iter().map(|&n| (format!("chain{n}"), models::revolute_chain(n))).collect();
    v.push(("biped".into(), models::sagittal_biped()));
    v.push(("triple_pendulum".into(), models::triple_pendulum()));
    v
}

fn bench(c: &mut Criterion) {
    let all = mechanisms();
    macro_rules! group {
        ($name:expr, |$m:ident, $d:ident, $s:ident, $k:ident| $body:expr) => {{
            let mut g = c.benchmark_group($name);
            g.warm_up_time(Duration::from_millis(300))
                .measurement_time(Duration::from_millis(1000))
                .sample_size(40);
            for (label, $m) in &all {
                let $s = states($m.nv());
                let mut $d = Data::new($m);
                let mut $k = 0usize;
                g.bench_function(BenchmarkId::from_parameter(label), |b| {
                    b.iter(|| {
                        $k = ($k + 1) & 63;
                        black_box($body);
                    })
                });
            }
            g.finish();
        }};
    }
    group!("forward_kinematics", |m, d, s, k| forward_kinematics(m, &mut d, &s.q[k]).is_ok());
    group!("crba", |m, d, s, k| crba(m, &mut d, &s.q[k]).map(|h| h[(0, 0)]).ok());
    group!("rnea", |m, d, s, k| rnea(m, &mut d, &s.q[k], &s.qd[k], &s.u[k], ExternalForces::None)
        .map(|t| t[0])
        .ok());
    group!("aba", |m, d, s, k| aba(m, &mut d, &s.q[k], &s.qd[k], &s.u[k], ExternalForces::None)
        .map(|t| t[0])
        .ok());
    group!("crba_ltdl_fd", |m, d, s, k| forward_dynamics_crba(
        m,
        &mut d,
        &s.q[k],
        &s.qd[k],
        &s.u[k],
        ExternalForces::None
    )
    .map(|t| t[0])
    .ok());
    group!("center_of_mass", |m, d, s, k| center_of_mass(m, &mut d, &s.q[k]).ok());
    group!("momentum", |m, d, s, k| momentum(m, &mut d, &s.q[k], &s.qd[k]).ok());
    // the derivatives keep their own workspace beside Data
    with_workspace(c, "rnea_derivatives", &all, RneaDerivatives::new, |m, d, w, s, k| {
        rnea_derivatives(m, d, w, &s.q[k], &s.qd[k], &s.u[k], ExternalForces::None).is_ok()
    });
    with_workspace(c, "aba_derivatives", &all, AbaDerivatives::new, |m, d, w, s, k| {
        aba_derivatives(m, d, w, &s.q[k], &s.qd[k], &s.u[k], ExternalForces::None).is_ok()
    });
}

/// A group of one algorithm that writes into a workspace `W` of its own beside `Data`.
fn with_workspace<W>(
    c: &mut Criterion,
    name: &str,
    all: &[(String, Model)],
    new: fn(&Model) -> W,
    f: fn(&Model, &mut Data, &mut W, &States, usize) -> bool,
) {
    let mut g = c.benchmark_group(name);
    g.warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_millis(1000)).sample_size(40);
    for (label, m) in all {
        let s = states(m.nv());
        let (mut d, mut w) = (Data::new(m), new(m));
        let mut k = 0usize;
        g.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| {
                k = (k + 1) & 63;
                black_box(f(m, &mut d, &mut w, &s, k));
            })
        });
    }
    g.finish();
}

/// `Simulator::step` on the swinging triple pendulum (no contact: limits ignored, or enforced
/// at +-100 rad), and held by its motors against stops at +-0.5 rad (a contact at every joint
/// in every step).
fn simulator(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulator_step");
    g.warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_millis(1000)).sample_size(40);
    let cases = [
        ("ignored", 100.0, LimitMode::Ignore),
        ("no_contact", 100.0, LimitMode::Enforce),
        ("resting", 0.5, LimitMode::Enforce),
    ];
    for (label, limit, mode) in cases {
        let mut b = ModelBuilder::from_model(&models::triple_pendulum());
        for j in ["q1", "q2", "q3"] {
            b.update_joint_limits(j, |l| (l.lower, l.upper) = (-limit, limit)).expect("valid limits");
        }
        let model = b.build().expect("a valid model");
        let mut sim = Simulator::new(&model, SimOptions { limits: mode, ..SimOptions::default() });
        let (mut q, mut qd) = if limit < 1.0 {
            (vec![0.5; 3], vec![0.0; 3])
        } else {
            (vec![std::f64::consts::PI - 0.8, 0.3, -0.2], vec![0.0, 0.5, 0.0])
        };
        let push = if limit < 1.0 { 5.0 } else { 0.0 };
        let mut ctrl = |_: f64, _: &[f64], _: &[f64], u: &mut [f64]| u.iter_mut().for_each(|x| *x = push);
        let mut t = 0.0;
        g.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| {
                sim.step(&model, t, &mut q, &mut qd, &mut ctrl, ExternalForces::None).unwrap();
                t += 1e-3;
                black_box(sim.events().len())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, simulator);
criterion_main!(benches);

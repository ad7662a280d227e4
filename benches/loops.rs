//! Constrained forward dynamics of looped mechanisms: projection onto independent coordinates
//! versus the KKT (Lagrange multiplier) form, for the four-bar and ladders of N stacked
//! four-bars (N = 1, 4, 16: 3N joints, 2N constraint rows, N degrees of freedom).
//!
//! Group `loop_derivatives`: the derivatives of the projected dynamics and of the constraint
//! forces with respect to y, yd and tau (`forward_dynamics_derivatives`, which includes one
//! forward dynamics) for the four-bar, the slider-crank and the five-bar.
//!
//! Run: `cargo bench --bench loops`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use planar::multibody::loops::mechanisms::{
    FourBar, five_bar, four_bar, four_bar_closed_form, four_bar_ladder, four_bar_ladder_configuration,
    slider_crank,
};
use planar::multibody::loops::{
    AssemblyOptions, LoopData, LoopDerivatives, assemble, assemble_velocities, evaluate_constraints,
    forward_dynamics, forward_dynamics_derivatives, forward_dynamics_kkt, projection,
};
use planar::multibody::{Model, Real};
use std::hint::black_box;

fn state(model: &Model, q0: Vec<Real>) -> (LoopData, Vec<Real>, Vec<Real>, Vec<Real>) {
    let n = model.nv();
    let mut ld = LoopData::new(model);
    let mut q = q0;
    assemble(model, &mut ld, &mut q, &AssemblyOptions::default()).expect("assembles");
    let mut qd: Vec<Real> = (0..n).map(|i| 0.5 - 0.05 * i as Real).collect();
    assemble_velocities(model, &mut ld, &q, &mut qd).expect("velocities");
    let tau = vec![0.1; n];
    (ld, q, qd, tau)
}

fn bench(c: &mut Criterion) {
    let p = FourBar::default();
    let mut group = c.benchmark_group("loops_fd");
    let fb = four_bar(&p).expect("four-bar");
    let mut cases: Vec<(String, Model, Vec<Real>)> =
        vec![("four_bar".into(), fb, four_bar_closed_form(&p, 0.7, true).expect("closes").to_vec())];
    for n in [1usize, 4, 16] {
        let m = four_bar_ladder(n, &p).expect("ladder");
        cases.push((
            format!("ladder_{n}"),
            m,
            four_bar_ladder_configuration(n, &p, 0.7, true).expect("closes"),
        ));
    }
    for (name, model, q0) in &cases {
        let (mut ld, q, qd, tau) = state(model, q0.clone());
        group.bench_function(BenchmarkId::new("projection", name), |b| {
            b.iter(|| {
                forward_dynamics(model, &mut ld, black_box(&q), black_box(&qd), black_box(&tau), &[])
                    .expect("fd")[0]
            })
        });
        // the parts of the projection method: constraint evaluation (phi, K, k), and that plus
        // the LU of K_z, G and g
        group.bench_function(BenchmarkId::new("constraints", name), |b| {
            b.iter(|| evaluate_constraints(model, &mut ld, black_box(&q), black_box(&qd)).expect("k"))
        });
        group.bench_function(BenchmarkId::new("g_loop", name), |b| {
            b.iter(|| projection(model, &mut ld, black_box(&q), black_box(&qd)).expect("G").1[0])
        });
        group.bench_function(BenchmarkId::new("kkt", name), |b| {
            b.iter(|| {
                forward_dynamics_kkt(model, &mut ld, black_box(&q), black_box(&qd), black_box(&tau), &[])
                    .expect("kkt")[0]
            })
        });
    }
    group.finish();
}

fn bench_derivatives(c: &mut Criterion) {
    let p = FourBar::default();
    let mut group = c.benchmark_group("loop_derivatives");
    let cases: Vec<(&str, Model, Vec<Real>)> = vec![
        (
            "four_bar",
            four_bar(&p).expect("four-bar"),
            four_bar_closed_form(&p, 0.7, true).expect("closes").to_vec(),
        ),
        ("slider_crank", slider_crank(0.3, 1.0, 0.1).expect("slider-crank"), vec![0.6, -0.8, 1.2]),
        ("five_bar", five_bar(0.4, 0.3, 0.4).expect("five-bar"), vec![1.9, -1.2, 1.2, 1.2]),
    ];
    for (name, model, q0) in &cases {
        let (mut ld, q, qd, tau) = state(model, q0.clone());
        let mut out = LoopDerivatives::new(model);
        group.bench_function(BenchmarkId::new("derivatives", name), |b| {
            b.iter(|| {
                forward_dynamics_derivatives(
                    model,
                    &mut ld,
                    &mut out,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&tau),
                )
                .expect("derivatives");
                out.dydd_dy()[(0, 0)]
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, bench_derivatives);
criterion_main!(benches);

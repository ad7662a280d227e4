//! The balance plant gains need rows 0 and 1 of the augmented inertia matrix only: compare the
//! O(n) row extraction from composite inertias (`crba_rows`) with a full CRBA (O(n^2) for a
//! chain), and time a whole plant-gains update and a controller step; then one step of the
//! paper's controller against one of the LQR baseline.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use planar::balance::lqr::LqrWeights;
use planar::balance::{BalanceSystem, Controller, Reference, Settings, Workspace, plant_gains};
use planar::multibody::{Data, crba, crba_rows, models};
use std::hint::black_box;

fn chain(n: usize) -> planar::multibody::Model {
    let lengths: Vec<f64> = (0..n).map(|k| 0.1 + 0.01 * k as f64).collect();
    let masses: Vec<f64> = (0..n).map(|k| 1.0 / (1.0 + k as f64)).collect();
    models::upright_chain(&lengths, &masses).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("balance_rows");
    for n in [3usize, 10, 30, 100] {
        let model = chain(n);
        let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
        let aug = sys.augmented_model().clone();
        let mut data = Data::new(&aug);
        let q: Vec<f64> = (0..=n).map(|k| if k == 0 { 0.0 } else { 0.01 * k as f64 }).collect();
        let mut rows = DMatrix::zeros(2, n + 1);
        group.bench_with_input(BenchmarkId::new("crba_rows_0_1", n), &n, |b, _| {
            b.iter(|| {
                crba_rows(&aug, &mut data, black_box(&q), &[0, 1], &mut rows).unwrap();
            })
        });
        group.bench_with_input(BenchmarkId::new("full_crba", n), &n, |b, _| {
            b.iter(|| {
                crba(&aug, &mut data, black_box(&q)).unwrap();
            })
        });
        let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
        let mut ws = Workspace::new(&sys);
        let qu = &q[1..];
        let qd = vec![0.05; n];
        group.bench_with_input(BenchmarkId::new("plant_gains_update", n), &n, |b, _| {
            b.iter(|| {
                plant_gains(&sys, &mut ws, black_box(qu), &qd).unwrap();
            })
        });
        let mut ctrl =
            Controller::new(BalanceSystem::with_identity(&model, "q1").unwrap(), Settings::default())
                .unwrap();
        let r = Reference::zero(n - 1);
        group.bench_with_input(BenchmarkId::new("controller_step", n), &n, |b, _| {
            b.iter(|| {
                ctrl.step(0.0, black_box(qu), &qd, &r).unwrap();
            })
        });
    }
    group.finish();
    // one step of each controller on the triple pendulum at the balanced start of section 5
    let mut group = c.benchmark_group("controller_kinds");
    let model = models::triple_pendulum();
    let support = model.joint_names_in_order()[0].clone();
    let sys = BalanceSystem::with_identity(&model, &support).unwrap();
    let (q, qd) = ([0.0; 3], [0.0; 3]);
    let r = Reference::hold(&[0.1, 0.0]);
    let mut paper = Controller::new(sys.clone(), Settings::default()).unwrap();
    group.bench_function("featherstone_step", |b| {
        b.iter(|| {
            paper.step(0.0, black_box(&q), &qd, &r).unwrap();
        })
    });
    let mut lqr = Controller::with_lqr(sys, Settings::default(), &LqrWeights::default(), &q).unwrap();
    group.bench_function("lqr_step", |b| {
        b.iter(|| {
            lqr.step(0.0, black_box(&q), &qd, &r).unwrap();
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

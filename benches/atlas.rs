//! Balance-ability atlas throughput: balanced samples per second (support angle, plant gains,
//! flags) for the triple pendulum and a 12-link chain on one thread, and the same atlas on one
//! and two of rayon's threads.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use planar::balance::BalanceSystem;
use planar::balance::atlas::{Atlas, AtlasWorkspace, Axis, Design, Sampling};
use planar::multibody::{Model, models};
use std::hint::black_box;

/// An atlas of `model` over Halton poses of every actuated joint in [-1, 1].
fn atlas(model: &Model, count: usize) -> Atlas {
    let sys = BalanceSystem::with_identity(model, "q1").unwrap();
    let names = model.joint_names_in_order();
    let axes = (1..model.nv())
        .map(|i| Axis { joint: names[i].clone(), index: i, lo: -1.0, hi: 1.0, count: 1 })
        .collect();
    let sampling = Sampling::Halton { axes, count, seed: 0 };
    Atlas::new(vec![Design::new("bench", sys)], sampling, vec![0.0; model.nv()], 0.01).unwrap()
}

fn chain12() -> Model {
    let lengths: Vec<f64> = (0..12).map(|k| 0.1 + 0.01 * k as f64).collect();
    let masses: Vec<f64> = (0..12).map(|k| 1.0 / (1.0 + k as f64)).collect();
    models::upright_chain(&lengths, &masses).unwrap()
}

fn bench(c: &mut Criterion) {
    const SAMPLES: usize = 4096;
    let mut group = c.benchmark_group("atlas_samples");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    for (name, model) in [("triple_pendulum", models::triple_pendulum()), ("chain12", chain12())] {
        let a = atlas(&model, SAMPLES);
        let mut ws = AtlasWorkspace::new(&a);
        let mut row = vec![0.0; a.layout().width()];
        group.bench_function(BenchmarkId::new("one_thread", name), |b| {
            b.iter(|| {
                for i in 0..SAMPLES {
                    a.evaluate(&mut ws, black_box(i), &mut row);
                }
                black_box(&row);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("atlas_threads");
    const MANY: usize = 1 << 16;
    group.throughput(Throughput::Elements(MANY as u64));
    group.sample_size(10);
    let a = atlas(&models::triple_pendulum(), MANY);
    let mut out = vec![0.0; MANY * a.layout().width()];
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        group.bench_function(BenchmarkId::new("triple_pendulum", threads), |b| {
            b.iter(|| pool.install(|| a.evaluate_range(0..MANY, &mut out, &|_| {})))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

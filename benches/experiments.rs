//! Criterion benchmarks of the balance experiments: the whole control step (plant gains,
//! gains, feed-forward, eq. 26, the y3 PD law, eqs. 42-43 torques) for the paper's triple
//! pendulum and upright point-mass chains of 6, 12 and 24 links, and the whole section-5
//! scenario (18 s at 1 kHz, RK4, no file writes) with the controller at every RK4 stage, with
//! the controller at 1 kHz under zero-order hold (keeping the whole trace, and keeping only the
//! summary as an experiment sweep does), and with the y2o comparison run.
//!
//! Run: `cargo bench --bench experiments` (add `-- scenario` to filter).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use planar::balance::experiment::{Experiment, ExperimentSpec, TraceStore};
use planar::balance::{BalanceSystem, Controller, Mapping, Reference, Settings, Y1Dot};
use planar::multibody::{Model, models};
use std::hint::black_box;
use std::time::Duration;

/// An upright chain of `n` links, lengths and masses decreasing towards the tip.
fn chain(n: usize) -> Model {
    let lengths: Vec<f64> = (0..n).map(|k| 0.3 - 0.15 * k as f64 / n as f64).collect();
    let masses: Vec<f64> = (0..n).map(|k| 1.0 - 0.5 * k as f64 / n as f64).collect();
    models::upright_chain(&lengths, &masses).expect("valid chain")
}

fn control_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("control_step");
    let mut robots: Vec<(String, Model)> = vec![("triple_pendulum".into(), models::triple_pendulum())];
    for n in [6, 12, 24] {
        robots.push((format!("chain{n}"), chain(n)));
    }
    for (name, model) in robots {
        let n = model.nv();
        let na = n - 1;
        let support = model.joint_names_in_order()[0].clone();
        let system = BalanceSystem::new(&model, &support, Mapping::identity(na).unwrap()).unwrap();
        let mut ctrl = Controller::new(system, Settings::default()).unwrap();
        // a bent, moving state and a moving command
        let q: Vec<f64> = (0..n).map(|k| if k == 0 { -0.1 } else { 0.3 / (k as f64) }).collect();
        let qd: Vec<f64> = (0..n).map(|k| 0.2 * ((k % 3) as f64 - 1.0)).collect();
        let mut r = Reference::zero(na);
        r.y2 = [0.4, 0.5, -0.2, 1.0];
        for (k, y) in r.y3.iter_mut().enumerate() {
            *y = [0.1 * k as f64, 0.2, 0.0];
        }
        g.bench_with_input(BenchmarkId::from_parameter(&name), &(), |b, _| {
            b.iter(|| {
                let out = ctrl.step(0.0, black_box(&q), black_box(&qd), &r).unwrap();
                black_box(out.tau[1]);
            })
        });
    }
    g.finish();
}

fn scenario(c: &mut Criterion) {
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    let mut spec = ExperimentSpec::paper_section5();
    spec.settings.y1_dot = Y1Dot::Neglect;
    spec.compare_without_feedforward = false;
    g.bench_function("section5_18s_1kHz_rk4", |b| {
        b.iter(|| {
            let mut e = Experiment::new(spec.clone()).unwrap();
            e.run();
            black_box(e.state().0[1])
        })
    });
    let mut zoh = spec.clone();
    zoh.control = planar::balance::experiment::ControlMode::ZeroOrderHold { rate: 1000.0 };
    g.bench_function("section5_18s_rk4_control_1kHz_zoh", |b| {
        b.iter(|| {
            let mut e = Experiment::new(zoh.clone()).unwrap();
            e.run();
            black_box(e.state().0[1])
        })
    });
    // what `planar atlas` runs per sweep point: the summary only, no trace kept in memory
    g.bench_function("section5_18s_rk4_control_1kHz_zoh_summary_only", |b| {
        b.iter(|| {
            let mut e = Experiment::with_store(zoh.clone(), TraceStore::None).unwrap();
            e.run();
            black_box(e.state().0[1])
        })
    });
    let mut pair = spec.clone();
    pair.compare_without_feedforward = true;
    g.bench_function("section5_with_y2o_comparison", |b| {
        b.iter(|| {
            let mut e = Experiment::new(pair.clone()).unwrap();
            e.run();
            black_box(e.finish().summary.tc_min)
        })
    });
    g.finish();
}

criterion_group!(benches, control_step, scenario);
criterion_main!(benches);

//! The fom-sim benchmark: the default model for 500 s at dt = 0.01 s under the
//! synthetic operational load history ([`fom_sim::loads::operational_loads`], seed 1),
//! single-threaded, plus the scaling of the cost with element count and duration.
//!
//! `cargo bench -p fom-sim --bench simulate` measures; `cargo bench -p fom-sim --bench
//! simulate -- --test` runs every case once (CI). The README quotes the medians from
//! `$CARGO_TARGET_DIR/criterion/<group>/<case>/new/estimates.json`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fom_sim::loads::operational_loads;
use fom_sim::{simulate, Model};

fn default_500s(c: &mut Criterion) {
    let model = Model::default();
    let loads = operational_loads(500.0, 0.01, 1);
    let mut g = c.benchmark_group("default");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("500s_dt0.01", |b| {
        b.iter(|| simulate(black_box(&model), black_box(&loads)).expect("converges"))
    });
    g.finish();
}

fn scaling_elements(c: &mut Criterion) {
    // 20 s of the same history; more elements resolve the same pile more finely, so the
    // soil load per node falls with the element length and the physics stays the same.
    let loads = operational_loads(20.0, 0.01, 1);
    let mut g = c.benchmark_group("elements_20s");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for elements in [30usize, 300, 3000] {
        let mut model = Model::default();
        model.pile.elements = elements;
        g.bench_with_input(BenchmarkId::from_parameter(elements), &model, |b, m| {
            b.iter(|| simulate(black_box(m), black_box(&loads)).expect("converges"))
        });
    }
    g.finish();
}

fn scaling_duration(c: &mut Criterion) {
    let model = Model::default();
    let mut g = c.benchmark_group("duration");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for seconds in [50.0f64, 100.0, 200.0, 400.0] {
        let loads = operational_loads(seconds, 0.01, 1);
        g.bench_with_input(
            BenchmarkId::from_parameter(seconds as u64),
            &loads,
            |b, l| b.iter(|| simulate(black_box(&model), black_box(l)).expect("converges")),
        );
    }
    g.finish();
}

criterion_group!(benches, default_500s, scaling_elements, scaling_duration);
criterion_main!(benches);

//! Host time per ROM step for the study architecture, every precision.
//!
//! `cargo bench -p rom-infer --features std --bench step -- --measurement-time 3`
use criterion::{criterion_group, criterion_main, Criterion};
use rom_infer::{encode, random_forcing, Dims, ModelSpec, Precision, StudyModel};
use std::hint::black_box;

fn bench_step(c: &mut Criterion) {
    let spec = ModelSpec::random(2026, Dims::STUDY);
    let forcing = random_forcing(7, &spec, 1000);
    for (precision, name) in [
        (Precision::F32, "step_f32"),
        (Precision::Int8, "step_int8"),
        (Precision::Fixed16, "step_fixed16"),
        (Precision::Fixed8, "step_fixed8"),
    ] {
        let file = encode(&spec, precision).expect("random specs are valid");
        let model = StudyModel::from_bytes(&file).expect("encode output loads");
        let mut state = model.new_state();
        let mut inputs = forcing.chunks_exact(4).cycle();
        c.bench_function(name, |b| {
            b.iter(|| {
                let fk = inputs.next().expect("cycle never ends");
                let fk: &[f32; 4] = fk.try_into().expect("chunks of 4");
                black_box(model.step(&mut state, black_box(fk))[0])
            })
        });
    }
    let file = encode(&spec, Precision::Int8).expect("random specs are valid");
    c.bench_function("from_bytes_int8", |b| {
        b.iter(|| StudyModel::from_bytes(black_box(&file)).is_ok())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500));
    targets = bench_step
}
criterion_main!(benches);

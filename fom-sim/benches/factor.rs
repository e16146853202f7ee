//! One factorisation + solve of the default model's effective stiffness (124 unknowns,
//! half-bandwidth 3): fom-sim's banded LDLᵀ against faer's sparse Cholesky with the symbolic
//! analysis done once and reused, as a time step would use it.
//!
//! `cargo bench -p fom-sim --bench factor`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Side};
use fom_sim::assembly::System;
use fom_sim::band::{Band, Ldlt};
use fom_sim::Model;

fn effective_stiffness() -> Band {
    let s = System::new(&Model::default()).expect("default model");
    let mut k = s.initial_stiffness();
    // K̂ = K + 4/dt² M for dt = 0.01 (average acceleration).
    k.add_scaled(4.0 / (0.01 * 0.01), &s.mass);
    k
}

fn factor(c: &mut Criterion) {
    let a = effective_stiffness();
    let n = a.n();
    let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
    let mut g = c.benchmark_group("factor_solve_124");

    let mut ldlt = Ldlt::new(n, a.bandwidth());
    let mut x = rhs.clone();
    g.bench_function("band_ldlt", |b| {
        b.iter(|| {
            ldlt.factor(black_box(&a)).expect("SPD");
            x.copy_from_slice(&rhs);
            ldlt.solve_in_place(&mut x);
            black_box(&x);
        })
    });

    let mut triplets = Vec::new();
    for i in 0..n {
        for j in i.saturating_sub(a.bandwidth())..=i {
            let v = a.get(i, j);
            if v != 0.0 {
                triplets.push(Triplet::new(i, j, v));
                if i != j {
                    triplets.push(Triplet::new(j, i, v));
                }
            }
        }
    }
    let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets).expect("matrix");
    let symbolic = SymbolicLlt::try_new(m.symbolic(), Side::Lower).expect("symbolic");
    let mut col = Mat::<f64>::zeros(n, 1);
    g.bench_function("faer_sparse_llt", |b| {
        b.iter(|| {
            let llt =
                Llt::try_new_with_symbolic(symbolic.clone(), black_box(m.as_ref()), Side::Lower)
                    .expect("SPD");
            for i in 0..n {
                col[(i, 0)] = rhs[i];
            }
            llt.solve_in_place_with_conj(Conj::No, col.as_mut());
            black_box(&col);
        })
    });
    g.finish();
}

criterion_group!(benches, factor);
criterion_main!(benches);

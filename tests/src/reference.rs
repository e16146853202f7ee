//! A plain f64 implementation of docs/rom-math.md's step, play operators (with or without the
//! play mix of FORMAT.md's field 26e), latent skip and inertia correction (field 26f) included, written from the document with index loops and sharing nothing with rom-infer
//! but the [`ModelSpec`] it reads: the reference of the latent-skip equivalence tests.
//!
//! rom-train's `Rom::predict` is the reference of the other equivalence tests; this one
//! exists because the host model of this tree does not yet add the skip in its free run
//! (`LatentLstm::skip` is carried but not predicted with). [`crate::host::rom_from_spec`]
//! maps the skip too, so the same tests can use `Rom::predict` once it does.

use rom_infer::ModelSpec;

use crate::host::Run;

/// Free run from rest of `spec` over `forcing` (`[step][channel]`, physical units).
#[allow(clippy::needless_range_loop)] // index loops read like the formulas
pub fn run_reference(spec: &ModelSpec, forcing: &[f32]) -> Run {
    let d = spec.dims;
    let [nf, nl, nh, nd, no] =
        [d.forcing, d.latent, d.hidden, d.dec_hidden, d.output].map(|v| v as usize);
    let g = |v: &[f32], i: usize| f64::from(v[i]);
    let np = spec.play_count();
    let ni = spec.lstm_inputs();
    let (mut h, mut c) = (vec![0.0f64; nh], vec![0.0f64; nh]);
    let mut z_prev: Vec<f64> = (0..nl)
        .map(|j| (g(&spec.z_init, j) - g(&spec.latent_offset, j)) / g(&spec.latent_scale, j))
        .collect();
    // Operator o = ch · np + j reads s_ch, or with a mix u_o = Σ_q mix[o][q] · s_q; it starts at
    // its input's value at rest.
    let input = |o: usize, s: &[f64]| -> f64 {
        match spec.play.as_ref().and_then(|p| p.mix.as_ref()) {
            None => s[o / np],
            Some(m) => (0..nf).map(|q| g(m, o * nf + q) * s[q]).sum(),
        }
    };
    let mut y: Vec<f64> = match &spec.play {
        Some(p) => {
            let rest: Vec<f64> = (0..nf).map(|q| g(&p.rest, q)).collect();
            (0..nf * np).map(|o| input(o, &rest)).collect()
        }
        None => Vec::new(),
    };
    let steps = forcing.len() / nf;
    let mut run = Run {
        outputs: no,
        latent: nl,
        x: Vec::with_capacity(steps * no),
        z: Vec::with_capacity(steps * nl),
        outside: None,
    };
    let sig = |x: f64| 1.0 / (1.0 + (-x).exp());
    // The scaled forcing of the two steps before (the inertia correction's history; from rest
    // both equal the first step's).
    let mut past: Option<[Vec<f64>; 2]> = None;
    for k in 0..steps {
        // 1. v = [s ; y ; ẑ_prev], the play update first.
        let s: Vec<f64> = (0..nf)
            .map(|j| {
                (f64::from(forcing[k * nf + j]) - g(&spec.forcing_offset, j))
                    / g(&spec.forcing_scale, j)
            })
            .collect();
        if let Some(p) = &spec.play {
            for o in 0..nf * np {
                let (r, u) = (g(&p.thresholds, o), input(o, &s));
                y[o] = (u - r).max((u + r).min(y[o]));
            }
        }
        let mut v = s.clone();
        v.extend_from_slice(&y);
        let vf = v.clone();
        v.extend_from_slice(&z_prev);
        // 2.–3. Gates and cell.
        let mut a = vec![0.0; 4 * nh];
        for r in 0..4 * nh {
            let mut acc = g(&spec.b, r);
            for q in 0..ni {
                acc += g(&spec.w_ih, r * ni + q) * v[q];
            }
            for q in 0..nh {
                acc += g(&spec.w_hh, r * nh + q) * h[q];
            }
            a[r] = acc;
        }
        for j in 0..nh {
            c[j] = sig(a[nh + j]) * c[j] + sig(a[j]) * a[2 * nh + j].tanh();
            h[j] = sig(a[3 * nh + j]) * c[j].tanh();
        }
        // 4.–5. Head plus the latent skip on v_f = [s ; y], clamp, feed back.
        let mut z = vec![0.0; nl];
        for l in 0..nl {
            let mut zh = g(&spec.b_head, l);
            for q in 0..nh {
                zh += g(&spec.w_head, l * nh + q) * h[q];
            }
            if let Some(sk) = &spec.skip {
                for (t, f) in sk.factors.iter().enumerate() {
                    let m: f64 = f.iter().map(|&q| vf[q]).product();
                    zh += g(&sk.w, l * sk.terms() + t) * m;
                }
            }
            let (off, sc) = (g(&spec.latent_offset, l), g(&spec.latent_scale, l));
            z[l] = (zh * sc + off).clamp(-1.0, 1.0);
            z_prev[l] = (z[l] - off) / sc;
        }
        // 6.–7. Decoder and output scaling.
        let dh: Vec<f64> = (0..nd)
            .map(|r| {
                let mut acc = g(&spec.b_dec1, r);
                for q in 0..nl {
                    acc += g(&spec.w_dec1, r * nl + q) * z[q];
                }
                acc.tanh()
            })
            .collect();
        // 8. The inertia correction w · (s_k − 2 s_{k−1} + s_{k−2}).
        let [s1, s2] = past.take().unwrap_or_else(|| [s.clone(), s.clone()]);
        let d: Vec<f64> = (0..nf).map(|j| s[j] - 2.0 * s1[j] + s2[j]).collect();
        for r in 0..no {
            let mut acc = g(&spec.b_dec2, r);
            for q in 0..nd {
                acc += g(&spec.w_dec2, r * nd + q) * dh[q];
            }
            let mut x = acc * g(&spec.output_scale, r) + g(&spec.output_offset, r);
            if let Some(i) = &spec.inertia {
                x += (0..nf).map(|j| g(&i.w, r * nf + j) * d[j]).sum::<f64>();
            }
            run.x.push(x);
        }
        past = Some([s, s1]);
        run.z.extend_from_slice(&z);
    }
    run
}

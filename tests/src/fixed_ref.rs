//! A second implementation of rom-infer's fixed-point step, written from FORMAT.md ("Fixed
//! point") and sharing no code with the engine: plain index loops, every sum in i64 and checked
//! against the i32 range the engine's accumulators have, the tanh table recomputed from f64
//! tanh. Equal bits from the two prove the engine computes the documented integer arithmetic,
//! and that none of its accumulators ever wrapped.

use rom_infer::{FixedSkip, FixedSpec, Precision};

/// `floor(v / 2^s + 1/2)` (FORMAT.md's `>>ᵣ`), in i64.
fn shr_round(v: i64, s: i64) -> i64 {
    if s == 0 {
        v
    } else {
        (v + (1 << (s - 1))).div_euclid(1 << s)
    }
}

/// f32 → integer as FORMAT.md says: round half away from zero in f32, saturate to i16.
fn quantise_f32(t: f32) -> i64 {
    let r = if t >= 0.0 { t + 0.5 } else { t - 0.5 };
    i64::from(r as i32).clamp(-32768, 32767)
}

/// A mixed operator's input from FORMAT.md: `clamp((Σ_k m[k] · x[k]) >>ᵣ 15, i16)`, the sum in
/// i64 and checked against the i32 range the engine sums in.
fn mixed(m: &[i32], x: &[i64]) -> i64 {
    let acc: i64 = m.iter().zip(x).map(|(&w, &v)| i64::from(w) * v).sum();
    assert!(
        acc.abs() <= i64::from(i32::MAX),
        "mix sum {acc} outside i32"
    );
    shr_round(acc, 15).clamp(-32768, 32767)
}

/// The integer engine's state and weights.
pub struct FixedReference {
    m: FixedSpec,
    table: Vec<i64>,
    h: Vec<i64>,
    c: Vec<i64>,
    z: Vec<i64>,
    /// Play outputs `[forcing][play]`, Q15 of `s / R`.
    y: Vec<i64>,
    /// Largest |accumulator| seen, over every row and step (must stay ≤ 2³¹ − 1).
    pub max_acc: i64,
    /// The latent skip's integers (FORMAT.md, "Latent skip (version 4)"), if any.
    skip: Option<FixedSkip>,
}

impl FixedReference {
    /// At rest: `h = c = 0`, `z` = `z_init` in Q15.
    ///
    /// # Panics
    /// If `m` is not a fixed-point spec.
    pub fn new(m: &FixedSpec) -> Self {
        assert!(matches!(
            m.precision,
            Precision::Fixed16 | Precision::Fixed8
        ));
        let table = (0..=512)
            .map(|i| {
                ((f64::from(i) / 64.0).tanh() * 32768.0)
                    .round()
                    .min(32767.0) as i64
            })
            .collect();
        let h = m.dims.hidden as usize;
        let f = m.dims.forcing as usize;
        let rest: Vec<i64> = m.play_rest.iter().map(|&r| i64::from(r)).collect();
        // At rest each operator holds its input's value at rest: the channel's rest input, or
        // with a mix its combination of them (FORMAT.md, "Play mix (version 5)").
        let y = if m.play_mix.is_empty() {
            rest.iter()
                .flat_map(|&r| std::iter::repeat_n(r, m.play))
                .collect()
        } else {
            m.play_mix.chunks(f).map(|row| mixed(row, &rest)).collect()
        };
        FixedReference {
            z: m.z_init
                .iter()
                .map(|&v| quantise_f32(v * 32768.0))
                .collect(),
            y,
            m: m.clone(),
            table,
            h: vec![0; h],
            c: vec![0; h],
            max_acc: 0,
            skip: None,
        }
    }

    /// tanh of `x / 2^frac` (frac 16 or 17) in Q15.
    fn tanh(&self, x: i64, frac: i64) -> i64 {
        let a = x.abs();
        let shift = frac - 6;
        let i = (a >> shift) as usize;
        let y = if i < 512 {
            let fr = a & ((1 << shift) - 1);
            let (t0, t1) = (self.table[i], self.table[i + 1]);
            t0 + (((t1 - t0) * fr + (1 << (shift - 1))) >> shift)
        } else {
            32767
        };
        if x < 0 {
            -y
        } else {
            y
        }
    }

    fn sigmoid(&self, x: i64) -> i64 {
        (32768 + self.tanh(x, 17)) >> 1
    }

    /// Records an accumulator and checks it against the i32 range.
    /// The same reference with the file's latent skip (`rom_infer::decode_fixed_skip`).
    pub fn with_skip(mut self, skip: Option<FixedSkip>) -> Self {
        self.skip = skip;
        self
    }

    fn acc(&mut self, v: i64) -> i64 {
        self.max_acc = self.max_acc.max(v.abs());
        assert!(
            v.abs() <= i64::from(i32::MAX),
            "accumulator {v} outside i32"
        );
        v
    }

    /// One step; returns the outputs (m) and the latent (Q15 as f32).
    #[allow(clippy::needless_range_loop)] // index loops read like FORMAT.md's formulas
    pub fn step(&mut self, forcing: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let [nf, nl, nh, nd, no] = [
            self.m.dims.forcing,
            self.m.dims.latent,
            self.m.dims.hidden,
            self.m.dims.dec_hidden,
            self.m.dims.output,
        ]
        .map(|v| v as usize);
        let m = self.m.clone();
        let np = m.play;
        let ni = nf * (1 + np) + nl;
        let mut v = Vec::with_capacity(ni);
        for j in 0..nf {
            v.push(quantise_f32(
                (forcing[j] - m.forcing_offset[j]) * m.forcing_gain[j],
            ));
        }
        // Play operators on s_q (FORMAT.md, "Play operators and envelope"), or with a mix on
        // each operator's combination u_q of s_q ("Play mix (version 5)").
        for c in 0..nf {
            for j in 0..np {
                let o = c * np + j;
                let u = if m.play_mix.is_empty() {
                    v[c]
                } else {
                    mixed(&m.play_mix[o * nf..(o + 1) * nf], &v[..nf])
                };
                let r = i64::from(m.play_thresholds[o]);
                let y = &mut self.y[o];
                *y = (*y).max(u - r).min(u + r);
                assert!((-32768..=32767).contains(y), "play output {y} outside i16");
            }
        }
        v.extend_from_slice(&self.y);
        // Skip terms on [s_q ; y_q] in Q24: from 2²⁴, `>>ᵣ 15` after each product.
        let terms: Vec<i64> = self.skip.as_ref().map_or(Vec::new(), |sk| {
            sk.factors
                .iter()
                .map(|f| f.iter().fold(1i64 << 24, |m, &q| shr_round(m * v[q], 15)))
                .collect()
        });
        v.extend_from_slice(&self.z);
        let mut a = vec![0i64; 4 * nh];
        for r in 0..4 * nh {
            let mut s = i64::from(m.b[r]);
            for k in 0..ni {
                s += i64::from(m.w_ih[r * ni + k]) * v[k];
            }
            // With exponents of its own, w_hh's sum is in the finer unit 2^(e_hh − 15): the
            // input part is brought to it exactly (times 2^(e_gate − e_hh)).
            let e = match m.e_hh.get(r) {
                Some(&eh) => {
                    let s_ih = self.acc(s);
                    s = s_ih * (1i64 << (i64::from(m.e_gate[r]) - i64::from(eh)));
                    eh
                }
                None => m.e_gate[r],
            };
            let mut s = self.acc(s);
            for k in 0..nh {
                s += i64::from(m.w_hh[r * nh + k]) * self.h[k];
            }
            let s = self.acc(s);
            a[r] = shr_round(s, -(i64::from(e) + 1));
        }
        let c_max = 256i64 << 15;
        for j in 0..nh {
            let i = self.sigmoid(a[j]);
            let f = self.sigmoid(a[nh + j]);
            let g = self.tanh(a[2 * nh + j], 16);
            let o = self.sigmoid(a[3 * nh + j]);
            // round(f·c / 2¹⁵) directly in i64 (the engine splits c to stay in i32).
            let fc = (f * self.c[j] + (1 << 14)) >> 15;
            let ig = (i * g + (1 << 14)) >> 15;
            self.c[j] = (fc + ig).clamp(-c_max, c_max);
            self.h[j] = (o * self.tanh(2 * self.c[j], 16) + (1 << 14)) >> 15;
        }
        for l in 0..nl {
            let mut s = i64::from(m.b_head[l]);
            for k in 0..nh {
                s += i64::from(m.w_head[l * nh + k]) * self.h[k];
            }
            let s = self.acc(s);
            let mut zq = shr_round(s, -i64::from(m.e_head[l]));
            if let Some(sk) = &self.skip {
                // The skip's own i64 sum, to Q15 with its row exponent, added before the clamp.
                let mut acc = 0i64;
                for (t, mt) in terms.iter().enumerate() {
                    acc += i64::from(sk.w[l * terms.len() + t]) * mt;
                }
                // Weight unit 2^e times Q24 terms, to Q15: `>>ᵣ (24 − 15 − e)`.
                let q15 = shr_round(acc, 9 - i64::from(sk.e[l]));
                zq = (zq + q15).clamp(i64::from(i32::MIN), i64::from(i32::MAX));
            }
            self.z[l] = zq.clamp(-32768, 32767);
        }
        let mut d = vec![0i64; nd];
        for r in 0..nd {
            let mut s = i64::from(m.b_dec1[r]);
            for k in 0..nl {
                s += i64::from(m.w_dec1[r * nl + k]) * self.z[k];
            }
            let s = self.acc(s);
            d[r] = self.tanh(shr_round(s, -(i64::from(m.e_dec1[r]) + 1)), 16);
        }
        let mut x = Vec::with_capacity(no);
        for r in 0..no {
            let mut s = i64::from(m.b_dec2[r]);
            for k in 0..nd {
                s += i64::from(m.w_dec2[r * nd + k]) * d[k];
            }
            let s = self.acc(s);
            x.push((s as i32) as f32 * m.output_gain[r] + m.output_offset[r]);
        }
        let z = self.z.iter().map(|&q| q as f32 / 32768.0).collect();
        (x, z)
    }
}

//! The autoregressive LSTM on the latent space: architecture, the forward and backward pass
//! over one truncated-BPTT window, and the free run (its training loop is
//! `train::latent_lstm`).
//!
//! Input at step k is `[s_k ; ẑ_{k−1}]`: the scaled loads and the normalised latent of the
//! previous step (docs/rom-math.md). In a training window the fed latent is, per step and
//! sample, either the encoded *true* latent (teacher forcing, optionally with Gaussian noise)
//! or the model's own clamped prediction (scheduled sampling / multi-step rollout), with the
//! gradient flowing back through the fed-back prediction. Evaluation always runs free.
//!
//! With a latent skip ([`LatentSkip`]) the head's output is `w_head·h + b_head + w_skip·m(v_f)`,
//! the skip's terms of this step's forcing input added before the clamp, so the fed-back
//! latent includes it. The skip is fixed (fitted before training), and it depends on the
//! forcing alone, not on the fed-back latent, so it adds a constant to each step's prediction:
//! the backward pass is the one without a skip, evaluated at the predictions with it.
//!
//! A window is `batch` columns wide (parallel streams) and carries the LSTM state in from the
//! previous window (detached), as a stateful Keras LSTM does, so every product is
//! matrix–matrix.

use faer::Accum;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::scaling::Scaling;
use crate::model::dense::{Activation, Dense};
use crate::model::lstm_cell::{matvec_add, Lstm};
use crate::model::params::params;
use crate::model::skip::LatentSkip;
use crate::tensor::{add_bias, add_row_sums, gemm, view};

/// LSTM cell + linear head, working on scaled loads and normalised latents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatentLstm {
    /// The cell; input `[scaled loads ; latent]`.
    pub cell: Lstm,
    /// Linear head `hidden → latent`.
    pub head: Dense,
    /// Latent normalisation, used to clamp the fed-back value to the bottleneck's [−1, 1].
    pub latent_scaling: Scaling,
    /// Static map of the forcing input added to the head's output (docs/rom-math.md, "Latent
    /// skip"); fitted before training and not trained. `None`: the study's head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip: Option<LatentSkip>,
}

params!(LatentLstm {
    cell.w_ih,
    cell.w_hh,
    cell.b,
    head.w,
    head.b,
});

/// The carried state of a batch between windows (all detached from the graph).
#[derive(Clone, Debug, PartialEq)]
pub struct Carry {
    /// Hidden state, `hidden × batch`.
    pub h: Vec<f64>,
    /// Cell state, `hidden × batch`.
    pub c: Vec<f64>,
    /// The model's last fed-back latent, `latent × batch` (used where step 0 feeds "own").
    pub z_prev: Vec<f64>,
}

/// One window of a batch; column `t·batch + b` is step `t` of sample `b`.
#[derive(Clone, Copy, Debug)]
pub struct Window<'a> {
    /// Scaled loads, `load channels × (steps·batch)`.
    pub loads: &'a [f64],
    /// Latent fed where `own` is false (true latent of the previous step, maybe noisy).
    pub teacher: &'a [f64],
    /// Target normalised latent of each step.
    pub target: &'a [f64],
    /// Per column: feed the model's own previous prediction.
    pub own: &'a [bool],
    /// Samples per step.
    pub batch: usize,
    /// The latent skip's output for each column (`latent × (steps·batch)`), when the caller
    /// has it already: the skip is fixed during training, so its terms need computing once
    /// per history, not once per epoch. `None`: computed here from `loads` (if the model
    /// has a skip).
    pub skip: Option<&'a [f64]>,
}

impl LatentLstm {
    /// Random initialisation for `load_channels` load channels.
    pub fn new(
        load_channels: usize,
        latent_scaling: Scaling,
        hidden: usize,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let latent = latent_scaling.len();
        Self {
            cell: Lstm::new(load_channels + latent, hidden, rng),
            head: Dense::new(hidden, latent, Activation::Linear, rng),
            latent_scaling,
            skip: None,
        }
    }

    /// Latent size.
    pub fn latent(&self) -> usize {
        self.head.n_out()
    }

    /// Load channels of the input.
    pub fn load_channels(&self) -> usize {
        self.cell.inputs() - self.latent()
    }

    /// Cells.
    pub fn hidden(&self) -> usize {
        self.cell.hidden()
    }

    /// Zero state for `batch` samples, fed latent `z_prev` (`latent × batch`).
    pub fn carry(&self, batch: usize, z_prev: Vec<f64>) -> Carry {
        Carry {
            h: vec![0.0; self.hidden() * batch],
            c: vec![0.0; self.hidden() * batch],
            z_prev,
        }
    }

    /// The fed-back value of a prediction, docs/rom-math.md step 5:
    /// `(clamp(ẑ·scale + offset, −1, 1) − offset) / scale`, and its derivative (0 or 1).
    fn feedback(&self, l: usize, zhat: f64) -> (f64, f64) {
        let (o, s) = (self.latent_scaling.offset[l], self.latent_scaling.scale[l]);
        let z = zhat * s + o;
        if z > 1.0 {
            ((1.0 - o) / s, 0.0)
        } else if z < -1.0 {
            ((-1.0 - o) / s, 0.0)
        } else {
            ((z - o) / s, 1.0)
        }
    }

    /// Forward (and, with `grad`, backward) over one window; returns the mean squared error
    /// of the predicted normalised latents against `w.target` and advances `carry`.
    ///
    /// Gradients are *added* to `grad` (a gradient buffer shaped like this model,
    /// [`Params::zeros_like`](crate::model::params::Params::zeros_like)); they are those of
    /// the returned loss w.r.t. the parameters, through the whole window (truncated BPTT: not
    /// through `carry`).
    ///
    /// # Panics
    /// If the window's buffers and the carry do not agree in shape.
    pub fn window(&self, grad: Option<&mut LatentLstm>, w: &Window<'_>, carry: &mut Carry) -> f64 {
        let (nf, nl, nh, b) = (self.load_channels(), self.latent(), self.hidden(), w.batch);
        let ni = nf + nl;
        let tb = w.own.len();
        let steps = tb / b;
        assert_eq!(w.loads.len(), nf * tb, "loads shape");
        assert_eq!(w.teacher.len(), nl * tb, "teacher shape");
        assert_eq!(w.target.len(), nl * tb, "target shape");
        assert_eq!(carry.h.len(), nh * b, "carry shape");
        let mut v = vec![0.0; ni * tb];
        let mut hs = vec![0.0; nh * (tb + b)];
        let mut cs = vec![0.0; nh * (tb + b)];
        hs[..nh * b].copy_from_slice(&carry.h);
        cs[..nh * b].copy_from_slice(&carry.c);
        let mut gates = vec![0.0; 4 * nh * tb];
        let mut tanh_c = vec![0.0; nh * tb];
        let mut zhat = vec![0.0; nl * tb];
        let own_skip;
        let skip_z = match (w.skip, &self.skip) {
            (Some(z), _) => {
                assert_eq!(z.len(), nl * tb, "skip shape");
                Some(z)
            }
            (None, Some(s)) => {
                own_skip = s.latent_all(w.loads);
                Some(&own_skip[..])
            }
            (None, None) => None,
        };
        for t in 0..steps {
            let cols = t * b..(t + 1) * b;
            for j in cols.clone() {
                let vj = &mut v[j * ni..(j + 1) * ni];
                vj[..nf].copy_from_slice(&w.loads[j * nf..(j + 1) * nf]);
                if !w.own[j] {
                    vj[nf..].copy_from_slice(&w.teacher[j * nl..(j + 1) * nl]);
                } else if t == 0 {
                    vj[nf..].copy_from_slice(&carry.z_prev[j * nl..(j + 1) * nl]);
                } else {
                    for l in 0..nl {
                        vj[nf + l] = self.feedback(l, zhat[(j - b) * nl + l]).0;
                    }
                }
            }
            let (h_prev, h_new) = hs.split_at_mut((t + 1) * nh * b);
            let (c_prev, c_new) = cs.split_at_mut((t + 1) * nh * b);
            self.cell.forward_raw(
                &mut gates[4 * nh * t * b..4 * nh * (t + 1) * b],
                &mut c_new[..nh * b],
                &mut tanh_c[nh * t * b..nh * (t + 1) * b],
                &mut h_new[..nh * b],
                &v[ni * t * b..ni * (t + 1) * b],
                &h_prev[nh * t * b..],
                &c_prev[nh * t * b..],
            );
            let zt = &mut zhat[nl * t * b..nl * (t + 1) * b];
            gemm(
                faer::MatMut::from_column_major_slice_mut(zt, nl, b),
                Accum::Replace,
                self.head.w.mat(),
                view(&h_new[..nh * b], nh),
            );
            add_bias(zt, self.head.b.data());
            if let Some(sz) = skip_z {
                for (z, s) in zt.iter_mut().zip(&sz[nl * t * b..nl * (t + 1) * b]) {
                    *z += s;
                }
            }
        }
        let norm = 1.0 / (nl * tb) as f64;
        let loss: f64 = zhat
            .iter()
            .zip(w.target)
            .map(|(z, y)| (z - y) * (z - y))
            .sum::<f64>()
            * norm;
        carry.h.copy_from_slice(&hs[nh * tb..]);
        carry.c.copy_from_slice(&cs[nh * tb..]);
        for j in 0..b {
            for l in 0..nl {
                carry.z_prev[j * nl + l] = self.feedback(l, zhat[(tb - b + j) * nl + l]).0;
            }
        }
        let Some(grad) = grad else { return loss };

        let mut dz: Vec<f64> = zhat
            .iter()
            .zip(w.target)
            .map(|(z, y)| 2.0 * (z - y) * norm)
            .collect();
        let mut da = vec![0.0; 4 * nh * tb];
        let mut dh_next = vec![0.0; nh * b];
        let mut dc_next = vec![0.0; nh * b];
        let mut dh = vec![0.0; nh * b];
        let mut dc_prev = vec![0.0; nh * b];
        let mut dv = vec![0.0; ni * b];
        for t in (0..steps).rev() {
            dh.copy_from_slice(&dh_next);
            gemm(
                faer::MatMut::from_column_major_slice_mut(&mut dh, nh, b),
                Accum::Add,
                self.head.w.mat().transpose(),
                view(&dz[nl * t * b..nl * (t + 1) * b], nl),
            );
            let dat = &mut da[4 * nh * t * b..4 * nh * (t + 1) * b];
            self.cell.backward_raw(
                dat,
                &mut dc_prev,
                &gates[4 * nh * t * b..4 * nh * (t + 1) * b],
                &tanh_c[nh * t * b..nh * (t + 1) * b],
                &cs[nh * t * b..nh * (t + 1) * b],
                &dh,
                &dc_next,
            );
            std::mem::swap(&mut dc_next, &mut dc_prev);
            let dat = view(&da[4 * nh * t * b..4 * nh * (t + 1) * b], 4 * nh);
            gemm(
                faer::MatMut::from_column_major_slice_mut(&mut dh_next, nh, b),
                Accum::Replace,
                self.cell.w_hh.mat().transpose(),
                dat,
            );
            if t > 0 && w.own[t * b..(t + 1) * b].iter().any(|&o| o) {
                gemm(
                    faer::MatMut::from_column_major_slice_mut(&mut dv, ni, b),
                    Accum::Replace,
                    self.cell.w_ih.mat().transpose(),
                    dat,
                );
                for jb in 0..b {
                    let j = t * b + jb;
                    if !w.own[j] {
                        continue;
                    }
                    for l in 0..nl {
                        let prev = (j - b) * nl + l;
                        dz[prev] += dv[jb * ni + nf + l] * self.feedback(l, zhat[prev]).1;
                    }
                }
            }
        }
        gemm(
            grad.head.w.mat_mut(),
            Accum::Add,
            view(&dz, nl),
            view(&hs[nh * b..], nh).transpose(),
        );
        add_row_sums(grad.head.b.data_mut(), &dz);
        gemm(
            grad.cell.w_ih.mat_mut(),
            Accum::Add,
            view(&da, 4 * nh),
            view(&v, ni).transpose(),
        );
        gemm(
            grad.cell.w_hh.mat_mut(),
            Accum::Add,
            view(&da, 4 * nh),
            view(&hs[..nh * tb], nh).transpose(),
        );
        add_row_sums(grad.cell.b.data_mut(), &da);
        loss
    }

    /// Free run (simulation-error mode) of `batch` sequences from rest.
    ///
    /// `loads` are the scaled loads, `load channels × (steps·batch)` (column `k·batch + b`),
    /// `z0` the normalised rest latent (`latent`). Returns the clamped bottleneck latent `z_k` of every step,
    /// same layout: exactly what the decoder receives (docs/rom-math.md, steps 1–5).
    pub fn free_run(&self, loads: &[f64], batch: usize, z0: &[f64]) -> Vec<f64> {
        self.free_run_with(loads, batch, z0, None)
    }

    /// [`LatentLstm::free_run`] with the latent skip's output of every column given
    /// (`latent × (steps·batch)`, as [`Window::skip`]); `None` computes it from `loads`.
    ///
    /// # Panics
    /// If `skip` has another length.
    pub fn free_run_with(
        &self,
        loads: &[f64],
        batch: usize,
        z0: &[f64],
        skip: Option<&[f64]>,
    ) -> Vec<f64> {
        let (nf, nl, nh, b) = (self.load_channels(), self.latent(), self.hidden(), batch);
        let ni = nf + nl;
        let steps = loads.len() / (nf * b);
        let mut out = vec![0.0; nl * steps * b];
        let mut v = vec![0.0; ni * b];
        let (mut h, mut c) = (vec![0.0; nh * b], vec![0.0; nh * b]);
        let (mut h2, mut c2) = (vec![0.0; nh * b], vec![0.0; nh * b]);
        let mut gates = vec![0.0; 4 * nh * b];
        let mut tanh_c = vec![0.0; nh * b];
        let mut zprev: Vec<f64> = (0..b).flat_map(|_| z0.iter().copied()).collect();
        let mut zt = vec![0.0; nl * b];
        // The skip's latent, computed for a block of steps at a time: the terms of a whole
        // history at once would be `terms × steps` large.
        const BLOCK: usize = 1024;
        let mut skip_z = Vec::new();
        for k in 0..steps {
            for j in 0..b {
                let col = k * b + j;
                v[j * ni..j * ni + nf].copy_from_slice(&loads[col * nf..(col + 1) * nf]);
                v[j * ni + nf..(j + 1) * ni].copy_from_slice(&zprev[j * nl..(j + 1) * nl]);
            }
            self.cell
                .forward_raw(&mut gates, &mut c2, &mut tanh_c, &mut h2, &v, &h, &c);
            std::mem::swap(&mut h, &mut h2);
            std::mem::swap(&mut c, &mut c2);
            if b == 1 {
                zt.copy_from_slice(self.head.b.data());
                matvec_add(&mut zt, &self.head.w, &h);
            } else {
                gemm(
                    faer::MatMut::from_column_major_slice_mut(&mut zt, nl, b),
                    Accum::Replace,
                    self.head.w.mat(),
                    view(&h, nh),
                );
                add_bias(&mut zt, self.head.b.data());
            }
            if let Some(given) = skip {
                assert_eq!(given.len(), nl * steps * b, "skip shape");
                for (z, s) in zt.iter_mut().zip(&given[nl * k * b..nl * (k + 1) * b]) {
                    *z += s;
                }
            } else if let Some(skip) = &self.skip {
                if k % BLOCK == 0 {
                    let end = (k + BLOCK).min(steps);
                    skip_z = skip.latent_all(&loads[nf * k * b..nf * end * b]);
                }
                let at = nl * (k % BLOCK) * b;
                for (z, s) in zt.iter_mut().zip(&skip_z[at..at + nl * b]) {
                    *z += s;
                }
            }
            let zk = &mut out[nl * k * b..nl * (k + 1) * b];
            for j in 0..b {
                for l in 0..nl {
                    let (o, s) = (self.latent_scaling.offset[l], self.latent_scaling.scale[l]);
                    let z = (zt[j * nl + l] * s + o).clamp(-1.0, 1.0);
                    zk[j * nl + l] = z;
                    zprev[j * nl + l] = (z - o) / s;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::gradient_check::{central_diff, rand_vec, rel_err};
    use crate::model::params::Params;
    use crate::tensor::Tensor;
    use rand::SeedableRng;

    /// A latent skip with random weights: cubic in the first two forcing entries, the others
    /// linear and times those two up to degree 2 (the layout the trainer uses with play).
    fn random_skip(rng: &mut ChaCha8Rng, inputs: usize, latent: usize) -> LatentSkip {
        use crate::baseline::poly::monomials;
        let mut skip = LatentSkip::zeros(monomials(inputs, 3, 2.min(inputs), 1), latent);
        let w = rand_vec(rng, latent * skip.terms(), 0.1);
        skip.w.data_mut().copy_from_slice(&w);
        skip
    }

    #[test]
    fn window_gradient_matches_finite_differences() {
        window_gradient_check(false);
    }

    #[test]
    fn window_gradient_matches_finite_differences_with_a_skip() {
        // The skip's terms enter every prediction, hence every fed-back latent and the
        // clamp's operating point: the gradient of the same loss, still through the feedback.
        window_gradient_check(true);
    }

    fn window_gradient_check(with_skip: bool) {
        // A whole truncated-BPTT window, with a random mix of teacher-fed and own-fed steps
        // so that the gradient through the fed-back prediction is checked too.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (nf, nl, nh, b, steps) = (2, 2, 3, 2, 7);
        // Wide latent range: the clamp stays inactive, so the loss is smooth everywhere
        // the finite difference probes.
        let scaling = Scaling {
            offset: vec![0.0, 0.1],
            scale: vec![0.05, 0.08],
        };
        let mut model = LatentLstm::new(nf, scaling, nh, &mut rng);
        model.head.b = Tensor::from_fn(nl, 1, |i, _| 0.1 * i as f64 - 0.05);
        if with_skip {
            model.skip = Some(random_skip(&mut rng, nf, nl));
        }
        let tb = steps * b;
        let loads = rand_vec(&mut rng, nf * tb, 1.0);
        let teacher = rand_vec(&mut rng, nl * tb, 1.0);
        let target = rand_vec(&mut rng, nl * tb, 1.0);
        let own: Vec<bool> = (0..tb).map(|j| j % 3 != 1).collect();
        let carry0 = Carry {
            h: rand_vec(&mut rng, nh * b, 0.5),
            c: rand_vec(&mut rng, nh * b, 0.5),
            z_prev: rand_vec(&mut rng, nl * b, 1.0),
        };
        let w = Window {
            loads: &loads,
            teacher: &teacher,
            target: &target,
            own: &own,
            batch: b,
            skip: None,
        };
        let mut grad = model.zeros_like();
        let loss = model.window(Some(&mut grad), &w, &mut carry0.clone());
        if with_skip {
            // The skip changes the predictions: the loss differs from the head's alone.
            let mut bare = model.clone();
            bare.skip = None;
            let l0 = bare.window(None, &w, &mut carry0.clone());
            assert!((loss - l0).abs() > 1e-3 * l0, "{loss} vs {l0}");
        }
        let g = grad.tensors();
        for (t, gt) in g.iter().enumerate() {
            let mut p = model.tensors()[t].data().to_vec();
            for k in 0..p.len() {
                let fd = central_diff(&mut p, k, |p| {
                    let mut m = model.clone();
                    m.tensors_mut()[t].data_mut().copy_from_slice(p);
                    m.window(None, &w, &mut carry0.clone())
                });
                assert!(
                    rel_err(fd, gt.data()[k]) <= 1e-6,
                    "tensor {t} entry {k}: fd {fd} vs {}",
                    gt.data()[k]
                );
            }
        }
    }

    #[test]
    fn free_run_equals_window_with_all_own_feeds() {
        free_run_against_window(false, 20);
    }

    #[test]
    fn free_run_equals_window_with_all_own_feeds_with_a_skip() {
        // More steps than free_run's block of skip terms, so the block boundary is crossed.
        free_run_against_window(true, 1100);
    }

    fn free_run_against_window(with_skip: bool, steps: usize) {
        // Two implementations of the same free run: `free_run` and `window` with every step
        // fed its own prediction, starting from rest.
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let scaling = Scaling {
            offset: vec![0.0, 0.2, -0.1],
            scale: vec![0.3, 0.2, 0.25],
        };
        let mut model = LatentLstm::new(4, scaling, 5, &mut rng);
        if with_skip {
            model.skip = Some(random_skip(&mut rng, 4, 3));
        }
        let b = 3;
        let loads = rand_vec(&mut rng, 4 * steps * b, 2.0);
        let z0 = vec![0.1, -0.2, 0.3];
        let free = model.free_run(&loads, b, &z0);
        let zeros = vec![0.0; 3 * steps * b];
        let own = vec![true; steps * b];
        let w = Window {
            loads: &loads,
            teacher: &zeros,
            target: &zeros,
            own: &own,
            batch: b,
            skip: None,
        };
        let mut carry = model.carry(b, (0..b).flat_map(|_| z0.clone()).collect());
        model.window(None, &w, &mut carry);
        let last = &free[3 * (steps - 1) * b..];
        if with_skip {
            // The clamp stays inactive often enough that the skip shows in the output.
            let mut bare = model.clone();
            bare.skip = None;
            let free0 = bare.free_run(&loads, b, &z0);
            assert!(free0 != free, "the skip must change the free run");
            // The skip's output passed in, as training does, gives the same bits.
            let given = model.skip.as_ref().unwrap().latent_all(&loads);
            assert_eq!(model.free_run_with(&loads, b, &z0, Some(&given)), free);
            let mut c2 = model.carry(b, (0..b).flat_map(|_| z0.clone()).collect());
            let w2 = Window {
                skip: Some(&given),
                ..w
            };
            let mut c1 = model.carry(b, (0..b).flat_map(|_| z0.clone()).collect());
            assert_eq!(
                model.window(None, &w2, &mut c2),
                model.window(None, &w, &mut c1)
            );
            assert_eq!(c1, c2);
        }
        for (j, (a, c)) in last.iter().zip(&carry.z_prev).enumerate() {
            let sc = &model.latent_scaling;
            let a = (a - sc.offset[j % 3]) / sc.scale[j % 3];
            assert!((a - c).abs() < 1e-13, "{a} vs {c}");
        }
    }
}

//! The autoregressive LSTM on the latent space, its truncated-BPTT training and free run.
//!
//! Input at step k is `[s_k ; ẑ_{k−1}]`: scaled forcing and the normalised latent of the
//! previous step (docs/rom-math.md). During training the fed latent is, per step and sample,
//! either the encoded *true* latent (teacher forcing, optionally with Gaussian noise) or the
//! model's own clamped prediction (scheduled sampling / multi-step rollout), with the
//! gradient flowing back through the fed-back prediction. Evaluation always runs free.
//!
//! Training data are cut into parallel *streams* (a few per case) that advance window by
//! window; the LSTM state is carried from one window to the next (detached), as a stateful
//! Keras LSTM does, so a batch is `streams` columns wide and every update is matrix–matrix.

use faer::Accum;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::autoencoder::cosine_lr;
use crate::layers::{matvec_add, Activation, Dense, DenseGrad, Lstm, LstmGrad};
use crate::optim::{Adam, AdamConfig};
use crate::scaling::Scaling;
use crate::state::TrainState;
use crate::tensor::{add_bias, add_row_sums, gemm, view, Tensor};
use crate::Error;

/// LSTM hyperparameters (TOML section `[lstm]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LstmConfig {
    /// LSTM cells (study: 45).
    pub hidden: usize,
    /// Truncated-BPTT window, steps (study: 100).
    pub window: usize,
    /// Maximum number of epochs (default 30).
    pub epochs: usize,
    /// Parallel streams per training case; batch size = streams × cases (default 3).
    pub streams_per_case: usize,
    /// Adam step size at epoch 0 (default 4e-3).
    pub lr: f64,
    /// Cosine decay to `lr · lr_final_factor` at the last epoch (default 0.03).
    pub lr_final_factor: f64,
    /// Global gradient-norm clip (default 1.0; 0 disables).
    pub clip_norm: f64,
    /// Standard deviation of Gaussian noise added to the teacher-fed latent, in normalised
    /// latent units (default 0.02; 0 disables).
    pub feedback_noise: f64,
    /// Final probability that a step is fed the model's own prediction instead of the true
    /// latent (scheduled sampling; 1 = multi-step rollout loss). Default 0.9: on the fom-sim
    /// presets (held-out `prod-13`) 0.9 gave 0.036 % steady-state NMSE where 0.5 gave 0.068 %
    /// and pure teacher forcing 0.494 % (same seed and epochs; the pipeline's ablation).
    pub rollout_probability: f64,
    /// Epochs over which that probability ramps linearly from 0 (default 10).
    pub rollout_ramp_epochs: usize,
    /// Each window's first fed latent is the true one, so a rollout spans at most one window
    /// (default true). False carries the free run across windows.
    pub restart_from_truth: bool,
    /// Fraction at the end of each training case used for validation only (default 0.1).
    /// Validation is a free run from rest over the whole case, scored on that tail.
    pub validation_fraction: f64,
    /// Validate every this many epochs (default 1).
    pub validate_every: usize,
    /// Stop after this many validations without improvement (default 6).
    pub patience: usize,
}

impl Default for LstmConfig {
    fn default() -> Self {
        Self {
            hidden: 45,
            window: 100,
            epochs: 30,
            streams_per_case: 3,
            lr: 4e-3,
            lr_final_factor: 0.03,
            clip_norm: 1.0,
            feedback_noise: 0.02,
            rollout_probability: 0.9,
            rollout_ramp_epochs: 10,
            restart_from_truth: true,
            validation_fraction: 0.1,
            validate_every: 1,
            patience: 6,
        }
    }
}

impl LstmConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: &str| Err(Error::Config(format!("lstm: {m}")));
        if self.hidden == 0 || self.window == 0 || self.streams_per_case == 0 {
            return bad("hidden, window and streams_per_case must be ≥ 1");
        }
        if self.validate_every == 0 || self.patience == 0 {
            return bad("validate_every and patience must be ≥ 1");
        }
        if !(0.0..=1.0).contains(&self.rollout_probability) {
            return bad("rollout_probability must be in [0, 1]");
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return bad("validation_fraction must be in [0, 1)");
        }
        if !(self.lr > 0.0 && self.lr_final_factor > 0.0) || self.clip_norm < 0.0 {
            return bad("lr and lr_final_factor must be > 0, clip_norm ≥ 0");
        }
        if self.feedback_noise.is_nan() || self.feedback_noise < 0.0 {
            return bad("feedback_noise must be ≥ 0");
        }
        Ok(())
    }
}

/// LSTM cell + linear head, working on scaled forcing and normalised latents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatentLstm {
    /// The cell; input `[forcing ; latent]`.
    pub cell: Lstm,
    /// Linear head `hidden → latent`.
    pub head: Dense,
    /// Latent normalisation, used to clamp the fed-back value to the bottleneck's [−1, 1].
    pub latent_scaling: Scaling,
}

/// Gradients of a [`LatentLstm`].
#[derive(Clone, Debug)]
pub struct LatentLstmGrad {
    /// Cell gradients.
    pub cell: LstmGrad,
    /// Head gradients.
    pub head: DenseGrad,
}

impl LatentLstmGrad {
    /// In optimiser order.
    pub fn tensors(&self) -> Vec<&Tensor> {
        vec![
            &self.cell.w_ih,
            &self.cell.w_hh,
            &self.cell.b,
            &self.head.w,
            &self.head.b,
        ]
    }
    fn tensors_mut(&mut self) -> Vec<&mut Tensor> {
        vec![
            &mut self.cell.w_ih,
            &mut self.cell.w_hh,
            &mut self.cell.b,
            &mut self.head.w,
            &mut self.head.b,
        ]
    }
}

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
    /// Scaled forcing, `forcing × (steps·batch)`.
    pub forcing: &'a [f64],
    /// Latent fed where `own` is false (true latent of the previous step, maybe noisy).
    pub teacher: &'a [f64],
    /// Target normalised latent of each step.
    pub target: &'a [f64],
    /// Per column: feed the model's own previous prediction.
    pub own: &'a [bool],
    /// Samples per step.
    pub batch: usize,
}

impl LatentLstm {
    /// Random initialisation.
    pub fn new(
        forcing: usize,
        latent_scaling: Scaling,
        hidden: usize,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let latent = latent_scaling.len();
        Self {
            cell: Lstm::new(forcing + latent, hidden, rng),
            head: Dense::new(hidden, latent, Activation::Linear, rng),
            latent_scaling,
        }
    }

    /// Latent size.
    pub fn latent(&self) -> usize {
        self.head.n_out()
    }

    /// Forcing channels.
    pub fn forcing(&self) -> usize {
        self.cell.inputs() - self.latent()
    }

    /// Cells.
    pub fn hidden(&self) -> usize {
        self.cell.hidden()
    }

    /// Parameters in optimiser order.
    pub fn params(&self) -> Vec<&Tensor> {
        vec![
            &self.cell.w_ih,
            &self.cell.w_hh,
            &self.cell.b,
            &self.head.w,
            &self.head.b,
        ]
    }

    /// Parameters in optimiser order, mutable.
    pub fn params_mut(&mut self) -> Vec<&mut Tensor> {
        vec![
            &mut self.cell.w_ih,
            &mut self.cell.w_hh,
            &mut self.cell.b,
            &mut self.head.w,
            &mut self.head.b,
        ]
    }

    /// Zero gradients.
    pub fn zero_grad(&self) -> LatentLstmGrad {
        LatentLstmGrad {
            cell: self.cell.zero_grad(),
            head: self.head.zero_grad(),
        }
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
    /// Gradients are *added* to `grad`; they are those of the returned loss w.r.t. the
    /// parameters, through the whole window (truncated BPTT: not through `carry`).
    ///
    /// # Panics
    /// If the window's buffers and the carry do not agree in shape.
    pub fn window(
        &self,
        grad: Option<&mut LatentLstmGrad>,
        w: &Window<'_>,
        carry: &mut Carry,
    ) -> f64 {
        let (nf, nl, nh, b) = (self.forcing(), self.latent(), self.hidden(), w.batch);
        let ni = nf + nl;
        let tb = w.own.len();
        let steps = tb / b;
        assert_eq!(w.forcing.len(), nf * tb, "forcing shape");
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
        for t in 0..steps {
            let cols = t * b..(t + 1) * b;
            for j in cols.clone() {
                let vj = &mut v[j * ni..(j + 1) * ni];
                vj[..nf].copy_from_slice(&w.forcing[j * nf..(j + 1) * nf]);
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
    /// `forcing` is `forcing × (steps·batch)` (column `k·batch + b`), `z0` the normalised
    /// rest latent (`latent`). Returns the clamped bottleneck latent `z_k` of every step,
    /// same layout: exactly what the decoder receives (docs/rom-math.md, steps 1–5).
    pub fn free_run(&self, forcing: &[f64], batch: usize, z0: &[f64]) -> Vec<f64> {
        let (nf, nl, nh, b) = (self.forcing(), self.latent(), self.hidden(), batch);
        let ni = nf + nl;
        let steps = forcing.len() / (nf * b);
        let mut out = vec![0.0; nl * steps * b];
        let mut v = vec![0.0; ni * b];
        let (mut h, mut c) = (vec![0.0; nh * b], vec![0.0; nh * b]);
        let (mut h2, mut c2) = (vec![0.0; nh * b], vec![0.0; nh * b]);
        let mut gates = vec![0.0; 4 * nh * b];
        let mut tanh_c = vec![0.0; nh * b];
        let mut zprev: Vec<f64> = (0..b).flat_map(|_| z0.iter().copied()).collect();
        let mut zt = vec![0.0; nl * b];
        for k in 0..steps {
            for j in 0..b {
                let col = k * b + j;
                v[j * ni..j * ni + nf].copy_from_slice(&forcing[col * nf..(col + 1) * nf]);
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

/// Training data for the LSTM: per case, scaled forcing and normalised true latents.
#[derive(Clone, Debug)]
pub struct SeqData {
    /// Per case, `forcing × steps`.
    pub forcing: Vec<Tensor>,
    /// Per case, `latent × steps`, normalised encoded true latents.
    pub latent: Vec<Tensor>,
    /// Normalised latent of the structure at rest (fed at step 0).
    pub z0: Vec<f64>,
}

/// Train loss and free-run validation loss of one epoch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeqEpoch {
    /// Mean window loss (normalised latent MSE, training feed mode).
    pub train: f64,
    /// Free-run latent MSE on the validation tails (NaN when not validated this epoch; `null`
    /// in JSON).
    #[serde(with = "crate::state::non_finite")]
    pub val: f64,
    /// Probability of feeding the model's own prediction this epoch.
    pub rollout_probability: f64,
}

/// Everything needed to resume LSTM training after any finished epoch.
pub type LstmState = TrainState<LatentLstm, SeqEpoch>;

impl LstmState {
    /// Fresh state with random weights from `seed`.
    pub fn new(cfg: &LstmConfig, forcing: usize, latent_scaling: Scaling, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = LatentLstm::new(forcing, latent_scaling, cfg.hidden, &mut rng);
        TrainState::start(model.clone(), Adam::new(&model.params()))
    }
}

/// A standard normal sample (Box–Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Free-run latent MSE of `model` on every case of `data`, scored on steps `≥ from[c]`.
pub fn free_run_mse(model: &LatentLstm, data: &SeqData, from: &[usize]) -> f64 {
    let nl = model.latent();
    let (mut sum, mut n) = (0.0, 0usize);
    // Cases of equal length run as one batch.
    let mut lens: Vec<usize> = data.forcing.iter().map(|f| f.cols()).collect();
    lens.sort_unstable();
    lens.dedup();
    for len in lens {
        let group: Vec<usize> = (0..data.forcing.len())
            .filter(|&c| data.forcing[c].cols() == len)
            .collect();
        let b = group.len();
        let nf = model.forcing();
        let mut forcing = vec![0.0; nf * len * b];
        for (jb, &c) in group.iter().enumerate() {
            for k in 0..len {
                let col = k * b + jb;
                forcing[col * nf..(col + 1) * nf].copy_from_slice(data.forcing[c].col(k));
            }
        }
        let z = model.free_run(&forcing, b, &data.z0);
        for (jb, &c) in group.iter().enumerate() {
            for k in from[c]..len {
                let col = k * b + jb;
                for l in 0..nl {
                    let sc = &model.latent_scaling;
                    let zn = (z[col * nl + l] - sc.offset[l]) / sc.scale[l];
                    let d = zn - data.latent[c].get(l, k);
                    sum += d * d;
                }
                n += nl;
            }
        }
    }
    sum / n.max(1) as f64
}

/// Trains (or resumes) the LSTM; same contract as [`crate::autoencoder::train`].
///
/// # Errors
/// [`Error::Data`] when the cases are too short for one window per stream;
/// [`Error::Diverged`] on a non-finite loss (`state` holds the last finished epoch).
pub fn train(
    cfg: &LstmConfig,
    seed: u64,
    data: &SeqData,
    state: &mut LstmState,
    on_epoch: &mut dyn FnMut(&LstmState) -> Result<(), Error>,
) -> Result<(), Error> {
    cfg.validate()?;
    let model0 = &state.model;
    let (nf, nl) = (model0.forcing(), model0.latent());
    let s = cfg.streams_per_case;
    let t_len = cfg.window;
    let train_len: Vec<usize> = data
        .latent
        .iter()
        .map(|z| ((z.cols() as f64) * (1.0 - cfg.validation_fraction)).floor() as usize)
        .collect();
    let stream_len = train_len.iter().map(|n| n / s).min().unwrap_or(0);
    let windows = stream_len / t_len;
    if windows == 0 {
        return Err(Error::Data(format!(
            "lstm: training cases too short: {stream_len} steps per stream, window {t_len}"
        )));
    }
    let from: Vec<usize> = if cfg.validation_fraction > 0.0 {
        train_len.clone()
    } else {
        vec![0; data.latent.len()]
    };
    // (case, start) of each stream.
    let streams: Vec<(usize, usize)> = (0..data.latent.len())
        .flat_map(|c| (0..s).map(move |k| (c, k * stream_len)))
        .collect();
    let b = streams.len();
    let true_prev = |c: usize, k: usize, l: usize| {
        if k == 0 {
            data.z0[l]
        } else {
            data.latent[c].get(l, k - 1)
        }
    };
    let adam_cfg = AdamConfig::default();
    let tb = t_len * b;
    let (mut forcing, mut teacher, mut target) =
        (vec![0.0; nf * tb], vec![0.0; nl * tb], vec![0.0; nl * tb]);
    let mut own = vec![false; tb];
    while !state.done && state.epoch < cfg.epochs {
        let e = state.epoch;
        let lr = cosine_lr(cfg.lr, cfg.lr_final_factor, e, cfg.epochs);
        let p_own = if cfg.rollout_ramp_epochs == 0 {
            cfg.rollout_probability
        } else {
            cfg.rollout_probability * ((e + 1) as f64 / cfg.rollout_ramp_epochs as f64).min(1.0)
        };
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9).wrapping_add(e as u64));
        let mut model = state.model.clone();
        let mut adam = state.adam.clone();
        let mut grad = model.zero_grad();
        let z_start: Vec<f64> = streams
            .iter()
            .flat_map(|&(c, k)| (0..nl).map(move |l| (c, k, l)))
            .map(|(c, k, l)| true_prev(c, k, l))
            .collect();
        let mut carry = model.carry(b, z_start);
        let mut sum = 0.0;
        for wi in 0..windows {
            for t in 0..t_len {
                for (jb, &(c, start)) in streams.iter().enumerate() {
                    let k = start + wi * t_len + t;
                    let j = t * b + jb;
                    forcing[j * nf..(j + 1) * nf].copy_from_slice(data.forcing[c].col(k));
                    for l in 0..nl {
                        let noise = if cfg.feedback_noise > 0.0 {
                            cfg.feedback_noise * normal(&mut rng)
                        } else {
                            0.0
                        };
                        teacher[j * nl + l] = true_prev(c, k, l) + noise;
                        target[j * nl + l] = data.latent[c].get(l, k);
                    }
                    own[j] = p_own > 0.0 && rng.random::<f64>() < p_own;
                    if t == 0 && cfg.restart_from_truth {
                        for l in 0..nl {
                            carry.z_prev[jb * nl + l] = true_prev(c, k, l);
                        }
                    }
                }
            }
            let w = Window {
                forcing: &forcing,
                teacher: &teacher,
                target: &target,
                own: &own,
                batch: b,
            };
            for g in grad.tensors_mut() {
                g.fill_zero();
            }
            let loss = model.window(Some(&mut grad), &w, &mut carry);
            if !loss.is_finite() {
                return Err(Error::Diverged(format!(
                    "LSTM loss is {loss} in epoch {} (window {wi}); the last good state is \
                     epoch {e}: lower lstm.lr or enable lstm.clip_norm",
                    e + 1
                )));
            }
            sum += loss;
            if cfg.clip_norm > 0.0 {
                let norm: f64 = grad
                    .tensors()
                    .iter()
                    .flat_map(|t| t.data())
                    .map(|g| g * g)
                    .sum::<f64>()
                    .sqrt();
                if norm > cfg.clip_norm {
                    let f = cfg.clip_norm / norm;
                    for g in grad.tensors_mut() {
                        g.data_mut().iter_mut().for_each(|x| *x *= f);
                    }
                }
            }
            adam.step(&adam_cfg, lr, &mut model.params_mut(), &grad.tensors());
        }
        let train_loss = sum / windows as f64;
        let validate = (e + 1) % cfg.validate_every == 0 || e + 1 == cfg.epochs;
        let val = if validate {
            free_run_mse(&model, data, &from)
        } else {
            f64::NAN
        };
        let entry = SeqEpoch {
            train: train_loss,
            val,
            rollout_probability: p_own,
        };
        // A free run that blows up gives an infinite or NaN score: never "best".
        let val = validate.then_some(val);
        state.finish_epoch(model, adam, entry, val, cfg.epochs, cfg.patience);
        on_epoch(state)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layers::tests::{central_diff, rel_err};

    fn rand_vec(rng: &mut ChaCha8Rng, n: usize, a: f64) -> Vec<f64> {
        (0..n).map(|_| rng.random_range(-a..a)).collect()
    }

    #[test]
    fn window_gradient_matches_finite_differences() {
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
        let tb = steps * b;
        let forcing = rand_vec(&mut rng, nf * tb, 1.0);
        let teacher = rand_vec(&mut rng, nl * tb, 1.0);
        let target = rand_vec(&mut rng, nl * tb, 1.0);
        let own: Vec<bool> = (0..tb).map(|j| j % 3 != 1).collect();
        let carry0 = Carry {
            h: rand_vec(&mut rng, nh * b, 0.5),
            c: rand_vec(&mut rng, nh * b, 0.5),
            z_prev: rand_vec(&mut rng, nl * b, 1.0),
        };
        let w = Window {
            forcing: &forcing,
            teacher: &teacher,
            target: &target,
            own: &own,
            batch: b,
        };
        let mut grad = model.zero_grad();
        model.window(Some(&mut grad), &w, &mut carry0.clone());
        let g = grad.tensors();
        for (t, gt) in g.iter().enumerate() {
            let mut p = model.params()[t].data().to_vec();
            for k in 0..p.len() {
                let fd = central_diff(&mut p, k, |p| {
                    let mut m = model.clone();
                    m.params_mut()[t].data_mut().copy_from_slice(p);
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
    fn training_learns_a_linear_filter_and_resumes_identically() {
        // Latent = first-order low-pass of the forcing: z_k = 0.9 z_{k−1} + 0.1 u_k. The
        // free-run score must drop well below that of predicting zeros (≈ the variance).
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (cases, n) = (3, 1200);
        let mut forcing = Vec::new();
        let mut latent = Vec::new();
        for _ in 0..cases {
            let u: Vec<f64> = (0..n)
                .map(|k| (k as f64 * 0.05).sin() + 0.3 * rng.random_range(-1.0..1.0))
                .collect();
            let mut z = vec![0.0; n];
            let mut prev = 0.0;
            for k in 0..n {
                prev = 0.9 * prev + 0.1 * u[k];
                z[k] = prev;
            }
            forcing.push(Tensor::from_fn(1, n, |_, k| u[k]));
            latent.push(Tensor::from_fn(1, n, |_, k| z[k] / 0.5));
        }
        let data = SeqData {
            forcing,
            latent,
            z0: vec![0.0],
        };
        let cfg = LstmConfig {
            hidden: 8,
            window: 40,
            epochs: 12,
            streams_per_case: 2,
            rollout_ramp_epochs: 4,
            ..LstmConfig::default()
        };
        let scaling = Scaling {
            offset: vec![0.0],
            scale: vec![0.5],
        };
        let mut state = LstmState::new(&cfg, 1, scaling, 2);
        let mut saved = None;
        train(&cfg, 2, &data, &mut state, &mut |s| {
            if s.epoch == 5 {
                saved = Some(s.clone());
            }
            Ok(())
        })
        .unwrap();
        let from: Vec<usize> = vec![0; cases];
        let zero_score = {
            let (mut s, mut c) = (0.0, 0);
            for z in &data.latent {
                s += z.data().iter().map(|v| v * v).sum::<f64>();
                c += z.data().len();
            }
            s / c as f64
        };
        let score = free_run_mse(&state.best, &data, &from);
        assert!(
            score < 0.05 * zero_score,
            "free run {score} vs zeros {zero_score}"
        );
        let mut resumed = saved.unwrap();
        train(&cfg, 2, &data, &mut resumed, &mut |_| Ok(())).unwrap();
        assert_eq!(resumed, state);
    }

    #[test]
    fn free_run_equals_window_with_all_own_feeds() {
        // Two implementations of the same free run: `free_run` and `window` with every step
        // fed its own prediction, starting from rest.
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let scaling = Scaling {
            offset: vec![0.0, 0.2, -0.1],
            scale: vec![0.3, 0.2, 0.25],
        };
        let model = LatentLstm::new(4, scaling, 5, &mut rng);
        let (b, steps) = (3, 20);
        let forcing = rand_vec(&mut rng, 4 * steps * b, 2.0);
        let z0 = vec![0.1, -0.2, 0.3];
        let free = model.free_run(&forcing, b, &z0);
        let zeros = vec![0.0; 3 * steps * b];
        let own = vec![true; steps * b];
        let w = Window {
            forcing: &forcing,
            teacher: &zeros,
            target: &zeros,
            own: &own,
            batch: b,
        };
        let mut carry = model.carry(b, (0..b).flat_map(|_| z0.clone()).collect());
        model.window(None, &w, &mut carry);
        let last = &free[3 * (steps - 1) * b..];
        for (j, (a, c)) in last.iter().zip(&carry.z_prev).enumerate() {
            let sc = &model.latent_scaling;
            let a = (a - sc.offset[j % 3]) / sc.scale[j % 3];
            assert!((a - c).abs() < 1e-13, "{a} vs {c}");
        }
    }
}

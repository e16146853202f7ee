//! The LSTM's training loop: truncated BPTT over windows of parallel streams, scheduled
//! sampling with noise on the teacher-fed latent, gradient-norm clipping, Adam with a cosine
//! step size, and early stopping on a free run over each training case's held-back tail.
//!
//! Training data are cut into parallel *streams* (a few per case) that advance window by
//! window; the LSTM state is carried from one window to the next (detached), as a stateful
//! Keras LSTM does, so a batch is `streams` columns wide and every update is matrix–matrix.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::LstmConfig;
use crate::data::scaling::Scaling;
use crate::error::Error;
use crate::model::latent_lstm::{LatentLstm, Window};
use crate::model::params::Params;
use crate::model::skip::LatentSkip;
use crate::tensor::Tensor;
use crate::train::adam::{Adam, AdamConfig};
use crate::train::schedule::{cosine_lr, rollout_probability};
use crate::train::state::TrainState;

/// Training data for the LSTM: per case, scaled loads and normalised true latents.
#[derive(Clone, Debug)]
pub struct SeqData {
    /// Per case, scaled loads, `load channels × steps`.
    pub loads: Vec<Tensor>,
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
    #[serde(with = "crate::train::state::non_finite")]
    pub val: f64,
    /// Probability of feeding the model's own prediction this epoch.
    pub rollout_probability: f64,
}

/// Everything needed to resume LSTM training after any finished epoch.
pub type LstmState = TrainState<LatentLstm, SeqEpoch>;

impl LstmState {
    /// Fresh state with random weights from `seed`, for `load_channels` load channels
    /// (the forcing's width), with a fitted latent `skip` if any; then the head's weights and
    /// bias are scaled by the configuration's `lstm.skip.head_init`.
    pub fn new(
        cfg: &LstmConfig,
        load_channels: usize,
        latent_scaling: Scaling,
        seed: u64,
        skip: Option<LatentSkip>,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut model = LatentLstm::new(load_channels, latent_scaling, cfg.hidden, &mut rng);
        if let (Some(_), Some(c)) = (&skip, &cfg.skip) {
            for t in [&mut model.head.w, &mut model.head.b] {
                t.data_mut().iter_mut().for_each(|x| *x *= c.head_init);
            }
        }
        model.skip = skip;
        TrainState::start(model.clone(), Adam::for_model(&model))
    }
}

/// Steps of each case the LSTM (and the skip) are fitted on: all but the last
/// `validation_fraction`, which early stopping scores.
pub fn train_lengths(cfg: &LstmConfig, data: &SeqData) -> Vec<usize> {
    data.latent
        .iter()
        .map(|z| ((z.cols() as f64) * (1.0 - cfg.validation_fraction)).floor() as usize)
        .collect()
}

/// A standard normal sample (Box–Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Free-run latent MSE of `model` on every case of `data`, scored on steps `≥ from[c]`.
pub fn free_run_mse(model: &LatentLstm, data: &SeqData, from: &[usize]) -> f64 {
    free_run_mse_with(model, data, from, None)
}

/// The latent skip's output on every case (`latent × steps` each), or `None` without a skip.
fn skip_latents(model: &LatentLstm, data: &SeqData) -> Option<Vec<Tensor>> {
    let skip = model.skip.as_ref()?;
    let nl = skip.latent();
    Some(
        data.loads
            .iter()
            .map(|f| {
                let z = skip.latent_all(f.data());
                Tensor::from_fn(nl, f.cols(), |l, k| z[k * nl + l])
            })
            .collect(),
    )
}

/// [`free_run_mse`] with the skip's output per case precomputed ([`skip_latents`]).
fn free_run_mse_with(
    model: &LatentLstm,
    data: &SeqData,
    from: &[usize],
    skip: Option<&[Tensor]>,
) -> f64 {
    let nl = model.latent();
    let (mut sum, mut n) = (0.0, 0usize);
    // Cases of equal length run as one batch.
    let mut lens: Vec<usize> = data.loads.iter().map(|f| f.cols()).collect();
    lens.sort_unstable();
    lens.dedup();
    for len in lens {
        let group: Vec<usize> = (0..data.loads.len())
            .filter(|&c| data.loads[c].cols() == len)
            .collect();
        let b = group.len();
        let nf = model.load_channels();
        let mut loads = vec![0.0; nf * len * b];
        for (jb, &c) in group.iter().enumerate() {
            for k in 0..len {
                let col = k * b + jb;
                loads[col * nf..(col + 1) * nf].copy_from_slice(data.loads[c].col(k));
            }
        }
        let skip_z = skip.map(|sk| {
            let mut out = vec![0.0; nl * len * b];
            for (jb, &c) in group.iter().enumerate() {
                for k in 0..len {
                    let col = k * b + jb;
                    out[col * nl..(col + 1) * nl].copy_from_slice(sk[c].col(k));
                }
            }
            out
        });
        let z = model.free_run_with(&loads, b, &data.z0, skip_z.as_deref());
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

/// Trains (or resumes) the LSTM; same contract as [`crate::train::autoencoder::train`].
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
    let (nf, nl, nh) = (model0.load_channels(), model0.latent(), model0.hidden());
    let s = cfg.streams_per_case;
    let t_len = cfg.window;
    let train_len = train_lengths(cfg, data);
    // Each case is cut into `s` streams of equal length that run through it window by window,
    // so with one stream per case the LSTM state runs along the whole training part of every
    // history from rest, as in the free run. Cases of different lengths give streams of
    // different lengths: the longest run first in the batch, and a stream leaves the batch
    // after its last whole window (the batch shrinks from the end, so the carried state of
    // the others stays in place).
    let mut streams: Vec<(usize, usize, usize)> = Vec::new(); // (case, start, windows)
    for (c, n) in train_len.iter().enumerate() {
        let stream_len = n / s;
        let windows = stream_len / t_len;
        if windows == 0 {
            return Err(Error::Data(format!(
                "lstm: training case {c} too short: {stream_len} steps per stream, window {t_len}"
            )));
        }
        streams.extend((0..s).map(|k| (c, k * stream_len, windows)));
    }
    streams.sort_by_key(|st| std::cmp::Reverse(st.2));
    let windows = streams.first().map_or(0, |st| st.2);
    let from: Vec<usize> = if cfg.validation_fraction > 0.0 {
        train_len.clone()
    } else {
        vec![0; data.latent.len()]
    };
    let b_max = streams.len();
    let true_prev = |c: usize, k: usize, l: usize| {
        if k == 0 {
            data.z0[l]
        } else {
            data.latent[c].get(l, k - 1)
        }
    };
    let adam_cfg = AdamConfig::default();
    let tb_max = t_len * b_max;
    let (mut loads, mut teacher, mut target) = (
        vec![0.0; nf * tb_max],
        vec![0.0; nl * tb_max],
        vec![0.0; nl * tb_max],
    );
    let mut own = vec![false; tb_max];
    // The skip is not trained: its output on every history is computed once.
    let skip_lat = skip_latents(model0, data);
    let mut skip_buf = vec![0.0; if skip_lat.is_some() { nl * tb_max } else { 0 }];
    while !state.done && state.epoch < cfg.epochs {
        let e = state.epoch;
        let lr = cosine_lr(cfg.lr, cfg.lr_final_factor, e, cfg.epochs);
        let p_own = rollout_probability(cfg, e);
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9).wrapping_add(e as u64));
        let mut model = state.model.clone();
        let mut adam = state.adam.clone();
        let mut grad = model.zeros_like();
        let z_start: Vec<f64> = streams
            .iter()
            .flat_map(|&(c, k, _)| (0..nl).map(move |l| (c, k, l)))
            .map(|(c, k, l)| true_prev(c, k, l))
            .collect();
        let mut carry = model.carry(b_max, z_start);
        let (mut sum, mut updates) = (0.0, 0usize);
        for wi in 0..windows {
            let b = streams.iter().take_while(|st| st.2 > wi).count();
            carry.h.truncate(nh * b);
            carry.c.truncate(nh * b);
            carry.z_prev.truncate(nl * b);
            let tb = t_len * b;
            for t in 0..t_len {
                for (jb, &(c, start, _)) in streams[..b].iter().enumerate() {
                    let k = start + wi * t_len + t;
                    let j = t * b + jb;
                    loads[j * nf..(j + 1) * nf].copy_from_slice(data.loads[c].col(k));
                    if let Some(sk) = &skip_lat {
                        skip_buf[j * nl..(j + 1) * nl].copy_from_slice(sk[c].col(k));
                    }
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
                loads: &loads[..nf * tb],
                teacher: &teacher[..nl * tb],
                target: &target[..nl * tb],
                own: &own[..tb],
                batch: b,
                skip: skip_lat.as_ref().map(|_| &skip_buf[..nl * tb]),
            };
            grad.fill_zero();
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
            adam.update(&adam_cfg, lr, &mut model, &grad);
            updates += 1;
        }
        let train_loss = sum / updates.max(1) as f64;
        let validate = (e + 1) % cfg.validate_every == 0 || e + 1 == cfg.epochs;
        let val = if validate {
            free_run_mse_with(&model, data, &from, skip_lat.as_deref())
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

    #[test]
    fn a_zero_head_starts_the_model_as_the_skips_map() {
        // With `head_init = 0` the untrained model's free run is the skip's map of the
        // forcing alone (second implementation: `LatentSkip::latent_all`, then the clamp).
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let cfg = LstmConfig {
            hidden: 5,
            skip: Some(crate::config::SkipInputs {
                head_init: 0.0,
                ..Default::default()
            }),
            ..LstmConfig::default()
        };
        let scaling = Scaling {
            offset: vec![0.1, -0.2],
            scale: vec![0.3, 0.4],
        };
        let mut skip = LatentSkip::zeros(crate::baseline::poly::monomials(3, 3, 3, 0), 2);
        for x in skip.w.data_mut() {
            *x = rng.random_range(-0.2..0.2);
        }
        let state = LstmState::new(&cfg, 3, scaling.clone(), 4, Some(skip.clone()));
        assert!(state.model.head.w.data().iter().all(|&x| x == 0.0));
        let loads: Vec<f64> = (0..3 * 50).map(|_| rng.random_range(-1.5..1.5)).collect();
        let z = state.model.free_run(&loads, 1, &[0.0, 0.0]);
        let want = skip.latent_all(&loads);
        for (k, (zk, wk)) in z.chunks(2).zip(want.chunks(2)).enumerate() {
            for l in 0..2 {
                let clamped = (wk[l] * scaling.scale[l] + scaling.offset[l]).clamp(-1.0, 1.0);
                assert!(
                    (zk[l] - clamped).abs() < 1e-14,
                    "step {k}: {zk:?} vs {wk:?}"
                );
            }
        }
    }

    #[test]
    fn training_learns_a_linear_filter_and_resumes_identically() {
        // Latent = first-order low-pass of the load: z_k = 0.9 z_{k−1} + 0.1 s_k. The
        // free-run score must drop well below that of predicting zeros (≈ the variance).
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (cases, n) = (3, 1200);
        let mut loads = Vec::new();
        let mut latent = Vec::new();
        for _ in 0..cases {
            let s: Vec<f64> = (0..n)
                .map(|k| (k as f64 * 0.05).sin() + 0.3 * rng.random_range(-1.0..1.0))
                .collect();
            let mut z = vec![0.0; n];
            let mut prev = 0.0;
            for k in 0..n {
                prev = 0.9 * prev + 0.1 * s[k];
                z[k] = prev;
            }
            loads.push(Tensor::from_fn(1, n, |_, k| s[k]));
            latent.push(Tensor::from_fn(1, n, |_, k| z[k] / 0.5));
        }
        let data = SeqData {
            loads,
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
        let mut state = LstmState::new(&cfg, 1, scaling, 2, None);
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
}

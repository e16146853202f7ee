//! The run configuration, read from TOML: one struct per section (`[autoencoder]`, `[lstm]`,
//! `[eval]`, `[baselines]`) and the whole run. Every field has a documented default, so an empty file (or
//! none) is the study's setup plus this crate's free-run improvements.
//!
//! ```
//! let cfg: rom_train::config::Config = toml::from_str("seed = 7\n[lstm]\nepochs = 5\n").unwrap();
//! assert_eq!(cfg.seed, 7);
//! assert_eq!(cfg.lstm.epochs, 5);
//! assert_eq!(cfg.lstm.hidden, 45); // default
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::baseline::BaselineConfig;
use crate::error::Error;

/// Autoencoder hyperparameters (TOML section `[autoencoder]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AeConfig {
    /// Width of the encoder's and decoder's hidden tanh layer (study: 62).
    pub hidden: usize,
    /// Latent size, the bottleneck (study: 4).
    pub latent: usize,
    /// Maximum number of epochs (default 60).
    pub epochs: usize,
    /// Mini-batch size (default 64: on the fom-sim presets, validated on `prod-11` with
    /// `prod-13` left out entirely, 64 reached a 3–4× lower reconstruction NMSE than 256 for
    /// 20 % more time; 240 epochs at 256 did as well for 4× the time).
    pub batch_size: usize,
    /// Adam step size at epoch 0 (default 3e-3).
    pub lr: f64,
    /// Step size follows a half cosine down to `lr · lr_final_factor` at the last epoch
    /// (default 0.03).
    pub lr_final_factor: f64,
    /// Stop when the validation loss has not improved for this many epochs (default 60, the
    /// whole schedule: the best epoch is kept either way). The validation loss is noisy while
    /// the step size is large and falls until the half cosine ends: on the study suite with
    /// three seeds, the study's patience of 8 would have stopped two runs at epochs 21 and 15
    /// of 60, and a run on a variant of the dataset that did stop at 19 (best 11) had its
    /// autoencoder reconstruct `prod-13` at 1.25 % NMSE against 0.018 % after all 60 epochs.
    /// `configs/study.toml` keeps the study's 8.
    pub patience: usize,
    /// Fraction of the snapshots held out for validation (default 0.1).
    pub validation_fraction: f64,
    /// Use every `stride`-th snapshot of each case (default 2: at 50 Hz neighbouring
    /// snapshots are nearly identical, so halving them costs no accuracy and half the time).
    pub stride: usize,
}

impl Default for AeConfig {
    fn default() -> Self {
        Self {
            hidden: 62,
            latent: 4,
            epochs: 60,
            batch_size: 64,
            lr: 3e-3,
            lr_final_factor: 0.03,
            patience: 60,
            validation_fraction: 0.1,
            stride: 2,
        }
    }
}

impl AeConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: &str| Err(Error::Config(format!("autoencoder: {m}")));
        if self.hidden == 0 || self.latent == 0 {
            return bad("hidden and latent must be ≥ 1");
        }
        if self.batch_size == 0 || self.stride == 0 || self.patience == 0 {
            return bad("batch_size, stride and patience must be ≥ 1");
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return bad("validation_fraction must be in [0, 1)");
        }
        if !(self.lr > 0.0 && self.lr_final_factor > 0.0) {
            return bad("lr and lr_final_factor must be > 0");
        }
        Ok(())
    }
}

/// Play operators on the scaled loads as extra LSTM inputs (TOML section `[lstm.play]`).
///
/// Each load channel gets one operator per fraction; its threshold is `fraction · (max − min)
/// / 2` of that channel's scaled training loads ([`crate::model::play::PlayBank::from_range`]),
/// and every operator starts at the scaled loads of the structure at rest. The LSTM's forcing
/// is then `channels × (1 + fractions)` wide ([`crate::model::rom::forcing`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlayInputs {
    /// Threshold fractions (default eight, log-spaced from 0.01 to 1: `0.01 · 100^(i/7)`,
    /// i = 0…7, the static map's [`crate::baseline::PlayConfig`] default: a Masing soil is a
    /// continuum of dead bands, from the smallest load reversals to the whole swing).
    pub fractions: Vec<f64>,
    /// Play inputs: 0 (default) one per scaled load channel; `k ≥ 1` the `2k` combinations
    /// of the loads that span the two bending planes, `k` per plane
    /// ([`crate::model::play::plane_directions`]), each with its thresholds from its own
    /// training range. The operators then number `2k · fractions`.
    #[serde(skip_serializing_if = "crate::config::is_zero")]
    pub directions: usize,
}

/// For `skip_serializing_if`: a key left at 0 is not written, so configurations without it
/// serialise (and fingerprint their checkpoints) as before the key existed.
pub(crate) fn is_zero(v: &usize) -> bool {
    *v == 0
}

impl PlayInputs {
    /// What the operators run on, for reports: "8 play operators per load channel", or with
    /// directions "8 play operators on each of 12 load combinations (6 per bending plane)".
    pub fn describe(&self) -> String {
        let n = self.fractions.len();
        match self.directions {
            0 => format!("{n} play operators per load channel"),
            k => format!(
                "{n} play operators on each of {} load combinations ({k} per bending plane)",
                2 * k
            ),
        }
    }
}

impl Default for PlayInputs {
    fn default() -> Self {
        Self {
            fractions: crate::baseline::PlayConfig::default().fractions,
            directions: 0,
        }
    }
}

/// The latent skip (TOML section `[lstm.skip]`): a static polynomial map of the LSTM's forcing
/// input added to the head's output ([`crate::model::skip::LatentSkip`]), fitted by ridge
/// least squares of the normalised training latents on its terms before the LSTM trains
/// ([`crate::train::skip::fit`]), so the LSTM learns only the dynamic remainder.
///
/// The terms are [`crate::baseline::poly::monomials`]`(width, degree, loads, play_degree)`
/// of the forcing `[s_k ; y]`: every monomial of the scaled loads up to `degree`, and with play
/// inputs the play outputs up to `play_degree` times loads up to the rest of the degree (the
/// static map's [`crate::baseline::PolyConfig`] layout: 35 terms without play, 515 with 32
/// operators entering linearly).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkipInputs {
    /// Largest total degree of a term (default 3, at most
    /// [`crate::model::skip::MAX_DEGREE`]).
    pub degree: usize,
    /// Largest total degree of the play outputs within one term (default 1; unused without
    /// play inputs).
    pub play_degree: usize,
    /// Largest total degree of the loads in a term with a play output (default none: as
    /// `degree` allows; 0: the play outputs enter alone)
    /// ([`crate::baseline::poly::play_terms`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub play_load_degree: Option<usize>,
    /// Ridge `λ = ridge · rows` on the weights (default 1e-10, the static map's: the terms
    /// have mean squares of order one, so it only damps numerically collinear terms).
    pub ridge: f64,
    /// Factor on the head's random initial weights and bias (default 1; 0 starts the model as
    /// the skip's map alone).
    pub head_init: f64,
}

impl Default for SkipInputs {
    fn default() -> Self {
        Self {
            degree: 3,
            play_degree: 1,
            play_load_degree: None,
            ridge: 1e-10,
            head_init: 1.0,
        }
    }
}

impl SkipInputs {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::Config(format!("lstm.skip: {m}")));
        let max = crate::model::skip::MAX_DEGREE;
        if self.degree > max {
            return bad(format!("degree {} is above {max}", self.degree));
        }
        if self.play_degree > self.degree {
            return bad(format!(
                "play_degree {} exceeds degree {}",
                self.play_degree, self.degree
            ));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return bad(format!("ridge {} must be finite and ≥ 0", self.ridge));
        }
        if !(self.head_init.is_finite() && self.head_init >= 0.0) {
            return bad(format!(
                "head_init {} must be finite and ≥ 0",
                self.head_init
            ));
        }
        Ok(())
    }
}

/// Serde of `lstm.skip`: a table (the skip's settings, defaults for the keys left out),
/// `false` for no skip, or `true` for every default; written back as the table or `false`,
/// so a configuration printed by `rom-train config` reads back as itself.
mod skip_switch {
    use std::fmt;

    use serde::de::{self, MapAccess, Visitor};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use super::SkipInputs;

    pub fn serialize<S: Serializer>(v: &Option<SkipInputs>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(c) => c.serialize(s),
            None => s.serialize_bool(false),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<SkipInputs>, D::Error> {
        struct Switch;
        impl<'de> Visitor<'de> for Switch {
            type Value = Option<SkipInputs>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a [lstm.skip] table, or false for no latent skip")
            }
            fn visit_bool<E: de::Error>(self, on: bool) -> Result<Self::Value, E> {
                Ok(on.then(SkipInputs::default))
            }
            fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_map<A: MapAccess<'de>>(self, m: A) -> Result<Self::Value, A::Error> {
                // Through the table's own deserialiser, so an unknown or mistyped key is
                // named in the error.
                SkipInputs::deserialize(de::value::MapAccessDeserializer::new(m)).map(Some)
            }
        }
        d.deserialize_any(Switch)
    }
}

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
    /// Parallel streams per training case; batch size = streams × cases (default 1: the state
    /// runs from rest along each whole history, as in the free run). On the study suite
    /// (seed 1, held-out `prod-13`, the pipeline's ablation) one stream per case gave 0.012 %
    /// steady-state NMSE where the earlier three gave 0.025 %, and lower errors on four of the
    /// five out-of-distribution cases (`ood-bimodal` rose from 0.077 % to 0.161 %).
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
    /// latent (scheduled sampling; 1 = multi-step rollout loss). Default 1: with
    /// `restart_from_truth = false` the training streams are then, once the ramp is over, free
    /// runs along the whole history, as the validation and the deployed model run. On the
    /// study suite (seeds 1–3, each seed's autoencoder) that lowered `prod-13` from
    /// 0.0031 / 0.0030 / 0.0031 % (0.9 within windows restarted from the truth) to
    /// 0.0029 / 0.0027 / 0.0030 % and `ood-sweep` from 2.30 / 1.17 / 2.02 % to
    /// 1.71 / 0.68 / 1.29 %. Before the latent skip, on the presets alone, 0.9 within
    /// windows gave 0.036 % where 0.5 gave 0.068 % and pure teacher forcing 0.494 %.
    pub rollout_probability: f64,
    /// Epochs over which that probability ramps linearly from 0 (default 10).
    pub rollout_ramp_epochs: usize,
    /// Each window's first fed latent is the true one, so a rollout spans at most one window
    /// (default false: the fed-back latent is carried from window to window, like the LSTM
    /// state, along each stream).
    pub restart_from_truth: bool,
    /// Fraction at the end of each training case used for validation only (default 0.1).
    /// Validation is a free run from rest over the whole case, scored on that tail.
    pub validation_fraction: f64,
    /// Validate every this many epochs (default 1).
    pub validate_every: usize,
    /// Stop after this many validations without improvement (default 6).
    pub patience: usize,
    /// The latents the LSTM is trained to reproduce: `"encoder"`, the encoder's latent of each
    /// training snapshot (the study's, `configs/study.toml`), or `"decoder"` (the default), the
    /// latent the decoder reconstructs the snapshot best from, searched from the encoder's
    /// ([`crate::train::latent_targets`]). The latent skip and the rest latent `z_init` use the
    /// same targets. On the study suite (seed 1, the same autoencoder checkpoint) decoder
    /// targets gave 0.0031 % steady-state NMSE on `prod-13` where the encoder's gave 0.0077 %,
    /// and lower errors on all five out-of-distribution cases (`ood-sweep` 2.65 → 2.30 %).
    pub targets: LatentTargets,
    /// With `targets = "decoder"`: the weight α of the term `α ‖z − encode(x̂)‖²` (raw latent
    /// units²) added to the decoder's squared reconstruction error `‖decode(z) − x̂‖²` (summed
    /// over the normalised outputs), pulling each target toward the encoder's latent
    /// (default 0: the decoder's best latent alone).
    pub target_anchor: f64,
    /// Play-operator inputs (default none: the forcing is the scaled loads alone, as in the
    /// study).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub play: Option<PlayInputs>,
    /// The latent skip (default on, with [`SkipInputs`]'s defaults; `skip = false` in
    /// `[lstm]` leaves it out, the head alone, as in the study).
    #[serde(with = "skip_switch")]
    pub skip: Option<SkipInputs>,
}

impl Default for LstmConfig {
    fn default() -> Self {
        Self {
            hidden: 45,
            window: 100,
            epochs: 30,
            streams_per_case: 1,
            lr: 4e-3,
            lr_final_factor: 0.03,
            clip_norm: 1.0,
            feedback_noise: 0.02,
            rollout_probability: 1.0,
            rollout_ramp_epochs: 10,
            restart_from_truth: false,
            validation_fraction: 0.1,
            validate_every: 1,
            patience: 6,
            targets: LatentTargets::Decoder,
            target_anchor: 0.0,
            play: None,
            skip: Some(SkipInputs::default()),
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
        if !(self.target_anchor.is_finite() && self.target_anchor >= 0.0) {
            return bad("target_anchor must be finite and ≥ 0");
        }
        if let Some(p) = &self.play {
            if p.fractions.is_empty() {
                return bad("play.fractions is empty (leave out [lstm.play] for no play inputs)");
            }
            if let Some(f) = p.fractions.iter().find(|f| !(f.is_finite() && **f >= 0.0)) {
                return bad(&format!("play.fractions: {f} is not a finite value ≥ 0"));
            }
        }
        if let Some(s) = &self.skip {
            s.validate()?;
        }
        Ok(())
    }
}

/// Where the model's inertia correction comes from (`inertia`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InertiaMode {
    /// From the dataset's FOM model when its manifest records one, else none.
    #[default]
    Auto,
    /// From the dataset's FOM model; data without one is an error.
    Fom,
    /// No correction: the decoder's output is the prediction (the study's model).
    None,
}

/// The latents the LSTM is trained to reproduce (`[lstm] targets`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LatentTargets {
    /// The encoder's latent of each training snapshot (the study's targets; `Default` of
    /// this type, which summaries written without the field read as).
    #[default]
    Encoder,
    /// The latent in `[−1, 1]ⁿ` the decoder reconstructs each training snapshot best from,
    /// searched from the encoder's (`[lstm] target_anchor` pulls it toward that).
    Decoder,
}

/// Evaluation windows (TOML section `[eval]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Steady state starts here (s; default 100: the study ignores the first 100 s).
    pub steady_from_s: f64,
    /// The initial transient is `[0, transient_to_s)` (s; default 50: the study plots the
    /// first 50 s).
    pub transient_to_s: f64,
    /// The onset: the first seconds of the transient, in which the structure, at rest with the
    /// loads applied in full at t = 0, rings in its first mode (12.5 Hz on the default model,
    /// decaying in about 2 s). The transient is also scored without it, over
    /// `[onset_s, transient_to_s)` (default 3).
    pub onset_s: f64,
    /// Length of the steady-state excerpt shown in the time-series plots (s; default 40).
    pub plot_window_s: f64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            steady_from_s: 100.0,
            transient_to_s: 50.0,
            onset_s: 3.0,
            plot_window_s: 40.0,
        }
    }
}

/// A whole training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Seed of every random choice (initial weights, splits, shuffles, noise); default 1.
    pub seed: u64,
    /// The quasi-static inertia correction (docs/rom-math.md, "Inertia correction"): `auto`
    /// (the default) takes it from the FOM model a dataset's manifest records and goes
    /// without for data that has none, `fom` requires it, `none` turns it off.
    pub inertia: InertiaMode,
    /// Autoencoder.
    pub autoencoder: AeConfig,
    /// LSTM.
    pub lstm: LstmConfig,
    /// Evaluation.
    pub eval: EvalConfig,
    /// The baselines fitted beside the ROM on the same training cases.
    pub baselines: BaselineConfig,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            seed: 1,
            inertia: InertiaMode::default(),
            autoencoder: AeConfig::default(),
            lstm: LstmConfig::default(),
            eval: EvalConfig::default(),
            baselines: BaselineConfig::default(),
        }
    }
}

/// The shipped default configuration of the hysteretic suite (`configs/hysteretic.toml`).
pub const HYSTERETIC_TOML: &str = include_str!("../configs/hysteretic.toml");

impl Config {
    /// The hysteretic suite's default configuration ([`HYSTERETIC_TOML`]): play-operator
    /// inputs on combinations of the loads, one training stream per case, the latent skip,
    /// the static map with the same play inputs.
    pub fn hysteretic() -> Self {
        // The shipped file is checked by a unit test; a failure here is a build defect.
        toml::from_str(HYSTERETIC_TOML).unwrap_or_default()
    }

    /// Reads and validates a TOML file.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let cfg: Config =
            toml::from_str(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every section.
    pub fn validate(&self) -> Result<(), Error> {
        self.autoencoder.validate()?;
        self.lstm.validate()?;
        self.baselines.poly.validate()?;
        if !(self.eval.steady_from_s >= 0.0 && self.eval.transient_to_s > 0.0) {
            return Err(Error::Config("eval: windows must be non-negative".into()));
        }
        if !(self.eval.onset_s >= 0.0 && self.eval.onset_s < self.eval.transient_to_s) {
            return Err(Error::Config(
                "eval: onset_s must be in [0, transient_to_s)".into(),
            ));
        }
        Ok(())
    }

    /// The configuration as TOML (all defaults spelled out).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_study_configuration_is_the_ablations_teacher_forcing() {
        let cfg: Config = toml::from_str(include_str!("../configs/study.toml")).unwrap();
        cfg.validate().unwrap();
        let teacher = crate::train::ablation::ablation_variants(&LstmConfig::default())
            .into_iter()
            .find(|v| v.name == "teacher-forcing")
            .unwrap();
        assert_eq!(cfg.lstm, teacher.lstm);
        // The study's early stopping of the autoencoder; everything else as by default.
        let study_ae = AeConfig {
            patience: 8,
            ..AeConfig::default()
        };
        assert_eq!(
            (cfg.autoencoder, cfg.eval, cfg.seed),
            (study_ae, EvalConfig::default(), 1)
        );
    }

    #[test]
    fn the_shipped_hysteretic_configuration_parses_with_play_everywhere() {
        let cfg: Config = toml::from_str(HYSTERETIC_TOML).unwrap();
        cfg.validate().unwrap();
        assert_eq!(cfg, Config::hysteretic());
        assert_eq!(cfg.lstm.streams_per_case, 1);
        // The default thresholds on 8 directions per bending plane.
        let play = PlayInputs {
            directions: 8,
            ..PlayInputs::default()
        };
        assert_eq!(cfg.lstm.play, Some(play));
        assert_eq!(cfg.lstm.play.as_ref().unwrap().fractions.len(), 8);
        // Decoder targets, as in the study suite.
        assert_eq!(cfg.lstm.targets, LatentTargets::Decoder);
        // The latent skip with the play outputs alone, starting from the map alone.
        let skip = cfg.lstm.skip.as_ref().unwrap();
        assert_eq!((skip.play_load_degree, skip.head_init), (Some(0), 0.0));
        assert_eq!(Config::default().lstm.skip, Some(SkipInputs::default()));
        // The static map with the same operators, entering alone.
        let poly = cfg.baselines.poly.play.as_ref().unwrap();
        assert_eq!((poly.directions, poly.load_degree), (8, Some(0)));
        // The study setup keeps the study's forcing: the scaled loads alone.
        let study: Config = toml::from_str(include_str!("../configs/study.toml")).unwrap();
        assert_eq!(study.lstm.play, None);
    }

    #[test]
    fn empty_play_fractions_are_refused() {
        let cfg: Config = toml::from_str("[lstm.play]\nfractions = []\n").unwrap();
        assert!(cfg
            .validate()
            .unwrap_err()
            .to_string()
            .contains("play.fractions"));
        let cfg: Config = toml::from_str("[lstm.play]\nfractions = [0.1, -1.0]\n").unwrap();
        assert!(cfg.validate().unwrap_err().to_string().contains("-1"));
    }

    #[test]
    fn the_skip_switch_reads_tables_and_flags_and_writes_back_what_it_read() {
        let read = |t: &str| toml::from_str::<Config>(t).map(|c| c.lstm.skip);
        assert_eq!(read("").unwrap(), Some(SkipInputs::default()));
        assert_eq!(read("[lstm]\nskip = false\n").unwrap(), None);
        assert_eq!(
            read("[lstm]\nskip = true\n").unwrap(),
            Some(SkipInputs::default())
        );
        let half = read("[lstm.skip]\nhead_init = 0.5\n").unwrap().unwrap();
        assert_eq!((half.head_init, half.degree), (0.5, 3));
        // A mistyped key is named, not swallowed by the switch.
        let e = read("[lstm.skip]\nhead_int = 0.5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("head_int"), "{e}");
        for skip in [None, Some(half)] {
            let mut cfg = Config::default();
            cfg.lstm.skip = skip;
            let back: Config = toml::from_str(&cfg.to_toml()).unwrap();
            assert_eq!(back, cfg);
            let json = serde_json::to_string(&cfg.lstm).unwrap();
            assert_eq!(serde_json::from_str::<LstmConfig>(&json).unwrap(), cfg.lstm);
        }
    }

    #[test]
    fn skip_ranges_are_checked() {
        let cfg: Config = toml::from_str("[lstm.skip]\n").unwrap();
        cfg.validate().unwrap();
        assert_eq!(cfg.lstm.skip, Some(SkipInputs::default()));
        for (text, word) in [
            ("degree = 4", "degree 4"),
            ("degree = 1\nplay_degree = 2", "play_degree"),
            ("ridge = -1.0", "ridge"),
            ("head_init = -0.5", "head_init"),
        ] {
            let cfg: Config = toml::from_str(&format!("[lstm.skip]\n{text}\n")).unwrap();
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.contains("lstm.skip") && e.contains(word), "{text}: {e}");
        }
    }

    #[test]
    fn onset_must_lie_inside_the_transient() {
        let mut cfg = Config::default();
        cfg.eval.onset_s = cfg.eval.transient_to_s;
        assert!(cfg.validate().unwrap_err().to_string().contains("onset_s"));
        cfg.eval.onset_s = -1.0;
        assert!(cfg.validate().is_err());
        cfg.eval.onset_s = 0.0;
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn play_directions_are_written_only_when_set() {
        // Left at 0 the key is not written, so a configuration from before the key existed
        // serialises (and fingerprints its checkpoints) as it did; set, it round-trips.
        let plain = PlayInputs::default();
        let text = toml::to_string(&plain).unwrap();
        assert!(!text.contains("directions"), "{text}");
        let mixed = PlayInputs {
            directions: 4,
            ..PlayInputs::default()
        };
        let text = toml::to_string(&mixed).unwrap();
        assert!(text.contains("directions = 4"), "{text}");
        assert_eq!(toml::from_str::<PlayInputs>(&text).unwrap(), mixed);
        assert_eq!(
            mixed.describe(),
            "8 play operators on each of 8 load combinations (4 per bending plane)"
        );
        assert_eq!(plain.describe(), "8 play operators per load channel");
        let poly = crate::baseline::PlayConfig::default();
        assert!(!toml::to_string(&poly).unwrap().contains("directions"));
    }
}

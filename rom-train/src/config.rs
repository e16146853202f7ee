//! The run configuration, read from TOML; every field has a documented default, so an empty
//! file (or none) is the study's setup plus this crate's free-run improvements.
//!
//! ```
//! let cfg: rom_train::Config = toml::from_str("seed = 7\n[lstm]\nepochs = 5\n").unwrap();
//! assert_eq!(cfg.seed, 7);
//! assert_eq!(cfg.lstm.epochs, 5);
//! assert_eq!(cfg.lstm.hidden, 45); // default
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::autoencoder::AeConfig;
use crate::sequence::LstmConfig;
use crate::Error;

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
    /// Autoencoder.
    pub autoencoder: AeConfig,
    /// LSTM.
    pub lstm: LstmConfig,
    /// Evaluation.
    pub eval: EvalConfig,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            seed: 1,
            autoencoder: AeConfig::default(),
            lstm: LstmConfig::default(),
            eval: EvalConfig::default(),
        }
    }
}

impl Config {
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

//! The FOM datasets the pipeline builds: which model, which cases trained on, which held out.
//!
//! A suite is a FOM model plus the twelve presets (`prod-13` held out), `generated` seeded
//! persistently exciting histories of fom-sim's `excite` kind (`gen-001` …, trained on) and,
//! unless switched off, fom-sim's five out-of-distribution presets (`ood-*`, held out, from
//! generator families never trained on). The held-out `prod-13` stays the first held-out
//! case, so it is the pipeline's headline case; the `ood-*` cases follow it.
//!
//! ```
//! use rom_train::data::suite::{Suite, SuiteSpec};
//!
//! let spec = SuiteSpec { suite: Suite::Hysteretic, generated: 2, ..SuiteSpec::default() };
//! let opts = spec.dataset_options("data");
//! assert_eq!(opts.cases.cases.len(), 12 + 2 + 5);
//! assert_eq!(opts.model.soil.unloading, fom_sim::model::Unloading::Masing);
//! let held_out: Vec<&str> =
//!     opts.cases.cases.iter().filter(|c| c.held_out).map(|c| c.name.as_str()).collect();
//! assert_eq!(held_out[0], "prod-13");
//! assert_eq!(held_out.len(), 6);
//! assert_eq!(SuiteSpec::of(Suite::Hysteretic).generated, 36);
//! assert_eq!(SuiteSpec::of(Suite::Study).generated, 36);
//! ```

use std::path::PathBuf;

use fom_sim::loads::excite::GENERATED_FIRST_SEED;
use fom_sim::loads::{generated_cases, ood_cases, presets};
use fom_sim::model::Unloading;
use fom_sim::{DatasetOptions, Model};

/// Ramp-in of the presets in the hysteretic suite (s): loads applied in full at t = 0 would
/// start every Masing loop from a shock.
pub const HYSTERETIC_RAMP_S: f64 = 20.0;

/// Default number of generated training histories of the study suite: 36 instead of 12 lowered
/// the ROM's error on `ood-sweep` (1.71 / 0.68 / 1.29 % → 0.29 / 0.29 / 0.20 %), `ood-steps`
/// and `ood-pink` on all three seeds measured and kept `prod-13` below the static map; 24 gave
/// the sweep 0.11–0.46 % (rom-train/README.md, "How many generated histories: the study
/// suite").
pub const DEFAULT_GENERATED: usize = 36;

/// Default number of generated training histories of the hysteretic suite: on Masing soil 36
/// histories instead of 12 (the suite's configuration, seeds 1 and 2) lowered the ROM's error
/// on `prod-13`, `ood-sweep` and `ood-bimodal` for both seeds, and on four of the six held-out
/// cases or more for each (rom-train/README.md, "Memory: the hysteretic suite").
pub const HYSTERETIC_GENERATED: usize = 36;

/// Default duration of each generated history (s).
pub const DEFAULT_GENERATED_DURATION_S: f64 = 250.0;

/// The FOM model and preset variant of a suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// The default model (nonlinear-elastic p-y springs, as in the study), presets as they are.
    Study,
    /// The default model with Masing unloading (hysteretic soil), the presets ramped in over
    /// [`HYSTERETIC_RAMP_S`].
    Hysteretic,
}

impl Suite {
    /// The suite's name in reports (`study`, `hysteretic`).
    pub fn name(self) -> &'static str {
        match self {
            Suite::Study => "study",
            Suite::Hysteretic => "hysteretic",
        }
    }

    /// The suite's default number of generated training histories ([`DEFAULT_GENERATED`],
    /// [`HYSTERETIC_GENERATED`]).
    pub fn default_generated(self) -> usize {
        match self {
            Suite::Study => DEFAULT_GENERATED,
            Suite::Hysteretic => HYSTERETIC_GENERATED,
        }
    }
}

/// What a suite's dataset holds.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteSpec {
    /// Model and preset variant.
    pub suite: Suite,
    /// Generated training histories (0: the twelve presets alone).
    pub generated: usize,
    /// Duration of each generated history (s).
    pub generated_duration_s: f64,
    /// Add the five out-of-distribution presets as held-out cases.
    pub ood: bool,
}

impl Default for SuiteSpec {
    fn default() -> Self {
        Self {
            suite: Suite::Study,
            generated: DEFAULT_GENERATED,
            generated_duration_s: DEFAULT_GENERATED_DURATION_S,
            ood: true,
        }
    }
}

impl SuiteSpec {
    /// The default dataset of `suite`: its default number of generated histories
    /// ([`Suite::default_generated`]), the default duration, the out-of-distribution presets.
    pub fn of(suite: Suite) -> Self {
        Self {
            suite,
            generated: suite.default_generated(),
            ..Self::default()
        }
    }

    /// fom-sim's dataset options for this suite into `out` (all cores, unsharded, progress
    /// bar: change the fields for other choices).
    pub fn dataset_options(&self, out: impl Into<PathBuf>) -> DatasetOptions {
        let mut cases = presets();
        let mut model = Model::default();
        if self.suite == Suite::Hysteretic {
            model.soil.unloading = Unloading::Masing;
            for c in &mut cases.cases {
                c.params.ramp = HYSTERETIC_RAMP_S;
            }
        }
        cases.cases.extend(generated_cases(
            self.generated,
            self.generated_duration_s,
            GENERATED_FIRST_SEED,
        ));
        if self.ood {
            cases.cases.extend(ood_cases());
        }
        DatasetOptions {
            cases,
            model,
            ..DatasetOptions::new(out)
        }
    }

    /// The suite in words, for the report.
    pub fn describe(&self) -> String {
        let model = match self.suite {
            Suite::Study => "default model (nonlinear-elastic p-y springs)".to_string(),
            Suite::Hysteretic => format!(
                "default model with Masing unloading (hysteretic soil), presets ramped in over {} s",
                HYSTERETIC_RAMP_S
            ),
        };
        format!(
            "suite `{}`: {model}; 12 presets + {} generated histories of {} s{}",
            self.suite.name(),
            self.generated,
            self.generated_duration_s,
            if self.ood {
                " + 5 out-of-distribution presets (held out)"
            } else {
                ""
            }
        )
    }
}

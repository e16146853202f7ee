//! The schema of `metrics.json`: everything a pipeline run measured, in one place. The
//! Markdown report and the headline are written from it; a new result (a baseline model, a
//! second held-out suite) is a field here first.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::evaluate::score::CaseEval;
use crate::evaluate::windows::WindowNmse;
use crate::train::fit::TrainSummary;

/// Result of one ablation variant on the held-out cases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantResult {
    /// Variant name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// Free-run NMSE on the held-out case.
    pub rom: WindowNmse,
    /// Training wall time (s).
    pub lstm_seconds: f64,
    /// Training on-CPU time (s).
    pub lstm_cpu_seconds: f64,
    /// Best epoch (0-based).
    pub best_epoch: usize,
    /// Free-run NMSE on the other held-out cases (the out-of-distribution set), in the order
    /// of [`Metrics::other_held_out`].
    #[serde(default)]
    pub other_held_out: Vec<CaseNmse>,
}

/// A model's free-run NMSE on one named case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseNmse {
    /// Case name.
    pub case: String,
    /// NMSE in the three windows.
    pub nmse: WindowNmse,
}

/// A precision whose model file was not written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NotExported {
    /// `int8`, `fixed16`, … ([`crate::export::precision_name`]).
    pub precision: String,
    /// Why, as the encoder says it.
    pub reason: String,
}

/// The embedded engine on the held-out cases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmbeddedResult {
    /// `f32`, `int8`, `fixed16` or `fixed8` ([`crate::export::precision_name`]).
    pub precision: String,
    /// File size (bytes).
    pub bytes: usize,
    /// NMSE against the FOM.
    pub rom: WindowNmse,
    /// Largest |embedded − host| over all DOFs and steps (m).
    pub max_abs_diff_vs_host_m: f64,
    /// Wall time for the whole held-out history (s).
    pub predict_seconds: f64,
    /// The same, on-CPU time (s).
    pub predict_cpu_seconds: f64,
    /// NMSE against the FOM on the other held-out cases (the out-of-distribution set), in
    /// the order of [`Metrics::other_held_out`].
    #[serde(default)]
    pub other_held_out: Vec<CaseNmse>,
}

/// Everything the pipeline measured (`metrics.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Where the data came from.
    pub data_source: String,
    /// Training case names.
    pub train_cases: Vec<String>,
    /// The main model on the held-out case (host, f64), with the baselines beside it.
    pub held_out: CaseEval,
    /// The other held-out cases (the out-of-distribution presets when the dataset has them),
    /// scored like [`Metrics::held_out`].
    #[serde(default)]
    pub other_held_out: Vec<CaseEval>,
    /// Wall time of fitting every baseline on the training cases (s).
    #[serde(default)]
    pub baselines_seconds: f64,
    /// The exported model files run by rom-infer.
    pub embedded: Vec<EmbeddedResult>,
    /// Precisions rom-infer cannot write this model in, with its reason (e.g. weights beyond
    /// every fixed-point row exponent); no file is written.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub not_exported: Vec<NotExported>,
    /// Training histories and times.
    pub training: TrainSummary,
    /// Ablation of the free-run measures.
    pub ablation: Vec<VariantResult>,
    /// Configuration used.
    pub config: Config,
    /// FOM wall time for the held-out case, when known (s).
    pub fom_seconds: Option<f64>,
    /// Wall time of the whole pipeline (s).
    pub pipeline_seconds: f64,
    /// The model's DOF names, in the order of every per-DOF figure (empty in a
    /// `metrics.json` written before they were recorded).
    #[serde(default)]
    pub dof_names: Vec<String>,
    /// True when the model adds the quasi-static inertia correction from the dataset's FOM
    /// model (`inertia` in the configuration; false in a `metrics.json` written before it).
    #[serde(default)]
    pub inertia_correction: bool,
}

//! rom-train's pipeline end to end through its library: training, checkpoints, datasets and
//! the whole job on small synthetic and fom-sim data. One integration binary; each file is
//! one kind of check.

mod baselines;
mod datasets;
mod end_to_end;
mod play;
mod training;

use rom_train::baseline::BaselineConfig;
use rom_train::data::synthetic::{self, SyntheticSpec};
use rom_train::pipeline::Options;
use rom_train::{AeConfig, Config, Dataset, EvalConfig, LstmConfig, Progress};

/// A dataset and configuration small enough for a test run of a few seconds.
pub fn small() -> (Dataset, Config) {
    let spec = SyntheticSpec {
        nodes: 6,
        cases: 4,
        duration_s: 80.0,
        dt_s: 0.02,
    };
    small_with(spec, 12, 16)
}

/// [`small`] with the given data size and layer widths.
pub fn small_with(spec: SyntheticSpec, ae_hidden: usize, lstm_hidden: usize) -> (Dataset, Config) {
    let cfg = Config {
        seed: 3,
        inertia: rom_train::config::InertiaMode::Auto,
        autoencoder: AeConfig {
            hidden: ae_hidden,
            epochs: 25,
            batch_size: 64,
            stride: 1,
            patience: 25,
            ..AeConfig::default()
        },
        lstm: LstmConfig {
            hidden: lstm_hidden,
            epochs: 12,
            window: 50,
            rollout_ramp_epochs: 4,
            ..LstmConfig::default()
        },
        eval: EvalConfig {
            steady_from_s: 20.0,
            transient_to_s: 10.0,
            onset_s: 1.0,
            plot_window_s: 10.0,
        },
        baselines: BaselineConfig::default(),
    };
    (synthetic::dataset(&spec, 11), cfg)
}

/// Pipeline options for the tests: no ablation, no progress bars.
pub fn quiet_options() -> Options {
    Options {
        ablation: false,
        progress: Progress::Hide,
        data_source: "test".into(),
        fom_seconds: None,
    }
}

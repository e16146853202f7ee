//! The free-run ablation: the LSTM stage's variants, from the study's pure teacher forcing
//! to this crate's default, each trained on the same autoencoder to show what each free-run
//! measure buys.

use serde::{Deserialize, Serialize};

use crate::config::LstmConfig;

/// A variant of the LSTM stage trained on the same autoencoder, to show what each free-run
/// measure buys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Short name.
    pub name: String,
    /// What differs from the main configuration.
    pub description: String,
    /// Its LSTM configuration.
    pub lstm: LstmConfig,
}

/// The study's setup and one step towards ours, derived from `base`.
pub fn ablation_variants(base: &LstmConfig) -> Vec<Variant> {
    let teacher = LstmConfig {
        feedback_noise: 0.0,
        rollout_probability: 0.0,
        ..base.clone()
    };
    let noise = LstmConfig {
        rollout_probability: 0.0,
        ..base.clone()
    };
    let half = LstmConfig {
        rollout_probability: 0.5,
        ..base.clone()
    };
    let mut v = vec![
        Variant {
            name: "teacher-forcing".into(),
            description: "study: pure teacher forcing, no noise, no own-prediction feeds".into(),
            lstm: teacher,
        },
        Variant {
            name: "noise".into(),
            description: format!(
                "teacher forcing + N(0, {}²) noise on the fed latent",
                base.feedback_noise
            ),
            lstm: noise,
        },
    ];
    if base.rollout_probability != 0.5 {
        v.push(Variant {
            name: "sampling-0.5".into(),
            description: "noise + scheduled sampling to p = 0.5".into(),
            lstm: half,
        });
    }
    v
}

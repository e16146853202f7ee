//! The free-run ablation: the LSTM stage's variants, from the study's pure teacher forcing
//! to this crate's default, each trained on the same autoencoder to show what each free-run
//! measure buys.

use serde::{Deserialize, Serialize};

use crate::config::{LatentTargets, LstmConfig};

/// Streams per case of the `before` and `teacher-forcing` variants: three streams per case, the
/// earlier default, two of which start mid-history from a zero state.
pub const BEFORE_STREAMS: usize = 3;

/// Final own-prediction probability of the `before` variant and the rows built on it: the
/// scheduled sampling this crate used before whole-history rollouts, each window restarted
/// from the true latent (`restart_from_truth`), so a rollout spans one window at most.
pub const WINDOWED_ROLLOUT: f64 = 0.9;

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

/// The study's setup and the steps towards `base`, each a variant unless it is `base`
/// itself: the study's pure teacher forcing (`configs/study.toml`), this crate's free-run
/// training on the loads alone with three streams per case (`before`), then with play-operator
/// inputs (`play`), with one stream per case (`stream`), with both (`play+stream`), and the
/// last of `stream` / `play+stream` that matches `base`'s play inputs with the latent skip
/// (`stream+skip` / `play+stream+skip`; `base`'s skip settings, or the defaults), and, when
/// `base` trains on the decoder's latents, `base` on the encoder's (`encoder-targets`; the
/// study's setup always uses the encoder's, the other variants `base`'s targets). `before` and
/// the rows built on it roll out within windows restarted from the truth
/// ([`WINDOWED_ROLLOUT`]), so where `base` rolls out along whole histories, `base` is the row
/// that shows what that buys. Every
/// variant trains for the default epochs and patience, so where `base` trains longer, `base`
/// itself is the row that shows what the extra epochs buy.
pub fn ablation_variants(base: &LstmConfig) -> Vec<Variant> {
    let defaults = LstmConfig::default();
    let play = base
        .play
        .clone()
        .or_else(|| Some(crate::config::PlayInputs::default()));
    let play_text = play.as_ref().map_or_else(String::new, |p| p.describe());
    let skip = base
        .skip
        .clone()
        .or_else(|| Some(crate::config::SkipInputs::default()));
    let before = LstmConfig {
        play: None,
        skip: None,
        streams_per_case: BEFORE_STREAMS,
        rollout_probability: WINDOWED_ROLLOUT,
        restart_from_truth: true,
        epochs: defaults.epochs,
        patience: defaults.patience,
        ..base.clone()
    };
    // Nothing rolls out under teacher forcing, so `restart_from_truth` changes nothing there;
    // it keeps the default's value, which makes this row `configs/study.toml`.
    let teacher = LstmConfig {
        feedback_noise: 0.0,
        rollout_probability: 0.0,
        restart_from_truth: defaults.restart_from_truth,
        targets: LatentTargets::Encoder,
        target_anchor: 0.0,
        ..before.clone()
    };
    let encoder_targets = LstmConfig {
        targets: LatentTargets::Encoder,
        target_anchor: 0.0,
        ..base.clone()
    };
    let with_play = LstmConfig {
        play: play.clone(),
        ..before.clone()
    };
    let stream = LstmConfig {
        streams_per_case: 1,
        ..before.clone()
    };
    let both = LstmConfig {
        play,
        ..stream.clone()
    };
    let (skip_name, skip_of) = if base.play.is_some() {
        ("play+stream+skip", &both)
    } else {
        ("stream+skip", &stream)
    };
    let with_skip = LstmConfig {
        skip,
        ..skip_of.clone()
    };
    let mut candidates = vec![
        (
            "teacher-forcing",
            "study: pure teacher forcing, no noise, no own-prediction feeds, loads alone, \
             3 streams per case, the encoder's latents as targets"
                .to_string(),
            teacher,
        ),
        (
            "before",
            format!(
                "noise {} + scheduled sampling to p = {WINDOWED_ROLLOUT} within windows \
                 restarted from the truth, loads alone, {} streams per case",
                base.feedback_noise, BEFORE_STREAMS
            ),
            before,
        ),
        ("play", format!("before + {play_text} as inputs"), with_play),
        (
            "stream",
            "before + one stream per case (state along the whole history)".to_string(),
            stream,
        ),
        (
            "play+stream",
            format!("before + {play_text} + one stream per case"),
            both,
        ),
        (
            skip_name,
            format!(
                "{} + the latent skip (a static polynomial map of the forcing added to the \
                 head, fitted first)",
                if base.play.is_some() {
                    "play+stream"
                } else {
                    "stream"
                }
            ),
            with_skip,
        ),
    ];
    if base.targets == LatentTargets::Decoder {
        candidates.push((
            "encoder-targets",
            "this run's configuration with the encoder's latents as the LSTM's targets".into(),
            encoder_targets,
        ));
    }
    candidates
        .into_iter()
        .filter(|(_, _, l)| l != base)
        .map(|(name, description, lstm)| Variant {
            name: name.into(),
            description,
            lstm,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_base_is_never_its_own_variant_and_the_study_row_is_always_there() {
        let d = LstmConfig::default();
        let names = |b: &LstmConfig| -> Vec<String> {
            ablation_variants(b).into_iter().map(|v| v.name).collect()
        };
        // The default is `stream+skip` on the decoder's latents rolled out along whole
        // histories: `stream+skip` (windows restarted from the truth) is a row of its own, and
        // so is the default on the encoder's latents.
        assert_eq!(
            names(&d),
            [
                "teacher-forcing",
                "before",
                "play",
                "stream",
                "play+stream",
                "stream+skip",
                "encoder-targets"
            ]
        );
        let windowed = ablation_variants(&d)
            .into_iter()
            .find(|v| v.name == "stream+skip")
            .unwrap()
            .lstm;
        assert_eq!(
            LstmConfig {
                rollout_probability: WINDOWED_ROLLOUT,
                restart_from_truth: true,
                ..d.clone()
            },
            windowed
        );
        for v in ablation_variants(&d) {
            let want = if ["teacher-forcing", "encoder-targets"].contains(&v.name.as_str()) {
                LatentTargets::Encoder
            } else {
                d.targets
            };
            assert_eq!(v.lstm.targets, want, "{}", v.name);
        }
        let no_skip = LstmConfig {
            skip: None,
            targets: LatentTargets::Encoder,
            ..d.clone()
        };
        // Without the skip, `stream` differs from it only in rolling out within windows.
        assert_eq!(
            names(&no_skip),
            [
                "teacher-forcing",
                "before",
                "play",
                "stream",
                "play+stream",
                "stream+skip"
            ]
        );
        let hyst = crate::config::Config::hysteretic().lstm;
        // The training-measure rows; the `encoder-targets` row (present when the suite trains
        // on decoder targets) is the suite's own configuration with the other targets.
        let (targets_row, hyst_variants): (Vec<Variant>, Vec<Variant>) = ablation_variants(&hyst)
            .into_iter()
            .partition(|v| v.name == "encoder-targets");
        assert_eq!(
            targets_row.first().map(|v| &v.lstm),
            (hyst.targets == LatentTargets::Decoder)
                .then(|| LstmConfig {
                    targets: LatentTargets::Encoder,
                    target_anchor: 0.0,
                    ..hyst.clone()
                })
                .as_ref()
        );
        let hyst_names: Vec<&str> = hyst_variants.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            &hyst_names[..5],
            ["teacher-forcing", "before", "play", "stream", "play+stream"]
        );
        // Only the skip's own row differs from the study's setup in the skip.
        for v in &hyst_variants {
            assert_eq!(
                v.lstm.skip.is_some(),
                v.name.ends_with("+skip"),
                "{}",
                v.name
            );
        }
        for v in &hyst_variants {
            assert_ne!(v.lstm, hyst);
            assert_eq!((v.lstm.epochs, v.lstm.patience), (d.epochs, d.patience));
        }
        // The hysteretic configuration has the skip: its last row is that configuration at
        // the default epochs and patience, rolled out within windows restarted from the truth.
        assert!(hyst.skip.is_some());
        assert_eq!(hyst_names.last().unwrap(), &"play+stream+skip");
        let last = hyst_variants.last().unwrap().lstm.clone();
        assert_eq!(
            (last.rollout_probability, last.restart_from_truth),
            (WINDOWED_ROLLOUT, true)
        );
        assert_eq!(
            LstmConfig {
                epochs: hyst.epochs,
                patience: hyst.patience,
                rollout_probability: hyst.rollout_probability,
                restart_from_truth: hyst.restart_from_truth,
                ..last
            },
            hyst
        );
    }
}

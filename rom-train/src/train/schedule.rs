//! The schedules of training: the step size's cosine decay (both stages) and the ramp of the
//! probability that an LSTM step is fed the model's own prediction (scheduled sampling).

use crate::config::LstmConfig;

/// Cosine decay from `lr` at epoch 0 to `lr · final_factor` at epoch `epochs − 1`.
pub fn cosine_lr(lr: f64, final_factor: f64, epoch: usize, epochs: usize) -> f64 {
    let p = if epochs <= 1 {
        0.0
    } else {
        epoch as f64 / (epochs - 1) as f64
    };
    let f = final_factor + (1.0 - final_factor) * 0.5 * (1.0 + (std::f64::consts::PI * p).cos());
    lr * f
}

/// Probability that a step of epoch `epoch` (0-based) is fed the model's own prediction:
/// linear from `rollout_probability / rollout_ramp_epochs` at epoch 0 to
/// `rollout_probability` at epoch `rollout_ramp_epochs − 1` and after (at once without a
/// ramp).
pub fn rollout_probability(cfg: &LstmConfig, epoch: usize) -> f64 {
    if cfg.rollout_ramp_epochs == 0 {
        cfg.rollout_probability
    } else {
        cfg.rollout_probability * ((epoch + 1) as f64 / cfg.rollout_ramp_epochs as f64).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_runs_from_lr_to_its_final_fraction() {
        // Closed form at both ends and the midpoint (cos(π/2) = 0: halfway between).
        let (lr, f) = (4e-3, 0.03);
        assert_eq!(cosine_lr(lr, f, 0, 11), lr);
        assert!((cosine_lr(lr, f, 10, 11) - lr * f).abs() < 1e-18);
        assert!((cosine_lr(lr, f, 5, 11) - lr * (f + (1.0 - f) * 0.5)).abs() < 1e-15);
        assert_eq!(cosine_lr(lr, f, 0, 1), lr);
    }

    #[test]
    fn sampling_ramps_linearly_then_holds() {
        let cfg = LstmConfig {
            rollout_probability: 0.9,
            rollout_ramp_epochs: 10,
            ..LstmConfig::default()
        };
        assert!((rollout_probability(&cfg, 0) - 0.09).abs() < 1e-15);
        assert!((rollout_probability(&cfg, 4) - 0.45).abs() < 1e-15);
        assert_eq!(rollout_probability(&cfg, 9), 0.9);
        assert_eq!(rollout_probability(&cfg, 25), 0.9);
        let now = LstmConfig {
            rollout_ramp_epochs: 0,
            ..cfg
        };
        assert_eq!(rollout_probability(&now, 0), 0.9);
    }
}

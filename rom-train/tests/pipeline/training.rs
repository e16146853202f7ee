//! Training runs: resume from checkpoints, refusal of foreign checkpoints, divergence.

use rom_train::train::autoencoder::{self as ae_stage, AeState};
use rom_train::train::checkpoint;
use rom_train::{fit, AeConfig, Checkpoints, Error, Progress, Scaling};

use crate::small;

#[test]
fn checkpoints_resume_and_refuse_other_runs() {
    // Epoch-level resume is checked in autoencoder::tests and sequence::tests; here the
    // run level: a finished run's checkpoints reload to the same model (training is
    // skipped), and checkpoints of another configuration are refused.
    let (ds, mut cfg) = small();
    cfg.autoencoder.epochs = 4;
    cfg.lstm.epochs = 2;
    let full = fit(&cfg, &ds.train, None, &Checkpoints::Off, Progress::Hide).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = Checkpoints::In(dir.path().to_path_buf());
    let first = fit(&cfg, &ds.train, None, &ckpt, Progress::Hide).unwrap();
    let again = fit(&cfg, &ds.train, None, &ckpt, Progress::Hide).unwrap();
    assert_eq!(first.rom, full.rom);
    assert_eq!(again.rom, full.rom);
    let mut other = cfg.clone();
    other.autoencoder.lr *= 2.0;
    let err = fit(&other, &ds.train, None, &ckpt, Progress::Hide).unwrap_err();
    assert!(err.to_string().contains("another configuration"), "{err}");
}

#[test]
fn a_diverging_training_stops_and_keeps_the_last_good_checkpoint() {
    let (ds, cfg) = small();
    let x = ds.train[0].response.clone();
    let x = Scaling::fit(&[&x]).normalise(&x);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ae.ckpt.json");
    let ae = AeConfig {
        epochs: 2,
        ..cfg.autoencoder.clone()
    };
    let mut state = AeState::new(&ae, x.rows(), 1);
    let mut save = |s: &AeState| checkpoint::save(&path, "fp", s);
    ae_stage::train(&ae, 1, &x, &mut state, &mut save).unwrap();
    let good = state.clone();
    // An absurd step size: the weights overflow within two batches.
    let bad = AeConfig {
        epochs: 4,
        lr: 1e200,
        ..ae.clone()
    };
    state.done = false;
    let err = ae_stage::train(&bad, 1, &x, &mut state, &mut save).unwrap_err();
    assert!(matches!(err, Error::Diverged(_)), "{err}");
    assert!(
        err.to_string().contains("last good state is epoch 2"),
        "{err}"
    );
    let kept: AeState = checkpoint::load(&path, "fp").unwrap().unwrap();
    assert_eq!(kept, good);
    // The in-memory state is left at the last good epoch too.
    assert_eq!(
        (&state.model, &state.adam, state.epoch),
        (&good.model, &good.adam, good.epoch)
    );
}

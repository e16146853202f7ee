//! Leave-one-out over fom-sim's twelve load presets for the ROM itself: for each preset in
//! turn, the whole model (autoencoder + LSTM, the same configuration and seed) is retrained
//! without it and scored on it, beside the baselines fitted on the same cases.
//!
//! A job wiring the stages, like [`crate::pipeline`]: the training pool and the baselines'
//! fits are [`crate::baseline::loo`]'s ([`pool`], [`fold_training`], [`fit_fold`]), the
//! training is [`fit`], the scoring [`evaluate`] with the `[eval]` windows, the files
//! [`crate::report::loo`]'s schema. Each fold works in its own directory
//! `OUT/folds/<preset>/` (`checkpoints/`, `model-host.json`, `fold.json`), so a killed run
//! resumes: a fold whose `fold.json` exists under the same fingerprint is reused, an
//! unfinished one resumes from its checkpoints, and a fold on disk for another configuration
//! or dataset is refused before any training.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use sha2::{Digest, Sha256};

use crate::baseline::loo::{fit_fold, fold_cases, fold_training, pool};
use crate::config::Config;
use crate::data::case::Case;
use crate::data::dataset::Dataset;
use crate::error::Error;
use crate::evaluate::score::evaluate;
use crate::io::write_atomic;
use crate::model::inertia::Inertia;
use crate::report::loo::{markdown, summarise, FoldCost, LooReport, RomFold, LOO_FORMAT};
use crate::timing::Stopwatch;
use crate::train::fit::{fit, Checkpoints};
use crate::train::progress::Progress;

/// File names inside the output directory.
pub mod files {
    /// Every finished fold and the summary (JSON).
    pub const JSON: &str = "loo.json";
    /// The table (Markdown).
    pub const MARKDOWN: &str = "loo.md";
    /// The folder holding one directory per fold.
    pub const FOLDS: &str = "folds";
    /// A fold's result, written when the fold is finished.
    pub const FOLD: &str = "fold.json";
    /// A fold's training checkpoints.
    pub const CHECKPOINTS: &str = "checkpoints";
    /// A fold's trained model.
    pub const HOST: &str = "model-host.json";
}

/// What the run reports while it works.
#[derive(Clone, Copy, Debug)]
pub enum Event<'a> {
    /// A fold found finished on disk under the same fingerprint: not retrained.
    Skipped {
        /// The left-out preset.
        case: &'a str,
        /// Its `fold.json`.
        path: &'a Path,
    },
    /// A fold starts training (`resuming`: from checkpoints a previous run left).
    Started {
        /// The left-out preset.
        case: &'a str,
        /// Number of training cases.
        train_cases: usize,
        /// Whether the fold's checkpoint directory existed.
        resuming: bool,
    },
    /// A fold is finished and written.
    Finished {
        /// Its result.
        fold: &'a RomFold,
        /// Folds finished so far, skipped ones included.
        done: usize,
        /// Folds requested.
        total: usize,
    },
}

/// Options of [`run`].
#[derive(Clone, Debug)]
pub struct Options {
    /// The presets to leave out, in this order (`None`: every preset in the dataset).
    pub folds: Option<Vec<String>>,
    /// Folds trained at the same time, one thread each (at least 1).
    pub jobs: usize,
    /// Progress bars of the training stages (hidden when `jobs > 1`, where they would
    /// overwrite each other).
    pub progress: Progress,
    /// Description of the data for the report.
    pub data_source: String,
}

/// The names of fom-sim's presets that are cases of `ds`, in fom-sim's order.
pub fn presets_in(ds: &Dataset) -> Vec<String> {
    fom_sim::loads::presets()
        .cases
        .into_iter()
        .map(|c| c.name)
        .filter(|n| ds.train.iter().chain(&ds.test).any(|c| &c.name == n))
        .collect()
}

/// SHA-256 of a case: name, sample period, DOF names, loads and response, every value.
fn case_digest(c: &Case) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(c.name.as_bytes());
    h.update([0]);
    h.update(c.dt.to_le_bytes());
    for d in &c.dof_names {
        h.update(d.as_bytes());
        h.update([0]);
    }
    for t in [&c.loads, &c.response] {
        h.update((t.rows() as u64).to_le_bytes());
        h.update((t.cols() as u64).to_le_bytes());
        for v in t.data() {
            h.update(v.to_le_bytes());
        }
    }
    h.finalize().into()
}

/// The fingerprint of a fold: format tag, configuration, left-out case, training cases.
fn fold_fingerprint(config_toml: &str, left_out: [u8; 32], train: &[[u8; 32]]) -> String {
    let mut h = Sha256::new();
    h.update(LOO_FORMAT.as_bytes());
    h.update([0]);
    h.update(config_toml.as_bytes());
    h.update([0]);
    h.update(left_out);
    for d in train {
        h.update(d);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Reads a fold's `fold.json`.
fn read_fold(path: &Path) -> Result<RomFold, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let f: RomFold = serde_json::from_str(&text)
        .map_err(|e| Error::Model(format!("{}: {e}", path.display())))?;
    if f.format != LOO_FORMAT {
        return Err(Error::Model(format!(
            "{}: format `{}`, expected `{LOO_FORMAT}`",
            path.display(),
            f.format
        )));
    }
    Ok(f)
}

/// A fold to run: its case, training set, fingerprint and directory.
struct Plan<'a> {
    case: &'a Case,
    train: Vec<Case>,
    fingerprint: String,
    dir: PathBuf,
}

/// The folds requested by `opts`, checked against the presets of `ds`.
fn requested(ds: &Dataset, opts: &Options) -> Result<(Vec<String>, Vec<String>), Error> {
    let presets = presets_in(ds);
    if presets.is_empty() {
        return Err(Error::Data(
            "leave-one-out: the dataset holds none of fom-sim's presets (prod-05 … storm-50y)"
                .into(),
        ));
    }
    let folds = match &opts.folds {
        None => presets.clone(),
        Some(names) => {
            if names.is_empty() {
                return Err(Error::Data("leave-one-out: no folds given".into()));
            }
            for (i, n) in names.iter().enumerate() {
                if !presets.contains(n) {
                    return Err(Error::Data(format!(
                        "leave-one-out: unknown fold `{n}`; the folds are the presets in the \
                         dataset: {}",
                        presets.join(", ")
                    )));
                }
                if names[..i].contains(n) {
                    return Err(Error::Data(format!(
                        "leave-one-out: fold `{n}` given twice"
                    )));
                }
            }
            names.clone()
        }
    };
    Ok((presets, folds))
}

/// Leave-one-out over the presets of `ds` for the ROM and the baselines, into `out`
/// (`loo.json`, `loo.md`, `folds/<preset>/`). `loo.json` and `loo.md` are rewritten after
/// every fold with the folds finished so far. Returns the report of every requested fold.
///
/// The training pool is every training case of `ds` and every held-out preset
/// ([`pool`] over all presets in the dataset, whichever folds are requested); a fold trains on
/// the pool without its preset. Held-out cases that are not presets (the `ood-*` set) are
/// never trained on.
///
/// # Errors
/// Bad configuration or data, an unknown or repeated fold name, a case too short for the
/// windows, a fold on disk with another fingerprint (named, with what to do), a training or
/// fitting failure, an I/O error.
pub fn run(
    cfg: &Config,
    ds: &Dataset,
    out: &Path,
    opts: &Options,
    on_event: &(dyn Fn(Event<'_>) + Sync),
) -> Result<LooReport, Error> {
    cfg.validate()?;
    ds.validate()?;
    let (presets, folds) = requested(ds, opts)?;
    let preset_refs: Vec<&str> = presets.iter().map(String::as_str).collect();
    let fold_refs: Vec<&str> = folds.iter().map(String::as_str).collect();
    let cases = fold_cases(ds, &fold_refs, &cfg.eval)?;
    let pool = pool(ds, &preset_refs);
    let config_toml = cfg.to_toml();
    let inertia = Inertia::for_data(cfg.inertia, ds.model.as_ref(), &ds.train[0].dof_names)?;
    // `inertia = "auto"` resolves by the data: a fold trained with the correction is not one
    // trained without it.
    let fold_config = match &inertia {
        Some(_) => format!("{config_toml}\n# inertia correction from the dataset's FOM model\n"),
        None => config_toml.clone(),
    };
    let digests: Vec<(&str, [u8; 32])> = pool
        .iter()
        .map(|c| (c.name.as_str(), case_digest(c)))
        .collect();
    let digest = |name: &str| digests.iter().find(|d| d.0 == name).map(|d| d.1);

    // Every fold is planned and every finished one checked before anything trains.
    let mut results: Vec<Option<RomFold>> = vec![None; cases.len()];
    let mut plans = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let train = fold_training(&pool, &case.name);
        let train_digests: Vec<[u8; 32]> = train.iter().filter_map(|c| digest(&c.name)).collect();
        let left = digest(&case.name).unwrap_or_else(|| case_digest(case));
        let fingerprint = fold_fingerprint(&fold_config, left, &train_digests);
        let dir = out.join(files::FOLDS).join(&case.name);
        let path = dir.join(files::FOLD);
        if path.exists() {
            let done = read_fold(&path)?;
            if done.fingerprint != fingerprint || done.case != case.name {
                return Err(Error::Model(format!(
                    "{} was computed for another configuration or dataset; delete {} or \
                     choose another output directory",
                    path.display(),
                    dir.display()
                )));
            }
            on_event(Event::Skipped {
                case: &case.name,
                path: &path,
            });
            results[i] = Some(done);
        } else {
            plans.push((
                i,
                Plan {
                    case,
                    train,
                    fingerprint,
                    dir,
                },
            ));
        }
    }
    let total = cases.len();
    let report = |results: &[Option<RomFold>]| -> LooReport {
        let done: Vec<RomFold> = results.iter().flatten().cloned().collect();
        LooReport {
            format: LOO_FORMAT.into(),
            data_source: opts.data_source.clone(),
            config: config_toml.clone(),
            requested: folds.clone(),
            summary: summarise(&done),
            folds: done,
        }
    };
    let write_report = |r: &LooReport| -> Result<(), Error> {
        let text = serde_json::to_string_pretty(r).map_err(|e| Error::Model(e.to_string()))?;
        write_atomic(&out.join(files::JSON), text.as_bytes())?;
        write_atomic(&out.join(files::MARKDOWN), markdown(r).as_bytes())
    };
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    write_report(&report(&results))?;

    let progress = if opts.jobs > 1 {
        Progress::Hide
    } else {
        opts.progress
    };
    let shared = Mutex::new(results);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let first_error: Mutex<Option<Error>> = Mutex::new(None);
    let worker = || {
        while !failed.load(Ordering::SeqCst) {
            let k = next.fetch_add(1, Ordering::SeqCst);
            let Some((i, plan)) = plans.get(k) else {
                break;
            };
            let outcome =
                run_fold(cfg, plan, inertia.as_ref(), progress, on_event).and_then(|fold| {
                    let mut results = shared.lock().unwrap_or_else(|e| e.into_inner());
                    results[*i] = Some(fold);
                    let r = report(&results);
                    write_report(&r)?;
                    if let Some(f) = &results[*i] {
                        on_event(Event::Finished {
                            fold: f,
                            done: r.folds.len(),
                            total,
                        });
                    }
                    Ok(())
                });
            if let Err(e) = outcome {
                failed.store(true, Ordering::SeqCst);
                first_error
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get_or_insert(e);
            }
        }
    };
    std::thread::scope(|s| {
        for _ in 1..opts.jobs.clamp(1, plans.len().max(1)) {
            s.spawn(worker);
        }
        worker();
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let results = shared.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(report(&results))
}

/// Trains one fold (resuming from its checkpoints), fits its baselines, scores the left-out
/// case and writes `fold.json` and the fold's model.
fn run_fold(
    cfg: &Config,
    plan: &Plan<'_>,
    inertia: Option<&Inertia>,
    progress: Progress,
    on_event: &(dyn Fn(Event<'_>) + Sync),
) -> Result<RomFold, Error> {
    let t = Stopwatch::start();
    let ckpt = plan.dir.join(files::CHECKPOINTS);
    on_event(Event::Started {
        case: &plan.case.name,
        train_cases: plan.train.len(),
        resuming: ckpt.exists(),
    });
    let fitted = fit(cfg, &plan.train, inertia, &Checkpoints::In(ckpt), progress)?;
    fitted.rom.save(&plan.dir.join(files::HOST))?;
    let baselines = fit_fold(&plan.train, plan.case, &cfg.baselines, &cfg.eval)?;
    let mut eval = evaluate(&fitted.rom, &[], plan.case, &cfg.eval)?.scores;
    eval.baselines = baselines.baselines;
    let elapsed = t.elapsed();
    let s = &fitted.summary;
    let fold = RomFold {
        format: LOO_FORMAT.into(),
        case: plan.case.name.clone(),
        fingerprint: plan.fingerprint.clone(),
        train_case_count: plan.train.len(),
        train_cases: plan.train.iter().map(|c| c.name.clone()).collect(),
        eval,
        cost: FoldCost {
            ae_seconds: s.ae_seconds,
            ae_cpu_seconds: s.ae_cpu_seconds,
            lstm_seconds: s.lstm_seconds,
            lstm_cpu_seconds: s.lstm_cpu_seconds,
            ae_best_epoch: s.ae_best_epoch,
            lstm_best_epoch: s.lstm_best_epoch,
            fold_seconds: elapsed.wall_s,
            fold_cpu_seconds: elapsed.cpu_s,
        },
    };
    let text = serde_json::to_string_pretty(&fold).map_err(|e| Error::Model(e.to_string()))?;
    write_atomic(&plan.dir.join(files::FOLD), text.as_bytes())?;
    Ok(fold)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::synthetic::{dataset, SyntheticSpec};

    /// Four synthetic cases renamed after presets (`prod-13` held out, as in the study) and a
    /// held-out non-preset case.
    fn preset_dataset() -> Dataset {
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 5,
            duration_s: 12.0,
            dt_s: 0.02,
        };
        let mut ds = dataset(&spec, 7);
        let mut all: Vec<Case> = ds.train.drain(..).chain(ds.test.drain(..)).collect();
        for (c, name) in all
            .iter_mut()
            .zip(["prod-05", "prod-07", "storm-50y", "prod-13", "ood-x"])
        {
            c.name = name.into();
        }
        let test = all.split_off(3);
        Dataset {
            train: all,
            test,
            model: None,
        }
    }

    fn options(folds: Option<&[&str]>) -> Options {
        Options {
            folds: folds.map(|f| f.iter().map(|s| s.to_string()).collect()),
            jobs: 1,
            progress: Progress::Hide,
            data_source: "synthetic".into(),
        }
    }

    #[test]
    fn folds_are_the_presets_and_unknown_names_are_refused() {
        let ds = preset_dataset();
        assert_eq!(
            presets_in(&ds),
            ["prod-05", "prod-07", "prod-13", "storm-50y"]
        );
        let (_, folds) = requested(&ds, &options(None)).unwrap();
        assert_eq!(folds, presets_in(&ds));
        for bad in [
            &["prod-05", "prod-99"][..],
            &["ood-x"],
            &["prod-05", "prod-05"],
            &[],
        ] {
            let e = requested(&ds, &options(Some(bad))).unwrap_err().to_string();
            let named = bad.last().map_or("no folds", |n| n);
            assert!(e.contains(named), "{bad:?}: {e}");
        }
    }

    /// A configuration that trains in milliseconds on [`preset_dataset`].
    fn tiny() -> Config {
        let mut cfg = Config::default();
        cfg.autoencoder.epochs = 2;
        cfg.lstm.epochs = 1;
        cfg.lstm.hidden = 4;
        cfg.lstm.window = 20;
        cfg.eval.steady_from_s = 4.0;
        cfg.eval.transient_to_s = 4.0;
        cfg.eval.onset_s = 1.0;
        cfg.baselines.arx.components = 4;
        cfg
    }

    #[test]
    fn a_finished_fold_is_reused_and_one_for_another_configuration_refused() {
        let ds = preset_dataset();
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny();
        let events = Mutex::new(Vec::new());
        let record = |ev: Event<'_>| {
            let line = match ev {
                Event::Skipped { case, .. } => format!("skipped {case}"),
                Event::Started { case, .. } => format!("started {case}"),
                Event::Finished { fold, .. } => format!("finished {}", fold.case),
            };
            events.lock().unwrap().push(line);
        };
        let first = run(&cfg, &ds, dir.path(), &options(Some(&["prod-07"])), &record).unwrap();
        assert_eq!(first.folds.len(), 1);
        // The fold trained on the pool without its case: the other presets, `prod-13`
        // (held out but a preset) included, `ood-x` never.
        assert_eq!(
            first.folds[0].train_cases,
            ["prod-05", "storm-50y", "prod-13"]
        );
        let path = dir
            .path()
            .join(files::FOLDS)
            .join("prod-07")
            .join(files::FOLD);
        let written = std::fs::read(&path).unwrap();
        // Asking again for it and one more: the finished fold is read back, not retrained.
        let second = run(
            &cfg,
            &ds,
            dir.path(),
            &options(Some(&["prod-07", "prod-05"])),
            &record,
        )
        .unwrap();
        assert_eq!(second.folds[0], first.folds[0]);
        assert_eq!(std::fs::read(&path).unwrap(), written);
        assert_eq!(
            *events.lock().unwrap(),
            [
                "started prod-07",
                "finished prod-07",
                "skipped prod-07",
                "started prod-05",
                "finished prod-05"
            ]
        );
        // Two folds at once, in a fresh directory: the same figures, in the requested order.
        let parallel_dir = tempfile::tempdir().unwrap();
        let parallel = run(
            &cfg,
            &ds,
            parallel_dir.path(),
            &Options {
                jobs: 2,
                ..options(Some(&["prod-07", "prod-05"]))
            },
            &|_| {},
        )
        .unwrap();
        assert_eq!(parallel.folds.len(), 2);
        // Every figure but the timings.
        let figures = |f: &RomFold| {
            let e = &f.eval;
            (
                f.case.clone(),
                f.fingerprint.clone(),
                e.rom.clone(),
                e.autoencoder.clone(),
                e.decoder_bound.clone(),
                e.baselines.clone(),
            )
        };
        for (a, b) in parallel.folds.iter().zip(&second.folds) {
            assert_eq!(figures(a), figures(b));
        }
        // Another seed: refused, naming the fold, before anything trains.
        let mut other = cfg.clone();
        other.seed += 1;
        events.lock().unwrap().clear();
        let e = run(
            &other,
            &ds,
            dir.path(),
            &options(Some(&["storm-50y", "prod-07"])),
            &record,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("another configuration") && e.contains("prod-07"),
            "{e}"
        );
        assert!(events.lock().unwrap().is_empty());
        assert!(!dir.path().join(files::FOLDS).join("storm-50y").exists());
    }

    #[test]
    fn fingerprints_change_with_configuration_and_data() {
        let ds = preset_dataset();
        let a = case_digest(&ds.train[0]);
        let b = case_digest(&ds.train[1]);
        let base = fold_fingerprint("seed = 1", a, &[b]);
        assert_eq!(base, fold_fingerprint("seed = 1", a, &[b]));
        assert_ne!(base, fold_fingerprint("seed = 2", a, &[b]));
        assert_ne!(base, fold_fingerprint("seed = 1", b, &[a]));
        let mut changed = ds.train[1].clone();
        let v = changed.response.get(0, 5);
        changed.response.set(0, 5, v + 1e-9);
        assert_ne!(
            base,
            fold_fingerprint("seed = 1", a, &[case_digest(&changed)])
        );
    }
}

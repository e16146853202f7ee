//! The dataset folder format and the pipeline that fills it: for every case of a
//! [`CaseTable`], the synthetic mudline loads and the FOM response, written into one folder per
//! case with a JSON manifest.
//!
//! This module is the format's one owner: the schema ([`Manifest`], [`CaseEntry`],
//! [`FileEntry`]), reading a case with its checks ([`CaseEntry::read_verified`]), writing one
//! ([`write_case`]) and the manifest ([`write_manifest`]), and the SHA-256 helper
//! ([`sha256_hex`]). rom-train reads and writes dataset folders only through these.
//!
//! Layout of `DIR`:
//! ```text
//! DIR/manifest.json          {"format":"ssi-rom-dataset","version":1,"model":{…},"cases":[…]}
//! DIR/NAME/loads.csv         time,fx,fy,mx,my
//! DIR/NAME/response.csv      time,x1..x31,y1..y31
//! DIR/NAME/case.json         the case's manifest entry plus the SHA-256 of the model JSON
//! ```
//! `model` and a case's `params` are optional: data not computed by this crate's FOM from a
//! load case (rom-train's synthetic test system, an external solver) leave them out. The
//! pipeline below always writes both; `case.json` exists only for its cases.
//!
//! - **Atomic**: every file goes through [`atomic_write`]; `case.json` is
//!   written last and marks a case complete, so an interrupted run leaves whole files only.
//! - **Resumable**: a case is skipped when its `case.json` names the same parameters and
//!   model and both files still have the recorded SHA-256.
//! - **Sharded**: `Shard { index: i, count: n }` computes the cases whose position `k` in the
//!   table has `k mod n = i` (round-robin, so every shard gets a mix of cheap and costly
//!   cases). Each shard writes only its own case folders. A run writes `manifest.json` when
//!   every case of the table is complete (checked from the `case.json` files), so on a shared
//!   filesystem the last shard to finish writes it; the content does not depend on which one
//!   does. On separate machines, copy the case folders together and run the merge step
//!   ([`merge`], `fom-sim dataset --merge`), which verifies every file's hash and writes
//!   the manifest. Either way the result is bit for bit that of one unsharded run.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::io::{atomic_write, LoadHistory, Response};
use crate::loads::{self, CaseParams, CaseSpec, CaseTable};
use crate::model::Model;

/// The `format` string of a manifest.
pub const FORMAT: &str = "ssi-rom-dataset";
/// The manifest version this crate writes and reads.
pub const VERSION: u32 = 1;
/// The manifest's file name inside a dataset folder.
pub const MANIFEST: &str = "manifest.json";
/// How far a file's mean sample interval may lie from its manifest entry's `dt`, relative:
/// the times are printed in shortest round-trip form, so they agree with the grid to printing
/// precision, not bit for bit.
pub const DT_TOLERANCE: f64 = 1e-6;

/// One data file of a case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileEntry {
    /// Path relative to the dataset folder, `/`-separated (`NAME/loads.csv`).
    pub path: String,
    /// SHA-256 of the file's bytes, lowercase hex.
    pub sha256: String,
    /// Number of data rows (samples).
    pub rows: usize,
    /// Sample interval (s).
    pub dt: f64,
}

/// One case of a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseEntry {
    /// Case name (its folder).
    pub name: String,
    /// True for the case(s) kept out of training.
    pub held_out: bool,
    /// The parameters the loads were made with (defaults resolved); absent for loads that
    /// did not come from a load case (see the module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<CaseParams>,
    /// The mudline load history.
    pub loads: FileEntry,
    /// The FOM response.
    pub response: FileEntry,
}

impl CaseEntry {
    /// Reads the case's loads and response from the dataset folder `dir`, as they are.
    pub fn read(&self, dir: &Path) -> Result<(LoadHistory, Response)> {
        let loads = LoadHistory::read_csv(&dir.join(&self.loads.path))?;
        let response = Response::read(&dir.join(&self.response.path))?;
        Ok((loads, response))
    }

    /// [`CaseEntry::read`] after checking each file's SHA-256 against the entry, then checks
    /// that each file has the entry's number of rows and, within [`DT_TOLERANCE`], its mean
    /// sample interval. Every error names the file.
    pub fn read_verified(&self, dir: &Path) -> Result<(LoadHistory, Response)> {
        for f in [&self.loads, &self.response] {
            f.verify(dir)?;
        }
        let (loads, response) = self.read(dir)?;
        self.loads.check_grid(dir, &loads.time)?;
        self.response.check_grid(dir, &response.time)?;
        Ok((loads, response))
    }
}

impl FileEntry {
    /// Checks the file's SHA-256 under `dir` against [`FileEntry::sha256`].
    pub fn verify(&self, dir: &Path) -> Result<()> {
        let p = dir.join(&self.path);
        let h = sha256_file(&p)?;
        if !h.eq_ignore_ascii_case(&self.sha256) {
            return Err(Error::parse(
                p,
                0,
                format!("SHA-256 {h} differs from the manifest's {}", self.sha256),
            ));
        }
        Ok(())
    }

    /// Checks a file's time column against the entry: [`FileEntry::rows`] samples, mean
    /// interval [`FileEntry::dt`] within [`DT_TOLERANCE`].
    fn check_grid(&self, dir: &Path, time: &[f64]) -> Result<()> {
        let p = dir.join(&self.path);
        if time.len() != self.rows {
            return Err(Error::parse(
                p,
                0,
                format!("{} rows, the manifest says {}", time.len(), self.rows),
            ));
        }
        if let (Some(first), Some(last)) = (time.first(), time.last()) {
            if time.len() > 1 {
                let dt = (last - first) / (time.len() - 1) as f64;
                if (dt - self.dt).abs() > DT_TOLERANCE * self.dt.abs() {
                    return Err(Error::parse(
                        p,
                        0,
                        format!("sample interval {dt} s, the manifest says {} s", self.dt),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The entry of a file just written: its path relative to the dataset folder, SHA-256,
    /// row count and the interval of its first two samples (0 for fewer).
    fn of(dir: &Path, rel: String, time: &[f64]) -> Result<Self> {
        let step = if time.len() > 1 {
            time[1] - time[0]
        } else {
            0.0
        };
        Ok(FileEntry {
            sha256: sha256_file(&dir.join(&rel))?,
            path: rel,
            rows: time.len(),
            dt: step,
        })
    }
}

/// `DIR/manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The FOM model the responses were computed with, as JSON; absent for responses this
    /// crate's FOM did not compute (see the module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<serde_json::Value>,
    /// The cases, in table order.
    pub cases: Vec<CaseEntry>,
}

impl Manifest {
    /// Reads and checks a manifest (format and version).
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let m: Manifest = serde_json::from_slice(&bytes)
            .map_err(|e| Error::parse(path, e.line(), e.to_string()))?;
        if m.format != FORMAT || m.version != VERSION {
            return Err(Error::parse(
                path,
                0,
                format!(
                    "format {:?} version {}; expected {FORMAT:?} version {VERSION}",
                    m.format, m.version
                ),
            ));
        }
        Ok(m)
    }

    /// Checks that every file listed exists under `dir` with its recorded SHA-256.
    pub fn verify(&self, dir: &Path) -> Result<()> {
        for c in &self.cases {
            for f in [&c.loads, &c.response] {
                f.verify(dir)?;
            }
        }
        Ok(())
    }

    /// The held-out cases.
    pub fn held_out(&self) -> impl Iterator<Item = &CaseEntry> {
        self.cases.iter().filter(|c| c.held_out)
    }

    /// The training cases.
    pub fn training(&self) -> impl Iterator<Item = &CaseEntry> {
        self.cases.iter().filter(|c| !c.held_out)
    }
}

/// `NAME/case.json`: the manifest entry and the model it belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseRecord {
    entry: CaseEntry,
    model_sha256: String,
}

/// Which part of the table a run computes: cases `k` with `k mod count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based shard index, `< count`.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = Error;

    /// Parses `I/N` with `0 ≤ I < N` (the Slurm array index or the Kubernetes
    /// `JOB_COMPLETION_INDEX`, both 0-based).
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::invalid("shard", format!("`{s}`: expected I/N with 0 ≤ I < N"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// True when case number `k` of the table belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// Whether to draw a progress bar on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Progress {
    /// An indicatif bar (drawn only when stderr is a terminal).
    #[default]
    Bar,
    /// Nothing.
    Hidden,
}

/// What to build.
#[derive(Debug, Clone)]
pub struct DatasetOptions {
    /// The cases (default: the twelve presets).
    pub cases: CaseTable,
    /// The FOM (default: the study's monopile).
    pub model: Model,
    /// The dataset folder.
    pub out: PathBuf,
    /// Worker threads; `None` = one per core (rayon's default).
    pub jobs: Option<usize>,
    /// The part of the table to compute.
    pub shard: Shard,
    /// Progress display.
    pub progress: Progress,
}

impl DatasetOptions {
    /// The presets and the default model into `out`, all cores, unsharded, with a progress
    /// bar.
    ///
    /// ```no_run
    /// let report = fom_sim::dataset::build(&fom_sim::DatasetOptions::new("data"))?;
    /// let manifest = report.manifest.expect("unsharded runs write the manifest");
    /// assert_eq!(manifest.held_out().count(), 1);
    /// # Ok::<(), fom_sim::Error>(())
    /// ```
    pub fn new(out: impl Into<PathBuf>) -> Self {
        DatasetOptions {
            cases: loads::presets(),
            model: Model::default(),
            out: out.into(),
            jobs: None,
            shard: Shard::default(),
            progress: Progress::Bar,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct BuildReport {
    /// Cases computed in this run.
    pub computed: Vec<String>,
    /// Cases of this shard found complete and skipped.
    pub skipped: Vec<String>,
    /// The manifest, when every case of the table is complete (it was written to
    /// `out/manifest.json`); `None` while other shards are missing.
    pub manifest: Option<Manifest>,
    /// Wall-clock time of the run (s).
    pub seconds: f64,
}

/// SHA-256 of a file, lowercase hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// SHA-256 of `bytes`, lowercase hex: the digest format of every manifest entry.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The model as JSON and the SHA-256 of that JSON (which keys resumption).
fn model_json(model: &Model) -> Result<(serde_json::Value, String)> {
    let v = serde_json::to_value(model).map_err(|e| Error::invalid("model", e.to_string()))?;
    let bytes = serde_json::to_vec(&v).map_err(|e| Error::invalid("model", e.to_string()))?;
    Ok((v, sha256_hex(&bytes)))
}

fn case_error(name: &str, e: Error) -> Error {
    Error::Case {
        name: name.to_string(),
        source: Box::new(e),
    }
}

/// Reads `NAME/case.json` and returns its entry when it belongs to `spec` and `model`; when
/// `check_files`, the files' hashes are verified too.
fn complete_entry(
    dir: &Path,
    spec: &CaseSpec,
    model_hash: &str,
    check_files: bool,
) -> Option<CaseEntry> {
    let bytes = std::fs::read(dir.join(&spec.name).join("case.json")).ok()?;
    let rec: CaseRecord = serde_json::from_slice(&bytes).ok()?;
    let e = rec.entry;
    let matches = rec.model_sha256 == model_hash
        && e.name == spec.name
        && e.held_out == spec.held_out
        && e.params.as_ref() == Some(&spec.params.resolved());
    if !matches {
        return None;
    }
    if check_files {
        for f in [&e.loads, &e.response] {
            if sha256_file(&dir.join(&f.path)).ok()? != f.sha256 {
                return None;
            }
        }
    }
    Some(e)
}

/// Computes one case and writes its folder; `case.json` last.
fn run_case(
    dir: &Path,
    spec: &CaseSpec,
    model_hash: &str,
    solve: &(dyn Fn(&LoadHistory) -> Result<Response> + Sync),
) -> Result<CaseEntry> {
    let loads = loads::generate(&spec.params)?;
    let response = solve(&loads)?;
    let entry = write_case(
        dir,
        &spec.name,
        spec.held_out,
        Some(spec.params.resolved()),
        &loads,
        &response,
    )?;
    let rec = CaseRecord {
        entry: entry.clone(),
        model_sha256: model_hash.to_string(),
    };
    write_json(&dir.join(&spec.name).join("case.json"), &rec)?;
    Ok(entry)
}

/// Writes one case into the dataset folder `dir`: `NAME/loads.csv` and `NAME/response.csv`
/// (atomically, the folder created only now), and returns its manifest entry, with each
/// file's SHA-256, row count and the interval of its first two samples as `dt`. Collect the
/// entries and finish with [`write_manifest`].
///
/// ```
/// use fom_sim::dataset::{write_case, write_manifest, Manifest, MANIFEST};
/// use fom_sim::{displacement_columns, LoadHistory, Response};
///
/// let dir = tempfile::tempdir()?;
/// let loads = LoadHistory::zeros(3, 0.02);
/// let response = Response {
///     time: loads.time.clone(),
///     columns: displacement_columns(1),
///     values: vec![0.0; 3 * 2],
/// };
/// let entry = write_case(dir.path(), "quiet", true, None, &loads, &response)?;
/// write_manifest(dir.path(), None, vec![entry])?;
/// let m = Manifest::read(&dir.path().join(MANIFEST))?;
/// let (l, r) = m.cases[0].read_verified(dir.path())?;
/// assert_eq!((l.len(), r.rows(), m.cases[0].loads.dt), (3, 3, 0.02));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_case(
    dir: &Path,
    name: &str,
    held_out: bool,
    params: Option<CaseParams>,
    loads: &LoadHistory,
    response: &Response,
) -> Result<CaseEntry> {
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
    loads.write_csv(&folder.join("loads.csv"))?;
    response.write_csv(&folder.join("response.csv"))?;
    Ok(CaseEntry {
        name: name.to_string(),
        held_out,
        params,
        loads: FileEntry::of(dir, format!("{name}/loads.csv"), &loads.time)?,
        response: FileEntry::of(dir, format!("{name}/response.csv"), &response.time)?,
    })
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let bytes =
        serde_json::to_vec_pretty(value).map_err(|e| Error::invalid("json", e.to_string()))?;
    atomic_write(path, |w| {
        w.write_all(&bytes)?;
        w.write_all(b"\n")
    })
}

/// Writes `DIR/manifest.json` for `cases` (in that order) and the FOM `model` they were
/// computed with (`None` when they were not; see the module docs); returns the manifest.
///
/// Several shards may do this at the same moment on a shared filesystem: [`atomic_write`]'s
/// temporary names are unique across hosts, PIDs and calls, and every writer renames a
/// complete file with the same bytes over the target.
pub fn write_manifest(
    dir: &Path,
    model: Option<serde_json::Value>,
    cases: Vec<CaseEntry>,
) -> Result<Manifest> {
    let m = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        model,
        cases,
    };
    let mut bytes =
        serde_json::to_vec_pretty(&m).map_err(|e| Error::invalid("json", e.to_string()))?;
    bytes.push(b'\n');
    atomic_write(&dir.join(MANIFEST), |w| w.write_all(&bytes))?;
    Ok(m)
}

/// Names a case may not have: they are files of the dataset folder itself (compared without
/// case, for case-insensitive filesystems). Names with a leading `.` (temporary and lock
/// files) are refused by [`CaseTable::check_names`].
pub const RESERVED_NAMES: [&str; 1] = [MANIFEST];

fn check_reserved_names(table: &CaseTable) -> Result<()> {
    for c in &table.cases {
        if RESERVED_NAMES
            .iter()
            .any(|r| c.name.eq_ignore_ascii_case(r))
        {
            return Err(Error::invalid(
                "case.name",
                format!(
                    "`{}` is reserved: the dataset folder keeps its own file of that name",
                    c.name
                ),
            ));
        }
    }
    Ok(())
}

/// Prefix of the lock files in a dataset folder: `.lock-INDEX-of-COUNT`, one per shard.
pub const LOCK_PREFIX: &str = ".lock-";

/// A writer's claim on a dataset folder, released (the file removed) when dropped.
///
/// Each run holds `DIR/.lock-INDEX-of-COUNT` (created exclusively) holding
/// `HOST PID MODEL_SHA256 TOKEN` (TOKEN: [`crate::io::process_token`]). A run is refused when another live run holds the same shard,
/// or any shard of the folder with a different model (the folder would end up a mix).
/// Shards of one model may run together, as the sharded pipeline intends. A lock whose
/// process is gone (same host, no such PID: a killed run) is stale and removed.
#[derive(Debug)]
pub struct DatasetLock {
    path: PathBuf,
}

impl DatasetLock {
    /// Claims `dir` for `shard` of a run with model hash `model_sha256`.
    pub fn acquire(dir: &Path, shard: Shard, model_sha256: &str) -> Result<DatasetLock> {
        let name = format!("{LOCK_PREFIX}{}-of-{}", shard.index, shard.count);
        let path = dir.join(&name);
        let host = crate::io::host_name();
        let me = format!(
            "{host} {} {model_sha256} {}\n",
            std::process::id(),
            crate::io::process_token()
        );
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        for e in entries.flatten() {
            let other = e.file_name().to_string_lossy().into_owned();
            if !other.starts_with(LOCK_PREFIX) {
                continue;
            }
            let Some(holder) = LockHolder::read(&e.path()) else {
                continue;
            };
            if holder.is_stale(&host) {
                let _ = std::fs::remove_file(e.path());
                continue;
            }
            if other == name || holder.model != model_sha256 {
                return Err(Error::invalid(
                    "dataset",
                    format!(
                        "{} is being written by process {} on host `{}` ({}, lock file {}); \
                         wait for it, or remove the lock file if that run is gone",
                        dir.display(),
                        holder.pid,
                        holder.host,
                        if other == name {
                            "the same shard"
                        } else {
                            "a different model"
                        },
                        e.path().display()
                    ),
                ));
            }
        }
        let created = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .and_then(|mut f| f.write_all(me.as_bytes()));
        match created {
            Ok(()) => Ok(DatasetLock { path }),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Err(Error::invalid(
                "dataset",
                format!(
                    "{} is being written by another run of the same shard (lock file {})",
                    dir.display(),
                    path.display()
                ),
            )),
            Err(e) => Err(Error::io(&path, e)),
        }
    }
}

impl Drop for DatasetLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

struct LockHolder {
    host: String,
    pid: u32,
    model: String,
    token: String,
}

impl LockHolder {
    fn read(path: &Path) -> Option<LockHolder> {
        let text = std::fs::read_to_string(path).ok()?;
        let mut it = text.split_whitespace();
        Some(LockHolder {
            host: it.next()?.to_string(),
            pid: it.next()?.parse().ok()?,
            model: it.next()?.to_string(),
            token: it.next().unwrap_or_default().to_string(),
        })
    }

    /// Written on this host by a process that is gone, or by an earlier process that had
    /// this one's PID (a restarted container).
    fn is_stale(&self, host: &str) -> bool {
        self.host == host
            && (crate::io::process_is_gone(self.pid)
                || (self.pid == std::process::id() && self.token != crate::io::process_token()))
    }
}

/// Runs the pipeline for `opts` with fom-sim's solver, [`simulate`](crate::simulate()).
///
/// Every case is validated before anything is written. A failing case does not stop the
/// others (their results are kept for the next run); the first failure is returned after
/// all cases ran.
pub fn build(opts: &DatasetOptions) -> Result<BuildReport> {
    opts.model.validate()?;
    let model = &opts.model;
    build_with(opts, &|l| crate::simulate::simulate(model, l))
}

/// [`build`] with another solver in place of the FOM (`solve` maps a load history to the
/// response; the manifest still records `opts.model`). For tests and for alternative solvers.
///
/// Every case is validated before anything is written. A failing case does not stop the
/// others (their results are kept for the next run); the first failure is returned after
/// all cases ran.
pub fn build_with(
    opts: &DatasetOptions,
    solve: &(dyn Fn(&LoadHistory) -> Result<Response> + Sync),
) -> Result<BuildReport> {
    let start = Instant::now();
    opts.cases.check_names()?;
    for c in &opts.cases.cases {
        c.params.validate().map_err(|e| case_error(&c.name, e))?;
    }
    if opts.shard.count == 0 || opts.shard.index >= opts.shard.count {
        return Err(Error::invalid("shard", "index must be below count"));
    }
    check_reserved_names(&opts.cases)?;
    let dir = &opts.out;
    let (model, hash) = model_json(&opts.model)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let _lock = DatasetLock::acquire(dir, opts.shard, &hash)?;

    let mine: Vec<&CaseSpec> = opts
        .cases
        .cases
        .iter()
        .enumerate()
        .filter(|(k, _)| opts.shard.owns(*k))
        .map(|(_, c)| c)
        .collect();
    let bar = match opts.progress {
        Progress::Bar => indicatif::ProgressBar::new(mine.len() as u64),
        Progress::Hidden => indicatif::ProgressBar::hidden(),
    };
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} cases {elapsed} {msg}")
    {
        bar.set_style(style);
    }
    let work = || {
        mine.par_iter()
            .map(|spec| {
                let r = match complete_entry(dir, spec, &hash, true) {
                    Some(e) => Ok((e, false)),
                    None => run_case(dir, spec, &hash, solve)
                        .map(|e| (e, true))
                        .map_err(|e| case_error(&spec.name, e)),
                };
                bar.set_message(spec.name.clone());
                bar.inc(1);
                r
            })
            .collect::<Vec<_>>()
    };
    let results = match opts.jobs {
        Some(j) => rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build()
            .map_err(|e| Error::invalid("jobs", e.to_string()))?
            .install(work),
        None => work(),
    };
    bar.finish_and_clear();

    let mut report = BuildReport {
        computed: Vec::new(),
        skipped: Vec::new(),
        manifest: None,
        seconds: 0.0,
    };
    let mut first_error = None;
    for (spec, r) in mine.iter().zip(results) {
        match r {
            Ok((_, true)) => report.computed.push(spec.name.clone()),
            Ok((_, false)) => report.skipped.push(spec.name.clone()),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    // Our own cases were just verified; the other shards' are trusted from their case.json
    // (hashing every shard's files on every shard would cost O(dataset) each; `merge`
    // verifies them all).
    let all: Option<Vec<CaseEntry>> = opts
        .cases
        .cases
        .iter()
        .map(|c| complete_entry(dir, c, &hash, false))
        .collect();
    if let Some(cases) = all {
        report.manifest = Some(write_manifest(dir, Some(model), cases)?);
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// The merge step after sharded runs: checks that every case of the table is complete
/// (`case.json` matching the parameters and model, files matching their hashes) and writes
/// `manifest.json`. Computes nothing; the error lists the cases that are missing or stale.
pub fn merge(opts: &DatasetOptions) -> Result<Manifest> {
    opts.cases.check_names()?;
    check_reserved_names(&opts.cases)?;
    let (model, hash) = model_json(&opts.model)?;
    let dir = &opts.out;
    // A folder that does not exist holds no cases; the error below lists them all.
    let _lock = if dir.is_dir() {
        Some(DatasetLock::acquire(
            dir,
            Shard { index: 0, count: 1 },
            &hash,
        )?)
    } else {
        None
    };
    let mut cases = Vec::new();
    let mut missing = Vec::new();
    for c in &opts.cases.cases {
        match complete_entry(dir, c, &hash, true) {
            Some(e) => cases.push(e),
            None => missing.push(c.name.as_str()),
        }
    }
    if !missing.is_empty() {
        return Err(Error::invalid(
            "dataset",
            format!(
                "{} of {} cases missing or stale in {}: {}",
                missing.len(),
                opts.cases.cases.len(),
                dir.display(),
                missing.join(", ")
            ),
        ));
    }
    write_manifest(dir, Some(model), cases)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::displacement_columns;

    /// A cheap stand-in for the FOM with the same output shape (31 nodes at 0.02 s): node i
    /// moves as fx·i·1e-9 and fy·i·1e-9. The pipeline's behaviour does not depend on the
    /// solver; the real solver is exercised by the integration test.
    fn fake_solve(l: &LoadHistory) -> Result<Response> {
        let r = l.resample(0.02)?;
        let cols = displacement_columns(31);
        let mut values = Vec::with_capacity(r.len() * 62);
        for j in 0..r.len() {
            for i in 1..=31 {
                values.push(r.fx[j] * i as f64 * 1e-9);
            }
            for i in 1..=31 {
                values.push(r.fy[j] * i as f64 * 1e-9);
            }
        }
        Ok(Response {
            time: r.time,
            columns: cols,
            values,
        })
    }

    fn small_table(n: usize) -> CaseTable {
        let mut t = loads::presets();
        t.cases.truncate(n);
        for c in &mut t.cases {
            c.params.duration = 20.0;
        }
        t
    }

    fn opts(dir: &Path, cases: CaseTable, shard: Shard, jobs: usize) -> DatasetOptions {
        DatasetOptions {
            cases,
            model: Model::default(),
            out: dir.to_path_buf(),
            jobs: Some(jobs),
            shard,
            progress: Progress::Hidden,
        }
    }

    /// Every file under `dir` with its bytes, by relative path.
    fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
        let mut out = std::collections::BTreeMap::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
        out
    }

    #[test]
    fn every_preset_survives_the_json_round_trip_exactly() {
        // Resume compares the parameters read back from case.json with the requested ones;
        // that needs exact float round trips (serde_json's float_roundtrip).
        for c in loads::presets().cases {
            let p = c.params.resolved();
            let back: CaseParams =
                serde_json::from_slice(&serde_json::to_vec(&p).unwrap()).unwrap();
            assert_eq!(back, p, "{}", c.name);
        }
    }

    #[test]
    fn manifest_has_the_agreed_layout() {
        let dir = tempfile::tempdir().unwrap();
        let r = build_with(
            &opts(dir.path(), small_table(2), Shard::default(), 2),
            &fake_solve,
        )
        .unwrap();
        assert_eq!(r.computed.len(), 2);
        let m = r.manifest.unwrap();
        assert_eq!(
            Manifest::read(&dir.path().join("manifest.json")).unwrap(),
            m
        );
        m.verify(dir.path()).unwrap();
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(v["format"], "ssi-rom-dataset");
        assert_eq!(v["version"], 1);
        assert_eq!(v["model"], serde_json::to_value(Model::default()).unwrap());
        let c = &v["cases"][0];
        assert_eq!(c["name"], "prod-05");
        assert_eq!(c["held_out"], false);
        assert_eq!(c["params"]["wind_speed"], 5.0);
        assert!(c["params"]["turbulence_intensity"].as_f64().unwrap() > 0.2);
        assert_eq!(c["loads"]["path"], "prod-05/loads.csv");
        assert_eq!(c["loads"]["rows"], 1001);
        assert_eq!(c["loads"]["dt"], 0.02);
        assert_eq!(c["response"]["path"], "prod-05/response.csv");
        assert_eq!(c["response"]["rows"], 1001);
        assert_eq!(c["response"]["sha256"].as_str().unwrap().len(), 64);
        let (l, resp) = m.cases[1].read(dir.path()).unwrap();
        assert_eq!(l.len(), 1001);
        assert_eq!(resp.nodes(), 31);
    }

    #[test]
    fn shards_together_equal_one_run_bit_for_bit() {
        let one = tempfile::tempdir().unwrap();
        build_with(
            &opts(one.path(), small_table(3), Shard::default(), 1),
            &fake_solve,
        )
        .unwrap();
        // Shared filesystem: shards 0/2 and 1/2 into one folder; the last writes the manifest.
        let shared = tempfile::tempdir().unwrap();
        let r0 = build_with(
            &opts(
                shared.path(),
                small_table(3),
                Shard { index: 0, count: 2 },
                2,
            ),
            &fake_solve,
        )
        .unwrap();
        assert_eq!(r0.computed, vec!["prod-05", "prod-09"]);
        assert!(r0.manifest.is_none(), "shard 1 still missing");
        let r1 = build_with(
            &opts(
                shared.path(),
                small_table(3),
                Shard { index: 1, count: 2 },
                2,
            ),
            &fake_solve,
        )
        .unwrap();
        assert!(r1.manifest.is_some());
        assert_eq!(tree(one.path()), tree(shared.path()));
        // Separate machines: three shards in three folders, copied together, then merged.
        let merged = tempfile::tempdir().unwrap();
        for i in 0..3 {
            let d = tempfile::tempdir().unwrap();
            build_with(
                &opts(d.path(), small_table(3), Shard { index: i, count: 3 }, 1),
                &fake_solve,
            )
            .unwrap();
            for (rel, bytes) in tree(d.path()) {
                let p = merged.path().join(rel);
                std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                std::fs::write(p, bytes).unwrap();
            }
        }
        merge(&opts(merged.path(), small_table(3), Shard::default(), 1)).unwrap();
        assert_eq!(tree(one.path()), tree(merged.path()));
    }

    #[test]
    fn concurrent_manifest_writers_do_not_clash() {
        // Shards finishing together all write the same manifest; each must succeed and leave
        // one complete file and no temporary files.
        let dir = tempfile::tempdir().unwrap();
        let r = build_with(
            &opts(dir.path(), small_table(2), Shard::default(), 1),
            &fake_solve,
        )
        .unwrap();
        let m = r.manifest.unwrap();
        let (model, _) = model_json(&Model::default()).unwrap();
        let before = tree(dir.path());
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    write_manifest(dir.path(), Some(model.clone()), m.cases.clone()).unwrap()
                });
            }
        });
        assert_eq!(tree(dir.path()), before);
    }

    #[test]
    fn resume_skips_complete_cases_and_redoes_damaged_ones() {
        let dir = tempfile::tempdir().unwrap();
        let o = opts(dir.path(), small_table(3), Shard::default(), 2);
        build_with(&o, &fake_solve).unwrap();
        let before = tree(dir.path());
        let r = build_with(&o, &fake_solve).unwrap();
        assert!(r.computed.is_empty());
        assert_eq!(r.skipped.len(), 3);
        // Damage one file, delete another case's marker: exactly those two are recomputed.
        std::fs::write(dir.path().join("prod-07/response.csv"), "time,x1\n0,0\n").unwrap();
        std::fs::remove_file(dir.path().join("prod-09/case.json")).unwrap();
        let r = build_with(&o, &fake_solve).unwrap();
        assert_eq!(r.computed, vec!["prod-07", "prod-09"]);
        assert_eq!(tree(dir.path()), before);
        // A changed model or changed parameters invalidate the cases.
        let mut o2 = o.clone();
        o2.model.solver.dt *= 0.5;
        let r = build_with(&o2, &fake_solve).unwrap();
        assert_eq!(r.computed.len(), 3);
        o2.cases.cases[0].params.seed = 99;
        let r = build_with(&o2, &fake_solve).unwrap();
        assert_eq!(r.computed, vec!["prod-05"]);
    }

    #[test]
    fn bad_input_writes_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("ds");
        let mut t = small_table(2);
        t.cases[1].params.wave_height = -1.0;
        let e = build_with(&opts(&dir, t, Shard::default(), 1), &fake_solve).unwrap_err();
        assert!(
            e.to_string().contains("prod-07") && e.to_string().contains("wave_height"),
            "{e}"
        );
        assert!(!dir.exists());
        let mut t = small_table(2);
        t.cases[0].params.dt = 30.0;
        assert!(build_with(&opts(&dir, t, Shard::default(), 1), &fake_solve).is_err());
        assert!(!dir.exists());
        // A missing shard makes the merge fail with the names.
        let e = merge(&opts(&dir, small_table(2), Shard::default(), 1)).unwrap_err();
        assert!(e.to_string().contains("prod-05, prod-07"), "{e}");
        assert!("3/3".parse::<Shard>().is_err());
        assert!("a/3".parse::<Shard>().is_err());
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
    }

    #[test]
    fn a_failing_case_keeps_the_others() {
        // prod-05 and prod-09 blow along +x with aligned waves, so their fy is exactly zero;
        // prod-07 (wind at 30°) has fy ≠ 0 and is made to fail.
        let dir = tempfile::tempdir().unwrap();
        let fail = |l: &LoadHistory| {
            if l.fy.iter().any(|v| v.abs() > 1.0) {
                Err(Error::NoConvergence("did not converge at t = 3 s".into()))
            } else {
                fake_solve(l)
            }
        };
        let o = opts(dir.path(), small_table(3), Shard::default(), 2);
        let e = build_with(&o, &fail).unwrap_err().to_string();
        assert!(e.contains("case `prod-07`") && e.contains("t = 3 s"), "{e}");
        assert!(dir.path().join("prod-05/case.json").exists());
        assert!(dir.path().join("prod-09/case.json").exists());
        assert!(
            !dir.path().join("prod-07").exists(),
            "no folder for the failed case"
        );
        assert!(!dir.path().join("manifest.json").exists());
        // The next run computes only the missing case.
        let r = build_with(&o, &fake_solve).unwrap();
        assert_eq!(r.computed, vec!["prod-07"]);
        assert!(r.manifest.is_some());
    }

    #[test]
    fn a_second_writer_is_refused_and_a_stale_lock_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let one = Shard { index: 0, count: 1 };
        let lock = DatasetLock::acquire(dir.path(), one, "aaa").unwrap();
        let e = DatasetLock::acquire(dir.path(), one, "aaa")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("same shard") && e.contains(".lock-0-of-1"),
            "{e}"
        );
        // Another shard of the same model may run; one with a different model may not.
        let two = Shard { index: 1, count: 2 };
        drop(DatasetLock::acquire(dir.path(), two, "aaa").unwrap());
        let e = DatasetLock::acquire(dir.path(), two, "bbb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("different model"), "{e}");
        drop(lock);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        // A killed run's lock (this host, a PID that does not exist) is stale.
        let stale = format!("{} 4294967290 bbb\n", crate::io::host_name());
        std::fs::write(dir.path().join(".lock-0-of-1"), stale).unwrap();
        let lock = DatasetLock::acquire(dir.path(), one, "aaa").unwrap();
        let text = std::fs::read_to_string(dir.path().join(".lock-0-of-1")).unwrap();
        assert!(text.contains(&std::process::id().to_string()), "{text}");
        drop(lock);
        // A restarted container: same host and PID as ours, another process token.
        let earlier = format!(
            "{} {} aaa 0123456789abcdef\n",
            crate::io::host_name(),
            std::process::id()
        );
        std::fs::write(dir.path().join(".lock-0-of-1"), earlier).unwrap();
        drop(DatasetLock::acquire(dir.path(), one, "aaa").unwrap());
    }

    #[test]
    fn reserved_case_names_are_refused() {
        let mut cases = small_table(2);
        cases.cases[1].name = "Manifest.JSON".into();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("ds");
        let e = build_with(&opts(&out, cases, Shard::default(), 1), &fake_solve)
            .unwrap_err()
            .to_string();
        assert!(e.contains("reserved"), "{e}");
        assert!(!out.exists());
    }
}

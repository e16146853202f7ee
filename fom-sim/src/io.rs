//! File formats shared by the whole toolchain: mudline load histories in, nodal responses out.
//!
//! - Loads: CSV with a header naming at least `time,fx,fy,mx,my` (s, N, N, N·m, N·m), any
//!   sampling, strictly increasing time. The solver interpolates linearly to its own step.
//! - Responses: CSV with header `time,x1,...,xN,y1,...,yN` (m), optionally followed by more
//!   column groups (rotations, spring forces), or `.npy`: a C-order `float64` array of shape
//!   `(rows, 1 + columns)`, the time first and then the CSV's columns in the same order, no
//!   header.
//!
//! Every writer goes through [`atomic_write`], so an interrupted run never leaves a half file.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Writes a file atomically: the content goes to a temporary file in the same directory,
/// which is flushed, synced and then renamed over `path`. On any error, and on a panic in
/// `write`, the temporary file is removed (a [`TempFile`] guard) and `path` is left as it
/// was.
///
/// The temporary name is `.NAME.tmp-HOST-PID-RANDOM`: unique across processes, containers
/// that share a PID (every pod's first process is PID 1) and threads. A run killed before
/// its guard could act leaves its temporary file behind; the next write of the same `path`
/// removes such leftovers (see [`remove_stale_temps`]).
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| {
        Error::invalid("output path", format!("{} names no file", path.display()))
    })?;
    let prefix = format!(".{}.tmp-", name.to_string_lossy());
    remove_stale_temps(&dir, &prefix);
    let tmp = TempFile {
        path: dir.join(format!("{prefix}{}", unique_tag())),
    };
    let result = (|| {
        let file = File::create(&tmp.path)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp.path, path)
    })();
    match result {
        Ok(()) => {
            // Renamed: nothing left to remove.
            std::mem::forget(tmp);
            Ok(())
        }
        Err(e) => Err(Error::io(path, e)),
    }
}

/// A temporary file removed when the guard is dropped, on error returns and during a panic's
/// unwinding alike; `std::mem::forget` it once the file has been renamed into place.
#[derive(Debug)]
pub struct TempFile {
    /// The temporary file.
    pub path: PathBuf,
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// How old an unclaimed temporary file must be before any run removes it (s): one whose
/// writer may still be alive elsewhere (another host, or a process this one cannot see) is
/// left alone for a day.
pub const STALE_TEMP_AGE_S: u64 = 24 * 3600;

/// A random token fixed for the life of this process: tells a lock or file of an earlier
/// process with the same host name and PID (a restarted container, PID 1 again) from ours.
pub fn process_token() -> &'static str {
    static TOKEN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TOKEN.get_or_init(|| {
        let tag = unique_tag();
        tag.rsplit('-').next().unwrap_or_default().to_string()
    })
}

/// `HOST-PID-RANDOM` (host name reduced to `[A-Za-z0-9-]`), unique per call.
pub fn unique_tag() -> String {
    use std::hash::{BuildHasher, Hasher};
    static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let seq = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    // RandomState is seeded from the OS per process; mixing in the time and a counter makes
    // every call distinct without a random-number crate.
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(seq);
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0),
    );
    format!("{}-{}-{:016x}", host_name(), std::process::id(), h.finish())
}

/// This machine's host name, reduced to `[A-Za-z0-9-]` (empty when unknown).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_default()
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Whether process `pid` of this host is certainly gone: `/proc` exists but `/proc/PID`
/// does not. Where there is no `/proc`, nothing is certain and the answer is `false`.
pub fn process_is_gone(pid: u32) -> bool {
    Path::new("/proc/self").exists() && !Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes the temporary files `DIR/PREFIX*` that [`atomic_write`] runs left behind when
/// they were killed: those written on this host by a process that no longer exists, and any
/// older than [`STALE_TEMP_AGE_S`]. Errors are ignored (another run may be removing them).
pub fn remove_stale_temps(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let host = host_name();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix)) else {
            continue;
        };
        // rest = HOST-PID-RANDOM; the host may contain '-', so parse from the right.
        let mut parts = rest.rsplitn(3, '-');
        let (_, pid, their_host) = (parts.next(), parts.next(), parts.next());
        let dead = their_host == Some(host.as_str())
            && pid
                .and_then(|p| p.parse::<u32>().ok())
                .is_some_and(|p| p != std::process::id() && process_is_gone(p));
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() > STALE_TEMP_AGE_S);
        if dead || old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes CSV rows of floats in their shortest round-trip form (the `zmij` algorithm): the
/// same digits as std's `{}` Display, at about a quarter of the time; only very large and
/// very small magnitudes differ in spelling (`1e-7`, `1.5e+300` instead of std's expanded
/// decimals), which every CSV reader parses to the same double.
pub struct FloatWriter {
    buf: zmij::Buffer,
}

impl Default for FloatWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl FloatWriter {
    /// A writer with its formatting buffer.
    pub fn new() -> Self {
        Self {
            buf: zmij::Buffer::new(),
        }
    }

    /// Writes `values` comma-separated and a line break.
    pub fn row(
        &mut self,
        w: &mut impl Write,
        values: impl Iterator<Item = f64>,
    ) -> std::io::Result<()> {
        for (j, v) in values.enumerate() {
            if j > 0 {
                w.write_all(b",")?;
            }
            let text = self.buf.format(v);
            // Integral values as std writes them (`0`, `4000000`), not `0.0`: the common
            // zeros stay one byte and files keep their former spelling.
            let text = text.strip_suffix(".0").unwrap_or(text);
            w.write_all(text.as_bytes())?;
        }
        w.write_all(b"\n")
    }
}

/// The four mudline load channels, in file order.
pub const LOAD_CHANNELS: [&str; 4] = ["fx", "fy", "mx", "my"];

/// A mudline load history: forces `fx`, `fy` (N) and moments `mx`, `my` (N·m) on node 1,
/// sampled at strictly increasing times `time` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadHistory {
    /// Sample times (s), strictly increasing.
    pub time: Vec<f64>,
    /// Force along +x (N).
    pub fx: Vec<f64>,
    /// Force along +y (N).
    pub fy: Vec<f64>,
    /// Moment about +x (N·m, right-hand rule).
    pub mx: Vec<f64>,
    /// Moment about +y (N·m, right-hand rule).
    pub my: Vec<f64>,
}

impl LoadHistory {
    /// Builds a history from its columns and checks it (see [`LoadHistory::validate`]).
    pub fn new(
        time: Vec<f64>,
        fx: Vec<f64>,
        fy: Vec<f64>,
        mx: Vec<f64>,
        my: Vec<f64>,
    ) -> Result<Self> {
        let h = LoadHistory {
            time,
            fx,
            fy,
            mx,
            my,
        };
        h.validate()?;
        Ok(h)
    }

    /// A history sampled every `dt` from 0 with `n` samples, all zero.
    pub fn zeros(n: usize, dt: f64) -> Self {
        LoadHistory {
            time: (0..n).map(|i| i as f64 * dt).collect(),
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            mx: vec![0.0; n],
            my: vec![0.0; n],
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Last sample time (s); 0 for an empty history.
    pub fn duration(&self) -> f64 {
        self.time.last().copied().unwrap_or(0.0)
    }

    /// The four channels as slices, in the order `fx, fy, mx, my`.
    pub fn channels(&self) -> [&[f64]; 4] {
        [&self.fx, &self.fy, &self.mx, &self.my]
    }

    /// Sample `i` as `[fx, fy, mx, my]`.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    pub fn sample(&self, i: usize) -> [f64; 4] {
        [self.fx[i], self.fy[i], self.mx[i], self.my[i]]
    }

    /// Checks equal column lengths, at least two samples, finite values and strictly
    /// increasing time.
    pub fn validate(&self) -> Result<()> {
        self.defect()
            .map_or(Ok(()), |d| Err(Error::invalid(d.field, d.requirement)))
    }

    /// The first defect [`validate`](Self::validate) reports, with the sample it sits at, so
    /// a reader can name the file's line without parsing the message.
    fn defect(&self) -> Option<Defect> {
        let n = self.time.len();
        for (name, col) in LOAD_CHANNELS.iter().zip(self.channels()) {
            if col.len() != n {
                return Some(Defect::new(
                    name,
                    None,
                    format!("{} samples but `time` has {n}", col.len()),
                ));
            }
        }
        if n < 2 {
            return Some(Defect::new(
                "time",
                None,
                format!("{n} samples; at least 2 needed"),
            ));
        }
        for i in 0..n {
            if !self.time[i].is_finite() {
                return Some(Defect::new(
                    "time",
                    Some(i),
                    format!("sample {i} is not finite"),
                ));
            }
            if i > 0 && self.time[i] <= self.time[i - 1] {
                return Some(Defect::new(
                    "time",
                    Some(i),
                    format!(
                        "not strictly increasing at sample {i} ({} after {})",
                        self.time[i],
                        self.time[i - 1]
                    ),
                ));
            }
            for (name, col) in LOAD_CHANNELS.iter().zip(self.channels()) {
                if !col[i].is_finite() {
                    return Some(Defect::new(
                        name,
                        Some(i),
                        format!("sample {i} is not finite"),
                    ));
                }
            }
        }
        None
    }

    /// The loads at time `t` by linear interpolation; before the first sample the first
    /// value is held, after the last sample the last value is held.
    pub fn at(&self, t: f64) -> [f64; 4] {
        let n = self.time.len();
        if n == 0 {
            return [0.0; 4];
        }
        if t <= self.time[0] {
            return self.sample(0);
        }
        if t >= self.time[n - 1] {
            return self.sample(n - 1);
        }
        // First index with time > t; the interval is [j-1, j].
        let j = self.time.partition_point(|&ti| ti <= t);
        let (t0, t1) = (self.time[j - 1], self.time[j]);
        let w = (t - t0) / (t1 - t0);
        let a = self.sample(j - 1);
        let b = self.sample(j);
        std::array::from_fn(|c| a[c] + w * (b[c] - a[c]))
    }

    /// Resamples onto `t = 0, dt, 2dt, …` up to the last sample time (inclusive, within
    /// a millionth of a step) by linear interpolation.
    pub fn resample(&self, dt: f64) -> Result<Self> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::invalid(
                "dt",
                format!("{dt} is not a positive time step"),
            ));
        }
        let steps = (self.duration() / dt + 1e-6).floor() as usize;
        let mut out = LoadHistory::zeros(steps + 1, dt);
        for i in 0..=steps {
            let v = self.at(out.time[i]);
            out.fx[i] = v[0];
            out.fy[i] = v[1];
            out.mx[i] = v[2];
            out.my[i] = v[3];
        }
        Ok(out)
    }

    /// Reads a loads CSV: a header that names `time`, `fx`, `fy`, `mx`, `my` (in any order;
    /// other columns are ignored), then one row per sample. Blank lines and lines starting
    /// with `#` are skipped.
    pub fn read_csv(path: &Path) -> Result<Self> {
        let table = CsvTable::read(path, Some(&["time", "fx", "fy", "mx", "my"]))?;
        let mut cols = Vec::with_capacity(5);
        for name in ["time", "fx", "fy", "mx", "my"] {
            let idx = table.column(name).ok_or_else(|| {
                Error::parse(
                    path,
                    table.header_line,
                    format!(
                        "missing column `{name}` (header has: {})",
                        table.names.join(",")
                    ),
                )
            })?;
            cols.push(table.values_of(idx));
        }
        let my = cols.pop().unwrap_or_default();
        let mx = cols.pop().unwrap_or_default();
        let fy = cols.pop().unwrap_or_default();
        let fx = cols.pop().unwrap_or_default();
        let time = cols.pop().unwrap_or_default();
        let h = LoadHistory {
            time,
            fx,
            fy,
            mx,
            my,
        };
        if let Some(d) = h.defect() {
            // Name the line: sample i sits on data line i.
            let line = d
                .sample
                .and_then(|i| table.lines.get(i).copied())
                .unwrap_or(0);
            return Err(Error::parse(
                path,
                line,
                format!("`{}`: {}", d.field, d.requirement),
            ));
        }
        Ok(h)
    }

    /// Writes the history as CSV with header `time,fx,fy,mx,my` (atomically).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        atomic_write(path, |w| {
            writeln!(w, "time,fx,fy,mx,my")?;
            let mut f = FloatWriter::new();
            for i in 0..self.len() {
                f.row(
                    w,
                    [self.time[i], self.fx[i], self.fy[i], self.mx[i], self.my[i]].into_iter(),
                )?;
            }
            Ok(())
        })
    }
}

/// What is wrong with a load history: the channel, the sample (when one sample is at fault)
/// and the requirement it breaks.
struct Defect {
    field: &'static str,
    sample: Option<usize>,
    requirement: String,
}

impl Defect {
    fn new(field: &'static str, sample: Option<usize>, requirement: String) -> Self {
        Self {
            field,
            sample,
            requirement,
        }
    }
}

/// A nodal response history: one row per output time, named columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Output times (s).
    pub time: Vec<f64>,
    /// Column names after `time`, e.g. `x1..x31, y1..y31`.
    pub columns: Vec<String>,
    /// Row-major values: `time.len() × columns.len()`.
    pub values: Vec<f64>,
}

/// The standard displacement column names for `nodes` nodes: `x1..xN, y1..yN`.
pub fn displacement_columns(nodes: usize) -> Vec<String> {
    let mut names: Vec<String> = (1..=nodes).map(|i| format!("x{i}")).collect();
    names.extend((1..=nodes).map(|i| format!("y{i}")));
    names
}

impl Response {
    /// Number of rows (output times).
    pub fn rows(&self) -> usize {
        self.time.len()
    }

    /// Row `i` (all columns after time).
    ///
    /// # Panics
    /// If `i >= self.rows()`.
    pub fn row(&self, i: usize) -> &[f64] {
        let c = self.columns.len();
        &self.values[i * c..(i + 1) * c]
    }

    /// Index of a named column.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// One column as a vector, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.column_index(name)?;
        let c = self.columns.len();
        Some((0..self.rows()).map(|i| self.values[i * c + j]).collect())
    }

    /// Number of nodes, from the `x1..xN` displacement columns.
    pub fn nodes(&self) -> usize {
        (1..)
            .take_while(|i| self.column_index(&format!("x{i}")).is_some())
            .count()
    }

    /// The displacement block `x1..xN, y1..yN` as a row-major `rows × 2N` matrix.
    pub fn displacements(&self) -> Result<Vec<f64>> {
        let n = self.nodes();
        if n == 0 {
            return Err(Error::invalid("response", "no displacement columns x1.."));
        }
        let idx: Vec<usize> = displacement_columns(n)
            .iter()
            .map(|name| {
                self.column_index(name)
                    .ok_or_else(|| Error::invalid("response", format!("missing column `{name}`")))
            })
            .collect::<Result<_>>()?;
        let mut out = Vec::with_capacity(self.rows() * idx.len());
        for i in 0..self.rows() {
            let r = self.row(i);
            out.extend(idx.iter().map(|&j| r[j]));
        }
        Ok(out)
    }

    /// Writes CSV (header `time,<columns>`) or, when the path ends in `.npy`, a
    /// `float64` array `(rows, 1 + columns)` with time first. Atomic.
    pub fn write(&self, path: &Path) -> Result<()> {
        if is_npy(path) {
            self.write_npy(path)
        } else {
            self.write_csv(path)
        }
    }

    /// Writes CSV with header `time,<columns>` (atomically).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let c = self.columns.len();
        atomic_write(path, |w| {
            write!(w, "time")?;
            for name in &self.columns {
                write!(w, ",{name}")?;
            }
            writeln!(w)?;
            let mut f = FloatWriter::new();
            for i in 0..self.rows() {
                let row = &self.values[i * c..(i + 1) * c];
                f.row(w, std::iter::once(self.time[i]).chain(row.iter().copied()))?;
            }
            Ok(())
        })
    }

    /// Writes `.npy`: C-order `float64`, shape `(rows, 1 + columns)`, time first (atomically).
    pub fn write_npy(&self, path: &Path) -> Result<()> {
        use npyz::WriterBuilder;
        let c = self.columns.len();
        atomic_write(path, |w| {
            let mut npy = npyz::WriteOptions::new()
                .default_dtype()
                .shape(&[self.rows() as u64, (c + 1) as u64])
                .writer(w)
                .begin_nd()?;
            for i in 0..self.rows() {
                npy.push(&self.time[i])?;
                for v in &self.values[i * c..(i + 1) * c] {
                    npy.push(v)?;
                }
            }
            npy.finish()
        })
    }

    /// Reads a response written by [`Response::write`]. A CSV names its columns; an
    /// `.npy` file must be `(rows, 1 + 2N)`: time, then `x1..xN, y1..yN`.
    pub fn read(path: &Path) -> Result<Self> {
        if is_npy(path) {
            return Self::read_npy(path);
        }
        let table = CsvTable::read(path, None)?;
        let t = table
            .column("time")
            .ok_or_else(|| Error::parse(path, table.header_line, "missing column `time`"))?;
        if t != 0 {
            return Err(Error::parse(
                path,
                table.header_line,
                "`time` must be the first column",
            ));
        }
        let c = table.names.len() - 1;
        let rows = table.rows;
        let mut time = Vec::with_capacity(rows);
        let mut values = Vec::with_capacity(rows * c);
        for i in 0..rows {
            let r = &table.data[i * (c + 1)..(i + 1) * (c + 1)];
            time.push(r[0]);
            values.extend_from_slice(&r[1..]);
        }
        Ok(Response {
            time,
            columns: table.names[1..].to_vec(),
            values,
        })
    }

    fn read_npy(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let npy = npyz::NpyFile::new(BufReader::new(file))
            .map_err(|e| Error::parse(path, 0, format!("not a .npy file: {e}")))?;
        let shape = npy.shape().to_vec();
        let (rows, cols) = match shape[..] {
            [r, c] if c >= 3 && c % 2 == 1 => (r as usize, c as usize),
            _ => {
                return Err(Error::parse(
                    path,
                    0,
                    format!("shape {shape:?}; expected (rows, 1 + 2·nodes)"),
                ))
            }
        };
        if npy.order() != npyz::Order::C {
            return Err(Error::parse(
                path,
                0,
                "Fortran-order arrays are not supported",
            ));
        }
        let data: Vec<f64> = npy
            .into_vec()
            .map_err(|e| Error::parse(path, 0, format!("expected float64 data: {e}")))?;
        let c = cols - 1;
        let mut time = Vec::with_capacity(rows);
        let mut values = Vec::with_capacity(rows * c);
        for i in 0..rows {
            let r = &data[i * cols..(i + 1) * cols];
            time.push(r[0]);
            values.extend_from_slice(&r[1..]);
        }
        Ok(Response {
            time,
            columns: displacement_columns(c / 2),
            values,
        })
    }
}

fn is_npy(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// Largest input file read (bytes): a 3600 s response at 50 Hz with every column group of
/// the default pile is ~0.2 GB, a 1 kHz load history of the same length ~0.2 GB; anything
/// bigger is refused before it is read, instead of filling the memory.
pub const MAX_FILE_BYTES: u64 = 2 << 30;

/// Longest accepted line (bytes): a response row of 1000 nodes with every column group is
/// ~0.1 MB. Bounds the memory a file without line breaks can take.
pub const MAX_LINE_BYTES: usize = 4 << 20;

/// Longest accepted CSV cell or column name (bytes) that is parsed; a number needs ~25.
pub const MAX_CELL_BYTES: usize = 256;

/// Longest excerpt of input quoted in an error message (characters).
pub const EXCERPT_CHARS: usize = 40;

/// At most [`EXCERPT_CHARS`] characters of `text`, control characters escaped, with `…`
/// when cut: error messages never echo a whole (possibly huge or binary) input.
pub fn excerpt(text: &str) -> String {
    let mut out = String::new();
    let mut chars = text.chars();
    for c in chars.by_ref().take(EXCERPT_CHARS) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if chars.next().is_some() {
        out.push('…');
    }
    out
}

fn parse_number(field: &str) -> Option<f64> {
    if field.len() > MAX_CELL_BYTES {
        return None;
    }
    field.parse().ok()
}

/// Text of one line: UTF-8 when it is valid UTF-8, otherwise Latin-1 (ISO 8859-1, every
/// byte one character), the encoding FAST v7/v8 write their unit rows in (`kN·m`).
pub fn decode_line(bytes: &[u8]) -> std::borrow::Cow<'_, str> {
    match std::str::from_utf8(bytes) {
        Ok(s) => std::borrow::Cow::Borrowed(s),
        Err(_) => std::borrow::Cow::Owned(bytes.iter().map(|&b| char::from(b)).collect()),
    }
}

/// Reads a text file line by line within [`MAX_FILE_BYTES`] and [`MAX_LINE_BYTES`]:
/// lines are decoded by [`decode_line`], a UTF-8 byte-order mark at the start is dropped,
/// `\r\n` endings are accepted, and an oversized file or line is an error naming it.
pub struct BoundedLines {
    path: PathBuf,
    reader: BufReader<File>,
    buf: Vec<u8>,
    line: usize,
}

impl BoundedLines {
    /// Opens `path`, refusing a file larger than [`MAX_FILE_BYTES`].
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
        if size > MAX_FILE_BYTES {
            return Err(Error::parse(
                path,
                0,
                format!("file of {size} bytes is larger than the {MAX_FILE_BYTES} bytes accepted"),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader: BufReader::with_capacity(1 << 16, file),
            buf: Vec::new(),
            line: 0,
        })
    }

    /// The next line and its 1-based number, `None` at the end of the file.
    pub fn next_line(&mut self) -> Result<Option<(usize, std::borrow::Cow<'_, str>)>> {
        self.buf.clear();
        loop {
            let chunk = self
                .reader
                .fill_buf()
                .map_err(|e| Error::io(&self.path, e))?;
            if chunk.is_empty() {
                if self.buf.is_empty() {
                    return Ok(None);
                }
                break;
            }
            let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i + 1, true),
                None => (chunk.len(), false),
            };
            if self.buf.len() + take > MAX_LINE_BYTES + 1 {
                let start = String::from_utf8_lossy(&self.buf).into_owned();
                return Err(Error::parse(
                    &self.path,
                    self.line + 1,
                    format!(
                        "line longer than {MAX_LINE_BYTES} bytes (starts `{}`)",
                        excerpt(&start)
                    ),
                ));
            }
            self.buf.extend_from_slice(&chunk[..take]);
            self.reader.consume(take);
            if done {
                break;
            }
        }
        self.line += 1;
        let mut bytes = &self.buf[..];
        if let Some(b) = bytes.strip_suffix(b"\n") {
            bytes = b;
        }
        if let Some(b) = bytes.strip_suffix(b"\r") {
            bytes = b;
        }
        if self.line == 1 {
            if let Some(b) = bytes.strip_prefix("\u{feff}".as_bytes()) {
                bytes = b;
            }
        }
        Ok(Some((self.line, decode_line(bytes))))
    }
}

/// Largest model or case file (TOML) read (bytes); such files are a few kB.
pub const MAX_TOML_BYTES: u64 = 16 << 20;

/// Reads a whole text file of at most `max_bytes` (UTF-8, a leading byte-order mark
/// dropped); a larger or non-UTF-8 file is an error naming it, and nothing beyond the limit
/// is read.
pub fn read_text(path: &Path, max_bytes: u64) -> Result<String> {
    use std::io::Read as _;
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut bytes = Vec::new();
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max_bytes {
        return Err(Error::parse(
            path,
            0,
            format!("file larger than the {max_bytes} bytes accepted"),
        ));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, line, "not UTF-8 text")
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    })
}

/// The first line of `path` that is neither blank nor a `#` comment, trimmed (read within
/// the limits of [`BoundedLines`]); `None` for a file without one.
pub fn first_content_line(path: &Path) -> Result<Option<String>> {
    let mut lines = BoundedLines::open(path)?;
    while let Some((_, line)) = lines.next_line()? {
        let l = line.trim();
        if !l.is_empty() && !l.starts_with('#') {
            return Ok(Some(l.to_string()));
        }
    }
    Ok(None)
}

/// A numeric CSV table: header names and row-major values, with the file line of every
/// data row kept for error messages.
struct CsvTable {
    names: Vec<String>,
    /// Whether each column was parsed into `data` (the others were skipped).
    stored: Vec<bool>,
    header_line: usize,
    data: Vec<f64>,
    rows: usize,
    /// 1-based file line of each data row.
    lines: Vec<usize>,
}

impl CsvTable {
    /// Reads the table; cells of columns not in `wanted` (all columns when `None`) are
    /// counted but never parsed, so an extra column may hold anything.
    fn read(path: &Path, wanted: Option<&[&str]>) -> Result<Self> {
        let mut reader = BoundedLines::open(path)?;
        let mut names: Option<Vec<String>> = None;
        let mut parsed: Vec<bool> = Vec::new();
        let mut header_line = 0;
        let mut data = Vec::new();
        let mut lines = Vec::new();
        while let Some((lineno, line)) = reader.next_line()? {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            match &names {
                None => {
                    let n: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
                    if n.iter().any(|s| s.is_empty()) {
                        return Err(Error::parse(path, lineno, "empty column name in header"));
                    }
                    if let Some(long) = n.iter().find(|s| s.len() > MAX_CELL_BYTES) {
                        return Err(Error::parse(
                            path,
                            lineno,
                            format!(
                                "column name `{}` is longer than {MAX_CELL_BYTES} bytes",
                                excerpt(long)
                            ),
                        ));
                    }
                    parsed = n
                        .iter()
                        .map(|c| wanted.is_none_or(|w| w.contains(&c.as_str())))
                        .collect();
                    names = Some(n);
                    header_line = lineno;
                }
                Some(n) => {
                    let mut got = 0;
                    for (j, field) in line.split(',').enumerate() {
                        got += 1;
                        if !parsed.get(j).copied().unwrap_or(false) {
                            continue;
                        }
                        let field = field.trim();
                        let column = n.get(j).map(String::as_str).unwrap_or("?");
                        let v: f64 = parse_number(field).ok_or_else(|| {
                            Error::parse(
                                path,
                                lineno,
                                format!("column `{column}`: `{}` is not a number", excerpt(field)),
                            )
                        })?;
                        if !v.is_finite() {
                            return Err(Error::parse(
                                path,
                                lineno,
                                format!("column `{column}`: `{}` is not finite", excerpt(field)),
                            ));
                        }
                        data.push(v);
                    }
                    if got != n.len() {
                        return Err(Error::parse(
                            path,
                            lineno,
                            format!("{got} fields, but the header has {}", n.len()),
                        ));
                    }
                    lines.push(lineno);
                }
            }
        }
        let names = names.ok_or_else(|| Error::parse(path, 0, "empty file: no header"))?;
        let rows = lines.len();
        let stored = names
            .iter()
            .map(|c| wanted.is_none_or(|w| w.contains(&c.as_str())))
            .collect();
        Ok(CsvTable {
            names,
            stored,
            header_line,
            data,
            rows,
            lines,
        })
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The values of column `j`, which must be one of the parsed columns.
    fn values_of(&self, j: usize) -> Vec<f64> {
        let c = self.stored.iter().filter(|&&s| s).count();
        let k = self.stored[..j].iter().filter(|&&s| s).count();
        (0..self.rows).map(|i| self.data[i * c + k]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp() -> tempfile::TempDir {
        tempfile::tempdir().expect("temporary directory")
    }

    fn sample_history() -> LoadHistory {
        LoadHistory::new(
            vec![0.0, 0.5, 1.25],
            vec![1.0, -2.0, 3.5e6],
            vec![0.0, 0.1, 0.2],
            vec![-1e8, 0.0, 1e8],
            vec![1.0 / 3.0, 2.0, 3.0],
        )
        .expect("valid history")
    }

    #[test]
    fn loads_csv_round_trip_is_exact() {
        let dir = tmp();
        let p = dir.path().join("loads.csv");
        let h = sample_history();
        h.write_csv(&p).unwrap();
        assert_eq!(LoadHistory::read_csv(&p).unwrap(), h);
    }

    #[test]
    fn loads_columns_in_any_order_and_extra_columns_ignored() {
        let dir = tmp();
        let p = dir.path().join("l.csv");
        std::fs::write(
            &p,
            "# comment\nmy,extra,time,fx,fy,mx\n4,9,0,1,2,3\n8,9,1,5,6,7\n",
        )
        .unwrap();
        let h = LoadHistory::read_csv(&p).unwrap();
        assert_eq!(h.time, vec![0.0, 1.0]);
        assert_eq!(h.fx, vec![1.0, 5.0]);
        assert_eq!(h.my, vec![4.0, 8.0]);
    }

    #[test]
    fn missing_column_names_file_and_header_line() {
        let dir = tmp();
        let p = dir.path().join("bad.csv");
        std::fs::write(&p, "\ntime,fx,fy,mx\n0,1,2,3\n").unwrap();
        let e = LoadHistory::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("bad.csv:2") && e.contains("`my`"), "{e}");
    }

    #[test]
    fn nan_and_garbage_name_the_line() {
        let dir = tmp();
        let p = dir.path().join("nan.csv");
        std::fs::write(&p, "time,fx,fy,mx,my\n0,1,2,3,4\n1,NaN,2,3,4\n").unwrap();
        let e = LoadHistory::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("nan.csv:3") && e.contains("fx"), "{e}");
        std::fs::write(&p, "time,fx,fy,mx,my\n0,1,2,3,4\n1,x,2,3,4\n").unwrap();
        let e = LoadHistory::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains(":3") && e.contains("not a number"), "{e}");
        std::fs::write(&p, "time,fx,fy,mx,my\n0,1,2,3,4\n1,2,3\n").unwrap();
        let e = LoadHistory::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains(":3") && e.contains("3 fields"), "{e}");
    }

    #[test]
    fn non_increasing_time_names_the_line() {
        let dir = tmp();
        let p = dir.path().join("t.csv");
        std::fs::write(&p, "time,fx,fy,mx,my\n0,0,0,0,0\n1,0,0,0,0\n\n1,0,0,0,0\n").unwrap();
        let e = LoadHistory::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("t.csv:5") && e.contains("increasing"), "{e}");
    }

    #[test]
    fn interpolation_matches_hand_values() {
        let h = sample_history();
        // Midway between samples 0 and 1 (t = 0.25): fx = (1 + -2)/2.
        assert_eq!(h.at(0.25)[0], -0.5);
        // Held beyond the ends.
        assert_eq!(h.at(-1.0), h.sample(0));
        assert_eq!(h.at(9.0), h.sample(2));
        let r = h.resample(0.25).unwrap();
        assert_eq!(r.len(), 6);
        assert_eq!(r.sample(2), h.sample(1));
        assert_eq!(r.sample(5), h.sample(2));
    }

    fn sample_response() -> Response {
        Response {
            time: vec![0.0, 0.02],
            columns: displacement_columns(2),
            values: vec![0.0, 1e-3, -2e-3, 0.5, 1.0, 2.0, 3.0, 4.0],
        }
    }

    #[test]
    fn response_round_trips_csv_and_npy() {
        let dir = tmp();
        let r = sample_response();
        for name in ["r.csv", "r.npy"] {
            let p = dir.path().join(name);
            r.write(&p).unwrap();
            assert_eq!(Response::read(&p).unwrap(), r, "{name}");
        }
        assert_eq!(r.nodes(), 2);
        assert_eq!(r.column("y1").unwrap(), vec![-2e-3, 3.0]);
        assert_eq!(r.displacements().unwrap(), r.values);
    }

    #[test]
    fn atomic_write_leaves_nothing_on_failure() {
        let dir = tmp();
        let p = dir.path().join("out.csv");
        std::fs::write(&p, "old").unwrap();
        let e = atomic_write(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary file removed");
    }

    #[test]
    fn a_panic_while_writing_leaves_no_temporary_file() {
        let dir = tmp();
        let p = dir.path().join("r.csv");
        let r = std::panic::catch_unwind(|| {
            let _ = atomic_write(&p, |w| {
                w.write_all(b"half")?;
                panic!("writer failed");
            });
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn temporary_names_are_unique_and_stale_ones_are_removed() {
        let a = unique_tag();
        let b = unique_tag();
        assert_ne!(a, b);
        let dir = tmp();
        let host = host_name();
        // A killed run on this host (PID far above any pid_max), one of an unknown host that
        // may still be alive, and another file's leftover: only the first goes.
        let dead = format!(".r.csv.tmp-{host}-4294967290-00000000000000aa");
        let foreign = ".r.csv.tmp-elsewhere-7-00000000000000bb".to_string();
        let other = format!(".q.csv.tmp-{host}-4294967290-00000000000000cc");
        for n in [&dead, &foreign, &other] {
            std::fs::write(dir.path().join(n), "x").unwrap();
        }
        atomic_write(&dir.path().join("r.csv"), |w| w.write_all(b"ok")).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut want = vec![foreign, other, "r.csv".to_string()];
        want.sort();
        assert_eq!(left, want);
    }

    #[test]
    fn lines_are_bounded_decoded_and_stripped_of_a_bom() {
        let dir = tmp();
        let p = dir.path().join("t.txt");
        let mut bytes = "\u{feff}a,b\r\n".as_bytes().to_vec();
        bytes.extend_from_slice(b"kN\xb7m\n");
        std::fs::write(&p, &bytes).unwrap();
        let mut r = BoundedLines::open(&p).unwrap();
        assert_eq!(
            r.next_line().unwrap().map(|(n, l)| (n, l.into_owned())),
            Some((1, "a,b".into()))
        );
        assert_eq!(
            r.next_line().unwrap().map(|(n, l)| (n, l.into_owned())),
            Some((2, "kN\u{b7}m".into()))
        );
        assert!(r.next_line().unwrap().is_none());
        std::fs::write(&p, vec![b'x'; MAX_LINE_BYTES + 10]).unwrap();
        let e = BoundedLines::open(&p)
            .unwrap()
            .next_line()
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.txt:1") && e.contains("line longer"), "{e}");
        assert!(e.len() < 200, "{e}");
        assert_eq!(excerpt("ab\0c"), "ab\\u{0}c");
        assert!(excerpt(&"z".repeat(1000)).ends_with('…'));
    }
}

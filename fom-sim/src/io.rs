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
/// which is flushed, synced and then renamed over `path`. On any error the temporary file
/// is removed and `path` is left as it was.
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
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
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
        let table = CsvTable::read(path)?;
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
            for i in 0..self.len() {
                writeln!(
                    w,
                    "{},{},{},{},{}",
                    self.time[i], self.fx[i], self.fy[i], self.mx[i], self.my[i]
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
            for i in 0..self.rows() {
                write!(w, "{}", self.time[i])?;
                for v in &self.values[i * c..(i + 1) * c] {
                    write!(w, ",{v}")?;
                }
                writeln!(w)?;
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
        let table = CsvTable::read(path)?;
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

/// A numeric CSV table: header names and row-major values, with the file line of every
/// data row kept for error messages.
struct CsvTable {
    names: Vec<String>,
    header_line: usize,
    data: Vec<f64>,
    rows: usize,
    /// 1-based file line of each data row.
    lines: Vec<usize>,
}

impl CsvTable {
    fn read(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let reader = BufReader::new(file);
        let mut names: Option<Vec<String>> = None;
        let mut header_line = 0;
        let mut data = Vec::new();
        let mut lines = Vec::new();
        for (k, line) in reader.lines().enumerate() {
            let lineno = k + 1;
            let line = line.map_err(|e| Error::io(path, e))?;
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
                    names = Some(n);
                    header_line = lineno;
                }
                Some(n) => {
                    let before = data.len();
                    for (j, field) in line.split(',').enumerate() {
                        let field = field.trim();
                        let v: f64 = field.parse().map_err(|_| {
                            Error::parse(
                                path,
                                lineno,
                                format!(
                                    "column `{}`: `{field}` is not a number",
                                    n.get(j).map(String::as_str).unwrap_or("?")
                                ),
                            )
                        })?;
                        if !v.is_finite() {
                            return Err(Error::parse(
                                path,
                                lineno,
                                format!(
                                    "column `{}`: `{field}` is not finite",
                                    n.get(j).map(String::as_str).unwrap_or("?")
                                ),
                            ));
                        }
                        data.push(v);
                    }
                    let got = data.len() - before;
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
        Ok(CsvTable {
            names,
            header_line,
            data,
            rows,
            lines,
        })
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    fn values_of(&self, j: usize) -> Vec<f64> {
        let c = self.names.len();
        (0..self.rows).map(|i| self.data[i * c + j]).collect()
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
}

//! Host side of the model file (feature `std`): an owned [`ModelSpec`], the [`encode`]r that
//! writes format v1 (quantising for int8), the [`decode`]r that reads any valid file back, and a
//! seeded generator of random but realistic models and forcing for tests, benchmarks and the
//! firmware check until rom-train delivers a trained model.
//!
//! rom-train exports through this module: fill a [`ModelSpec`] (weights row-major `[out][in]`
//! like PyTorch's `Linear.weight`, LSTM gate blocks i, f, g, o) and call [`encode`].

use std::string::String;
use std::vec::Vec;

use crate::error::{postcard_kind, Error};
use crate::format::{
    crc32, parse, Activation, Dims, ModelFile, Parsed, Precision, WireBlob, WireDense, WireLstm,
    WireMatrix, FORMAT_VERSION, MAGIC,
};

/// Everything a model file holds, owned and with run-time sizes; the quantities and names of
/// docs/rom-math.md. Matrices are row-major `[out][in]` `Vec<f32>`s.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// Layer sizes.
    pub dims: Dims,
    /// Sample period, seconds (> 0).
    pub dt_s: f32,
    /// `output` DOF names in output order (study: [`study_dof_names`]); each non-empty printable
    /// ASCII without spaces.
    pub dof_names: Vec<String>,
    /// `forcing` offsets, N or N·m: `s = (u − forcing_offset) / forcing_scale`.
    pub forcing_offset: Vec<f32>,
    /// `forcing` scales (> 0), N or N·m.
    pub forcing_scale: Vec<f32>,
    /// `latent` offsets: `ẑ = (z − latent_offset) / latent_scale`.
    pub latent_offset: Vec<f32>,
    /// `latent` scales (> 0).
    pub latent_scale: Vec<f32>,
    /// `output` offsets, m: `x = x̂ · output_scale + output_offset`.
    pub output_offset: Vec<f32>,
    /// `output` scales (> 0), m.
    pub output_scale: Vec<f32>,
    /// `latent` values of the structure at rest, in the bottleneck's units, each in [−1, 1].
    pub z_init: Vec<f32>,
    /// LSTM input weights `[4·hidden][forcing + latent]` (scaled forcing columns first).
    pub w_ih: Vec<f32>,
    /// LSTM recurrent weights `[4·hidden][hidden]`.
    pub w_hh: Vec<f32>,
    /// LSTM bias `[4·hidden]` (PyTorch's `b_ih + b_hh`).
    pub b: Vec<f32>,
    /// Linear head `[latent][hidden]`.
    pub w_head: Vec<f32>,
    /// Head bias `[latent]`.
    pub b_head: Vec<f32>,
    /// Decoder hidden layer (tanh) `[dec_hidden][latent]`.
    pub w_dec1: Vec<f32>,
    /// Decoder hidden bias `[dec_hidden]`.
    pub b_dec1: Vec<f32>,
    /// Decoder output layer (linear) `[output][dec_hidden]`.
    pub w_dec2: Vec<f32>,
    /// Decoder output bias `[output]`.
    pub b_dec2: Vec<f32>,
}

/// Names of the study's outputs: `x1`..`x31` then `y1`..`y31` (node 1 at the mudline).
pub fn study_dof_names() -> Vec<String> {
    dof_names_for(62)
}

/// `x1`..`x⌈n/2⌉` then `y1`..`y⌊n/2⌋`; for 62 the study's names.
fn dof_names_for(n: usize) -> Vec<String> {
    let nx = n.div_ceil(2);
    (1..=nx)
        .map(|i| format!("x{i}"))
        .chain((1..=n - nx).map(|i| format!("y{i}")))
        .collect()
}

/// Per-row symmetric int8 quantisation: `scale[r] = max_k |w[r][k]| / 127` (1 for an all-zero
/// row), `q[r][k] = round(w[r][k] / scale[r])` clamped to ±127.
fn quantise(w: &[f32], cols: usize) -> (Vec<u8>, Vec<f32>) {
    let mut q = Vec::with_capacity(w.len());
    let mut scales = Vec::new();
    for row in w.chunks(cols.max(1)) {
        let max = row
            .iter()
            .fold(0.0f32, |m, v| libm::fmaxf(m, libm::fabsf(*v)));
        let scale = if max > 0.0 { max / 127.0 } else { 1.0 };
        scales.push(scale);
        q.extend(row.iter().map(|v| {
            let r = libm::fminf(libm::fmaxf(libm::roundf(v / scale), -127.0), 127.0);
            (r as i8) as u8
        }));
    }
    (q, scales)
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A weight matrix as it goes on the wire: (values, row scales).
fn wire_matrix(w: &[f32], cols: usize, precision: Precision) -> (Vec<u8>, Vec<u8>) {
    match precision {
        Precision::F32 => (le_bytes(w), Vec::new()),
        Precision::Int8 => {
            let (q, s) = quantise(w, cols);
            (q, le_bytes(&s))
        }
    }
}

impl ModelSpec {
    /// `(name, values, expected length)` of every array, in file order.
    fn arrays(&self) -> [(&'static str, &[f32], usize); 16] {
        let [f, l, h, d, o] = self.dims.usizes().map(|(_, v)| v);
        [
            ("forcing_offset", &self.forcing_offset, f),
            ("forcing_scale", &self.forcing_scale, f),
            ("latent_offset", &self.latent_offset, l),
            ("latent_scale", &self.latent_scale, l),
            ("output_offset", &self.output_offset, o),
            ("output_scale", &self.output_scale, o),
            ("z_init", &self.z_init, l),
            ("w_ih", &self.w_ih, 4 * h * (f + l)),
            ("w_hh", &self.w_hh, 4 * h * h),
            ("b", &self.b, 4 * h),
            ("w_head", &self.w_head, l * h),
            ("b_head", &self.b_head, l),
            ("w_dec1", &self.w_dec1, d * l),
            ("b_dec1", &self.b_dec1, d),
            ("w_dec2", &self.w_dec2, o * d),
            ("b_dec2", &self.b_dec2, o),
        ]
    }

    /// Checks that every array has the length its dimensions imply (in elements).
    fn check_lengths(&self) -> Result<(), Error> {
        for (field, value) in self.dims.usizes() {
            if value == 0 || value > u16::MAX as usize {
                return Err(Error::InvalidDimension { field, value });
            }
        }
        for (field, v, n) in self.arrays() {
            if v.len() != n {
                return Err(Error::BadLength {
                    field,
                    expected: n,
                    found: v.len(),
                });
            }
        }
        if self.dof_names.len() != self.dims.output as usize {
            return Err(Error::BadDofNames {
                reason: "number of names differs from the output dimension",
            });
        }
        Ok(())
    }

    /// This spec with every weight matrix replaced by its int8 round trip `scale[r] · q[r][k]`:
    /// the weights an int8 file of this spec computes with (biases and scalings unchanged).
    pub fn quantised(&self) -> ModelSpec {
        let [f, l, h, d, _] = self.dims.usizes().map(|(_, v)| v);
        let dq = |w: &[f32], cols: usize| -> Vec<f32> {
            let (q, s) = quantise(w, cols);
            q.chunks(cols.max(1))
                .zip(s)
                .flat_map(|(row, s)| row.iter().map(move |&b| s * f32::from(b as i8)))
                .collect()
        };
        ModelSpec {
            w_ih: dq(&self.w_ih, f + l),
            w_hh: dq(&self.w_hh, h),
            w_head: dq(&self.w_head, h),
            w_dec1: dq(&self.w_dec1, l),
            w_dec2: dq(&self.w_dec2, d),
            ..self.clone()
        }
    }

    /// A valid random model in realistic ranges, the same for the same `seed` and `dims` on every
    /// platform and release (own SplitMix64 generator, independent of `rand`'s versions).
    ///
    /// Ranges: LSTM weights and biases U(±1.5/√hidden) with the forget-gate bias block shifted by
    /// +1 (PyTorch init, widened as training does), head U(±2/√hidden), `dec1` U(±1.5) with bias
    /// U(±0.5), `dec2` U(±1.5/√dec_hidden) with bias U(±0.1); forcing scales 2–8 MN for the
    /// first half of the channels (forces) and 50–200 MN·m for the rest (moments), offsets within
    /// ±10 % of the scale; latent offsets U(±0.2), scales U(0.15, 0.5), `z_init` U(±0.3); output
    /// scales decaying with depth from 5 cm at the mudline to 0.2 mm at the pile tip; dt 0.05 s.
    ///
    /// # Panics
    /// If a dimension is 0.
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let a = ModelSpec::random(3, Dims::STUDY);
    /// assert_eq!(a, ModelSpec::random(3, Dims::STUDY));
    /// assert_eq!(a.w_hh.len(), 4 * 45 * 45);
    /// assert_ne!(a, ModelSpec::random(4, Dims::STUDY));
    /// ```
    pub fn random(seed: u64, dims: Dims) -> ModelSpec {
        let [f, l, h, d, o] = dims.usizes().map(|(_, v)| v);
        assert!(
            f > 0 && l > 0 && h > 0 && d > 0 && o > 0,
            "ModelSpec::random: every dimension must be at least 1, got {dims:?}"
        );
        let mut rng = SplitMix64(seed);
        let mut uni = |n: usize, k: f64| -> Vec<f32> {
            (0..n).map(|_| (k * rng.symmetric()) as f32).collect()
        };
        let kh = 1.5 / (h as f64).sqrt();
        let w_ih = uni(4 * h * (f + l), kh);
        let w_hh = uni(4 * h * h, kh);
        let mut b = uni(4 * h, kh);
        for v in b.iter_mut().skip(h).take(h) {
            *v += 1.0;
        }
        let w_head = uni(l * h, 2.0 / (h as f64).sqrt());
        let b_head = uni(l, 0.1);
        let w_dec1 = uni(d * l, 1.5);
        let b_dec1 = uni(d, 0.5);
        let w_dec2 = uni(o * d, 1.5 / (d as f64).sqrt());
        let b_dec2 = uni(o, 0.1);
        let latent_offset = uni(l, 0.2);
        let z_init = uni(l, 0.3);

        let mut r = SplitMix64(seed ^ 0x5eed_5ca1_e500_0000);
        let forcing_scale: Vec<f32> = (0..f)
            .map(|c| {
                let (lo, hi) = if 2 * c < f {
                    (2.0e6, 8.0e6)
                } else {
                    (5.0e7, 2.0e8)
                };
                (lo + (hi - lo) * r.unit()) as f32
            })
            .collect();
        let forcing_offset = forcing_scale
            .iter()
            .map(|&s| (0.1 * f64::from(s) * r.symmetric()) as f32)
            .collect();
        let latent_scale = (0..l).map(|_| (0.15 + 0.35 * r.unit()) as f32).collect();
        let half = o.div_ceil(2);
        let output_scale: Vec<f32> = (0..o)
            .map(|i| {
                let depth = (i % half) as f64 / half as f64;
                (0.05 * (1.0 - depth).powi(2) + 2.0e-4) as f32
            })
            .collect();
        let output_offset = output_scale
            .iter()
            .map(|&s| (0.1 * f64::from(s) * r.symmetric()) as f32)
            .collect();
        ModelSpec {
            dims,
            dt_s: 0.05,
            dof_names: dof_names_for(o),
            forcing_offset,
            forcing_scale,
            latent_offset,
            latent_scale,
            output_offset,
            output_scale,
            z_init,
            w_ih,
            w_hh,
            b,
            w_head,
            b_head,
            w_dec1,
            b_dec1,
            w_dec2,
            b_dec2,
        }
    }
}

/// Random physical forcing for `steps` samples, row-major `[step][channel]`, in the units of
/// `spec`'s forcing (N, N·m): per channel `offset + scale · (a₁ sin(2π f₁ t + φ₁) +
/// a₂ sin(2π f₂ t + φ₂) + 0.3 n)`, `t = k · dt_s`, with f₁ ∈ [0.05, 0.3] Hz (waves),
/// f₂ ∈ [0.3, 1.5] Hz, amplitudes a ∈ [0.3, 1.2] and n uniform in ±1, so the scaled forcing
/// spans roughly ±2.5, like a storm record normalised by its training statistics.
///
/// ```
/// use rom_infer::{random_forcing, Dims, ModelSpec};
/// let spec = ModelSpec::random(1, Dims::STUDY);
/// let u = random_forcing(9, &spec, 100);
/// assert_eq!(u.len(), 100 * 4);
/// ```
pub fn random_forcing(seed: u64, spec: &ModelSpec, steps: usize) -> Vec<f32> {
    let mut r = SplitMix64(seed);
    let channels: Vec<[f64; 6]> = (0..spec.forcing_scale.len())
        .map(|_| {
            [
                0.05 + 0.25 * r.unit(),
                0.3 + 1.2 * r.unit(),
                0.3 + 0.9 * r.unit(),
                0.3 + 0.9 * r.unit(),
                std::f64::consts::TAU * r.unit(),
                std::f64::consts::TAU * r.unit(),
            ]
        })
        .collect();
    let mut out = Vec::with_capacity(steps * channels.len());
    for k in 0..steps {
        let t = k as f64 * f64::from(spec.dt_s);
        for ((c, off), scale) in channels
            .iter()
            .zip(&spec.forcing_offset)
            .zip(&spec.forcing_scale)
        {
            let [f1, f2, a1, a2, p1, p2] = *c;
            let tau = std::f64::consts::TAU;
            let s = a1 * (tau * f1 * t + p1).sin()
                + a2 * (tau * f2 * t + p2).sin()
                + 0.3 * r.symmetric();
            out.push((f64::from(*off) + f64::from(*scale) * s) as f32);
        }
    }
    out
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, seedable, and fixed forever, so seeded models in
/// tests and the firmware check never change under a dependency update.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

/// Writes `spec` as a format-v1 model file with the given weight precision.
///
/// Int8 quantises each weight matrix per output row (see FORMAT.md); biases, scalings and
/// `z_init` stay f32. The result is checked with the same validator [`crate::Model::from_bytes`]
/// uses, so a file `encode` returns always loads into a model of matching dimensions.
///
/// ```
/// use rom_infer::{decode, encode, Dims, ModelSpec, Precision};
/// let spec = ModelSpec::random(5, Dims::STUDY);
/// let f32_file = encode(&spec, Precision::F32)?;
/// assert_eq!(decode(&f32_file)?, (spec.clone(), Precision::F32)); // lossless
/// let int8_file = encode(&spec, Precision::Int8)?;
/// assert!(int8_file.len() < 20 * 1024);
/// assert_eq!(decode(&int8_file)?, (spec.quantised(), Precision::Int8));
/// # Ok::<(), rom_infer::Error>(())
/// ```
pub fn encode(spec: &ModelSpec, precision: Precision) -> Result<Vec<u8>, Error> {
    spec.check_lengths()?;
    for name in &spec.dof_names {
        if name.is_empty() || !name.bytes().all(|c| c.is_ascii_graphic()) {
            return Err(Error::BadDofNames {
                reason: "names must be non-empty printable ASCII without spaces",
            });
        }
    }
    let [f, l, h, d, _] = spec.dims.usizes().map(|(_, v)| v);
    let names = spec.dof_names.join("\n");
    let v = |x: &[f32]| le_bytes(x);
    let vecs = [
        v(&spec.forcing_offset),
        v(&spec.forcing_scale),
        v(&spec.latent_offset),
        v(&spec.latent_scale),
        v(&spec.output_offset),
        v(&spec.output_scale),
        v(&spec.z_init),
        v(&spec.b),
        v(&spec.b_head),
        v(&spec.b_dec1),
        v(&spec.b_dec2),
    ];
    let mats = [
        wire_matrix(&spec.w_ih, f + l, precision),
        wire_matrix(&spec.w_hh, h, precision),
        wire_matrix(&spec.w_head, h, precision),
        wire_matrix(&spec.w_dec1, l, precision),
        wire_matrix(&spec.w_dec2, d, precision),
    ];
    let [fo, fs, lo, ls, oo, os, zi, b, bh, bd1, bd2] = &vecs;
    let [m_ih, m_hh, m_head, m_d1, m_d2] = &mats;
    fn wm((values, row_scales): &(Vec<u8>, Vec<u8>)) -> WireMatrix<'_> {
        WireMatrix {
            values: blob(values),
            row_scales: blob(row_scales),
        }
    }
    let file = ModelFile {
        magic: MAGIC,
        version: FORMAT_VERSION,
        precision,
        dims: spec.dims,
        dec_activations: [Activation::Tanh, Activation::Identity],
        dt_s: spec.dt_s,
        dof_names: &names,
        forcing_offset: blob(fo),
        forcing_scale: blob(fs),
        latent_offset: blob(lo),
        latent_scale: blob(ls),
        output_offset: blob(oo),
        output_scale: blob(os),
        z_init: blob(zi),
        lstm: WireLstm {
            w_ih: wm(m_ih),
            w_hh: wm(m_hh),
            b: blob(b),
        },
        head: WireDense {
            w: wm(m_head),
            b: blob(bh),
        },
        dec1: WireDense {
            w: wm(m_d1),
            b: blob(bd1),
        },
        dec2: WireDense {
            w: wm(m_d2),
            b: blob(bd2),
        },
    };
    let bytes = write_file(&file)?;
    parse(&bytes, None)?;
    Ok(bytes)
}

/// A blob whose padding `write_file` fills in.
fn blob(data: &[u8]) -> WireBlob<'_> {
    WireBlob { pad: &[], data }
}

/// Serialises `file` field by field exactly as postcard serialises `ModelFile` (a struct is the
/// concatenation of its fields), except that each blob's `pad` is recomputed from the current
/// offset so that its `data` starts at a multiple of 4; then appends the CRC-32.
pub(crate) fn write_file(file: &ModelFile<'_>) -> Result<Vec<u8>, Error> {
    let mut w = Vec::new();
    let put = |w: &mut Vec<u8>, v: &dyn erased::Put| v.put(w);
    put(&mut w, &file.magic)?;
    put(&mut w, &file.version)?;
    put(&mut w, &file.precision)?;
    put(&mut w, &file.dims)?;
    put(&mut w, &file.dec_activations)?;
    put(&mut w, &file.dt_s)?;
    put(&mut w, &file.dof_names)?;
    let vectors = [
        file.forcing_offset,
        file.forcing_scale,
        file.latent_offset,
        file.latent_scale,
        file.output_offset,
        file.output_scale,
        file.z_init,
    ];
    for v in vectors {
        put_blob(&mut w, v.data);
    }
    let matrix = |w: &mut Vec<u8>, m: &WireMatrix<'_>| {
        put_blob(w, m.values.data);
        put_blob(w, m.row_scales.data);
    };
    matrix(&mut w, &file.lstm.w_ih);
    matrix(&mut w, &file.lstm.w_hh);
    put_blob(&mut w, file.lstm.b.data);
    for layer in [&file.head, &file.dec1, &file.dec2] {
        matrix(&mut w, &layer.w);
        put_blob(&mut w, layer.b.data);
    }
    let crc = crc32(&w);
    w.extend_from_slice(&crc.to_le_bytes());
    Ok(w)
}

/// Postcard's unsigned varint (LEB128: 7 bits per byte, low first, high bit = more).
fn put_varint(w: &mut Vec<u8>, mut n: usize) {
    while n >= 0x80 {
        w.push((n as u8 & 0x7f) | 0x80);
        n >>= 7;
    }
    w.push(n as u8);
}

/// `pad` (varint length p ∈ 0..=3, then p zero bytes) and `data` (varint length, bytes), with p
/// chosen so `data` starts at an offset divisible by 4.
fn put_blob(w: &mut Vec<u8>, data: &[u8]) {
    let mut len = Vec::new();
    put_varint(&mut len, data.len());
    let p = (4 - (w.len() + 1 + len.len()) % 4) % 4;
    w.push(p as u8);
    w.extend(std::iter::repeat_n(0u8, p));
    w.extend_from_slice(&len);
    w.extend_from_slice(data);
}

/// Postcard serialisation of one header field behind a trait object, so `write_file` lists the
/// fields in wire order without a generic closure.
mod erased {
    use super::{postcard_kind, Error, Vec};
    pub(super) trait Put {
        fn put(&self, w: &mut Vec<u8>) -> Result<(), Error>;
    }
    impl<T: serde::Serialize> Put for T {
        fn put(&self, w: &mut Vec<u8>) -> Result<(), Error> {
            *w = postcard::to_extend(self, core::mem::take(w))
                .map_err(|e| Error::Encode(postcard_kind(e)))?;
            Ok(())
        }
    }
}

/// Reads any valid format-v1 file, whatever its dimensions, into an owned spec; int8 weights come
/// back dequantised as `scale[r] · q[r][k]` (so `decode(encode(s, Int8)) == s.quantised()`).
/// For host tools and for comparing an int8 model against a host reference.
pub fn decode(bytes: &[u8]) -> Result<(ModelSpec, Precision), Error> {
    if (bytes.as_ptr() as usize) % 4 != 0 {
        // Host convenience: copy a misaligned buffer into an aligned one.
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        let aligned: &mut [u8] = bytemuck::cast_slice_mut(&mut words);
        let aligned = aligned
            .get_mut(..bytes.len())
            .ok_or(Error::Misaligned { field: "file" })?;
        aligned.copy_from_slice(bytes);
        return decode(aligned);
    }
    let p: Parsed<'_> = parse(bytes, None)?;
    let [_, (_, l), (_, h), (_, d), _] = p.dims.usizes();
    let f = p.dims.forcing as usize;
    let v = |x: &[f32]| x.to_vec();
    let spec = ModelSpec {
        dims: p.dims,
        dt_s: p.dt_s,
        dof_names: p.dof_names.split('\n').map(String::from).collect(),
        forcing_offset: v(p.forcing_offset),
        forcing_scale: v(p.forcing_scale),
        latent_offset: v(p.latent_offset),
        latent_scale: v(p.latent_scale),
        output_offset: v(p.output_offset),
        output_scale: v(p.output_scale),
        z_init: v(p.z_init),
        w_ih: p.w_ih.dequantised(f + l),
        w_hh: p.w_hh.dequantised(h),
        b: v(p.b),
        w_head: p.w_head.dequantised(h),
        b_head: v(p.b_head),
        w_dec1: p.w_dec1.dequantised(l),
        b_dec1: v(p.b_dec1),
        w_dec2: p.w_dec2.dequantised(d),
        b_dec2: v(p.b_dec2),
    };
    Ok((spec, p.precision))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn study_names_are_x1_to_x31_then_y1_to_y31() {
        let n = study_dof_names();
        assert_eq!(n.len(), 62);
        assert_eq!((n[0].as_str(), n[30].as_str()), ("x1", "x31"));
        assert_eq!((n[31].as_str(), n[61].as_str()), ("y1", "y31"));
    }

    #[test]
    fn quantisation_error_is_at_most_half_a_step_per_entry() {
        // Symmetric rounding to the nearest multiple of scale = max|w|/127: every entry within
        // scale/2 of its original (plus f32 rounding of the product, ≤ 1 ulp of max|w|), and the
        // largest entry of each row reproduced to that ulp.
        let spec = ModelSpec::random(21, Dims::STUDY);
        let q = spec.quantised();
        let h = 45;
        for (row, qrow) in spec.w_hh.chunks(h).zip(q.w_hh.chunks(h)) {
            let max = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let step = max / 127.0;
            for (w, wq) in row.iter().zip(qrow) {
                assert!(
                    (w - wq).abs() <= 0.5 * step + max * f32::EPSILON,
                    "{w} {wq}"
                );
            }
        }
        assert_eq!(q.b, spec.b, "biases stay f32");
    }

    #[test]
    fn encode_decode_round_trips() {
        // f32 is lossless; int8 comes back as the dequantised weights; both for a non-study shape
        // (odd sizes exercise every tail path of the writer's padding).
        let dims = Dims {
            forcing: 3,
            latent: 5,
            hidden: 7,
            dec_hidden: 9,
            output: 11,
        };
        let spec = ModelSpec::random(17, dims);
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(decode(&f).unwrap(), (spec.clone(), Precision::F32));
        let q = encode(&spec, Precision::Int8).unwrap();
        assert_eq!(decode(&q).unwrap(), (spec.quantised(), Precision::Int8));
        assert_eq!(spec.dof_names.first().map(String::as_str), Some("x1"));
        assert_eq!(spec.dof_names.last().map(String::as_str), Some("y5"));
    }

    #[test]
    fn an_all_zero_row_quantises_to_zeros_with_scale_one() {
        let (q, s) = quantise(&[0.0, 0.0, 1.0, -0.5], 2);
        assert_eq!(q, vec![0, 0, 127, (-64i8) as u8]);
        assert_eq!(s, vec![1.0, 1.0 / 127.0]);
    }

    #[test]
    fn encode_rejects_inconsistent_specs() {
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.w_hh.pop();
        assert_eq!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::BadLength {
                field: "w_hh",
                expected: 8100,
                found: 8099
            }
        );
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.output_scale[3] = -1.0;
        assert_eq!(
            encode(&spec, Precision::Int8).unwrap_err(),
            Error::NonPositiveScale {
                field: "output_scale",
                index: 3
            }
        );
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.dof_names[0] = "x 1".into();
        assert!(matches!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::BadDofNames { .. }
        ));
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.w_dec2[7] = f32::NAN;
        assert_eq!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::NonFinite {
                field: "w_dec2",
                index: 7
            }
        );
    }

    #[test]
    fn file_sizes_of_the_study_architecture() {
        // Closed form: 13 812 weights (w_ih 1440, w_hh 8100, head 180, dec1 248, dec2 3844);
        // 452 f32 vector entries (forcing 2·4, latent 2·4, output 2·62, z_init 4, biases
        // 180 + 4 + 62 + 62); 229 name bytes (x1..x9, y1..y9: 2 each, x10..x31, y10..y31: 3 each,
        // 61 separators); for int8 also 488 row scales (180 + 180 + 4 + 62 + 62 rows).
        // Overhead: 17 header bytes (magic 4, version 1, precision 1, dims 5, activations 2,
        // dt 4), 4 CRC bytes, the varint lengths of the names and the 21 data strings (34 bytes
        // for f32, 37 for int8, whose row-scale strings are non-empty), one pad-length byte per
        // blob (21) and 0–3 pad bytes per blob.
        let spec = ModelSpec::random(0, Dims::STUDY);
        let f = encode(&spec, Precision::F32).unwrap().len();
        let q = encode(&spec, Precision::Int8).unwrap().len();
        let f_min = 4 * (13_812 + 452) + 229 + 17 + 4 + 34 + 24;
        let q_min = 13_812 + 4 * (452 + 488) + 229 + 17 + 4 + 37 + 24;
        assert!(
            (f_min..=f_min + 3 * 24).contains(&f),
            "f32 study file: {f} bytes"
        );
        assert!(
            (q_min..=q_min + 3 * 24).contains(&q),
            "int8 study file: {q} bytes"
        );
        assert!(q <= 20 * 1024, "int8 study file: {q} bytes");
    }
}

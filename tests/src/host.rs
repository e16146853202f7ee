//! The two engines side by side: the host model (rom-train, f64) built from the same weights
//! as an embedded model file, and runners that return both engines' outputs and latents over
//! one forcing sequence in the same layout.

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rom_infer::{Model, ModelSpec};
use rom_train::data::envelope::Envelope;
use rom_train::model::inertia::Inertia;
use rom_train::model::play::PlayBank;
use rom_train::model::rom::HOST_FORMAT;
use rom_train::model::skip::LatentSkip;
use rom_train::{Activation, Autoencoder, Dense, LatentLstm, Lstm, Rom, Scaling, Tensor};

/// A row-major `[rows][cols]` f32 matrix as a host tensor (f32 → f64 is exact).
fn tensor(w: &[f32], rows: usize, cols: usize) -> Tensor {
    assert_eq!(w.len(), rows * cols, "matrix of {rows}×{cols}");
    Tensor::from_fn(rows, cols, |i, j| f64::from(w[i * cols + j]))
}

/// A column vector.
fn column(v: &[f32]) -> Tensor {
    tensor(v, v.len(), 1)
}

fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

fn scaling(offset: &[f32], scale: &[f32]) -> Scaling {
    Scaling {
        offset: f64s(offset),
        scale: f64s(scale),
    }
}

/// The host model that computes what `spec` describes, every weight and scaling the exact f64
/// value of the f32 in the spec (so a comparison sees arithmetic differences only, no weight
/// rounding).
///
/// The model file has no encoder; the host model needs one, so it gets rom-train's own random
/// initialisation from `encoder_seed` (it takes no part in `predict`).
///
/// rom-train has no constructor from a `ModelSpec` (only the converse, `export::spec`); this
/// uses the public fields of [`Rom`] and its parts.
///
/// # Panics
/// If the spec's arrays do not have the lengths its dimensions imply.
pub fn rom_from_spec(spec: &ModelSpec, encoder_seed: u64) -> Rom {
    let d = spec.dims;
    let [_, l, h, dh, o] =
        [d.forcing, d.latent, d.hidden, d.dec_hidden, d.output].map(|v| v as usize);
    let mut rng = ChaCha8Rng::seed_from_u64(encoder_seed);
    let dense = |w: &[f32], b: &[f32], rows, cols, act| Dense {
        w: tensor(w, rows, cols),
        b: column(b),
        act,
    };
    Rom {
        format: HOST_FORMAT.to_string(),
        dt_s: f64::from(spec.dt_s),
        dof_names: spec.dof_names.clone(),
        load_scaling: scaling(&spec.forcing_offset, &spec.forcing_scale),
        output: scaling(&spec.output_offset, &spec.output_scale),
        autoencoder: Autoencoder {
            enc1: Dense::new(o, dh, Activation::Tanh, &mut rng),
            enc2: Dense::new(dh, l, Activation::Tanh, &mut rng),
            dec1: dense(&spec.w_dec1, &spec.b_dec1, dh, l, Activation::Tanh),
            dec2: dense(&spec.w_dec2, &spec.b_dec2, o, dh, Activation::Linear),
        },
        lstm: LatentLstm {
            cell: Lstm {
                w_ih: tensor(&spec.w_ih, 4 * h, spec.lstm_inputs()),
                w_hh: tensor(&spec.w_hh, 4 * h, h),
                b: column(&spec.b),
            },
            head: dense(&spec.w_head, &spec.b_head, l, h, Activation::Linear),
            latent_scaling: scaling(&spec.latent_offset, &spec.latent_scale),
            skip: spec.skip.as_ref().map(|sk| {
                // Exponents over the forcing input from the factor lists (rom-train's
                // `LatentSkip::factors` is the converse).
                let n = spec.forcing_inputs();
                let exponents = sk
                    .factors
                    .iter()
                    .map(|f| {
                        let mut e = vec![0u8; n];
                        for &q in f {
                            e[q] += 1;
                        }
                        e
                    })
                    .collect();
                let mut skip = LatentSkip::zeros(exponents, l);
                for r in 0..l {
                    for t in 0..sk.terms() {
                        skip.w.set(r, t, f64::from(sk.w[r * sk.terms() + t]));
                    }
                }
                skip
            }),
        },
        z_init: f64s(&spec.z_init),
        play: spec.play.as_ref().map(|p| match &p.mix {
            None => {
                let thresholds = p
                    .thresholds
                    .chunks(p.per_channel)
                    .map(f64s)
                    .collect::<Vec<_>>();
                PlayBank::new(thresholds, f64s(&p.rest)).expect("the spec's play stage is valid")
            }
            // Each file operator its own play input with its one threshold: the bank's outputs
            // (input-major) are then the file's operators in the file's order.
            Some(mix) => {
                let rows = mix.chunks(p.rest.len()).map(f64s).collect();
                let thresholds = p.thresholds.iter().map(|&r| vec![f64::from(r)]).collect();
                PlayBank::mixed(rows, thresholds, f64s(&p.rest))
                    .expect("the spec's play stage is valid")
            }
        }),
        envelope: spec.envelope.as_ref().map(|e| Envelope {
            mean: f64s(&e.mean),
            inv_cov: f64s(&e.inv_cov),
            limit: f64::from(e.limit),
            min: f64s(&e.min),
            max: f64s(&e.max),
        }),
        // The file's weights act on the scaled loads' second difference, with 1/dt² folded
        // in; the host's `G` on the physical load acceleration: G = −w · dt² / scale.
        inertia: spec.inertia.as_ref().map(|i| {
            let dt2 = f64::from(spec.dt_s).powi(2);
            let f = spec.forcing_scale.len();
            Inertia {
                g: Tensor::from_fn(o, f, |r, c| {
                    -f64::from(i.w[r * f + c]) * dt2 / f64::from(spec.forcing_scale[c])
                }),
            }
        }),
    }
}

/// A copy of a byte string at a 4-byte-aligned address, as firmware gets it from
/// `rom_infer::Aligned` (a `Vec<u8>` promises alignment 1 only).
#[derive(Clone, Debug)]
pub struct AlignedBytes {
    buf: Vec<u8>,
    start: usize,
    len: usize,
}

impl AlignedBytes {
    /// Copies `bytes` to a 4-byte-aligned address.
    pub fn new(bytes: &[u8]) -> Self {
        let mut buf = vec![0u8; bytes.len() + 3];
        let start = buf.as_ptr().align_offset(4);
        buf[start..start + bytes.len()].copy_from_slice(bytes);
        Self {
            buf,
            start,
            len: bytes.len(),
        }
    }

    /// The aligned bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.buf[self.start..self.start + self.len]
    }

    /// The aligned bytes, mutable (for corrupting a file in place).
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        &mut self.buf[self.start..self.start + self.len]
    }
}

/// Outputs and latents of one engine over a forcing sequence, row-major by step.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Output DOFs per step.
    pub outputs: usize,
    /// Latent variables per step.
    pub latent: usize,
    /// Physical displacements (m), `[step][dof]`.
    pub x: Vec<f64>,
    /// Clamped latents `z_k` (bottleneck units), `[step][latent]`.
    pub z: Vec<f64>,
    /// Per step, whether the forcing lay outside the model's training envelope; `None` for a
    /// model without one.
    pub outside: Option<Vec<bool>>,
}

impl Run {
    /// Number of steps.
    pub fn steps(&self) -> usize {
        self.x.len() / self.outputs.max(1)
    }
}

/// Loads `file` as a `Model` of the given sizes and free-runs it from rest over `forcing`
/// (`[step][channel]`, physical units).
///
/// # Errors
/// Whatever [`Model::from_bytes`] rejects (the bytes are copied to an aligned address first).
pub fn run_engine<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
>(
    file: &[u8],
    forcing: &[f32],
) -> Result<Run, rom_infer::Error> {
    run_engine_play::<FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, 0>(file, forcing)
}

/// [`run_engine`] for a model with `PLAY` play operators per forcing channel.
///
/// # Errors
/// Whatever [`Model::from_bytes`] rejects (the bytes are copied to an aligned address first).
pub fn run_engine_play<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize,
>(
    file: &[u8],
    forcing: &[f32],
) -> Result<Run, rom_infer::Error> {
    let bytes = AlignedBytes::new(file);
    let model =
        Model::<FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, PLAY>::from_bytes(bytes.bytes())?;
    let mut state = model.new_state();
    let steps = forcing.len() / FORCING;
    let mut run = Run {
        outputs: OUTPUT,
        latent: LATENT,
        x: Vec::with_capacity(steps * OUTPUT),
        z: Vec::with_capacity(steps * LATENT),
        outside: model.has_envelope().then(Vec::new),
    };
    for u in forcing.chunks_exact(FORCING) {
        let u: [f32; FORCING] = u.try_into().expect("chunk of FORCING");
        let x = model.step(&mut state, &u);
        run.x.extend(x.iter().map(|&v| f64::from(v)));
        run.z.extend(state.latent().iter().map(|&v| f64::from(v)));
        if let Some(o) = &mut run.outside {
            o.push(state.outside_envelope());
        }
    }
    Ok(run)
}

/// The host model's free run from rest over `forcing` (`[step][channel]`, physical units, the
/// same f32 values the engine gets, widened exactly): [`Rom::predict`] and
/// [`Rom::predict_latent`], rom-train's public prediction entry points.
pub fn run_host(rom: &Rom, forcing: &[f32]) -> Run {
    let channels = rom.load_scaling.len();
    let steps = forcing.len() / channels;
    let loads = Tensor::from_fn(channels, steps, |c, k| f64::from(forcing[k * channels + c]));
    let x = rom.predict(&loads);
    let z = rom.predict_latent(&loads);
    // Tensors are column-major `channels × steps`: exactly row-major `[step][channel]`.
    let outside = rom.envelope.as_ref().map(|env| {
        let s = rom.load_scaling.normalise(&loads);
        (0..steps).map(|k| !env.contains(s.col(k))).collect()
    });
    Run {
        outputs: x.rows(),
        latent: z.rows(),
        x: x.data().to_vec(),
        z: z.data().to_vec(),
        outside,
    }
}

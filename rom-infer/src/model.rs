//! The runtime: an immutable [`Model`] borrowed from a model file, a small mutable [`State`], and
//! the autoregressive step of docs/rom-math.md.

use crate::error::Error;
use crate::format::{parse, Dims, Parsed, Precision};
use crate::tensor::F32Slice;

/// A loaded, validated ROM whose weights stay in the byte string it was loaded from.
///
/// `Model` is a handful of slices into the file (about 200 bytes on a 32-bit target): put the
/// file in flash with `include_bytes!` and the weights never touch RAM. It is immutable; all that
/// changes from step to step lives in [`State`], so one model can drive several states.
///
/// # Generics
/// - `FORCING`: forcing channels, the physical input of a step (study: 4, fx, fy in N and mx, my
///   in N·m at the mudline).
/// - `LATENT`: latent variables of the autoencoder bottleneck, fed back into the LSTM (study: 4).
/// - `HIDDEN`: LSTM cells (study: 45); the gate matrices have `4 · HIDDEN` rows in blocks
///   i, f, g, o.
/// - `DEC_HIDDEN`: width of the decoder's tanh hidden layer (study: 62).
/// - `OUTPUT`: output DOFs, the physical displacements a step returns, in metres
///   (study: 62, x1..x31 then y1..y31).
///
/// [`Model::from_bytes`] rejects a file whose dimensions differ from these.
#[derive(Debug, Clone, Copy)]
pub struct Model<
    'a,
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
> {
    p: Parsed<'a>,
}

/// The study's architecture (docs/rom-math.md): 4 forcing channels, 4 latent, 45 LSTM cells,
/// decoder 4 → 62 (tanh) → 62 (linear) DOFs.
pub type StudyModel<'a> = Model<'a, 4, 4, 45, 62, 62>;

/// The state that goes with [`StudyModel`].
pub type StudyState = State<4, 45, 62>;

/// Everything that changes from step to step: LSTM hidden and cell state, the fed-back latent,
/// and the last output. For the study: 4·4 + 2·45·4 + 4·4 + 62·4 = 640 bytes.
///
/// Make one with [`Model::new_state`] (or [`State::zeroed`] for a `static`, followed by
/// [`Model::reset`]).
///
/// # Generics
/// - `LATENT`, `HIDDEN`, `OUTPUT`: as in [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub struct State<const LATENT: usize, const HIDDEN: usize, const OUTPUT: usize> {
    h: [f32; HIDDEN],
    c: [f32; HIDDEN],
    /// Normalised latent fed into the next step, `ẑ_prev`.
    z_fed: [f32; LATENT],
    /// Latent of the last step in bottleneck units, clamped to [−1, 1] (`z_k`).
    z: [f32; LATENT],
    /// Physical output of the last step, metres.
    x: [f32; OUTPUT],
}

impl<const LATENT: usize, const HIDDEN: usize, const OUTPUT: usize> State<LATENT, HIDDEN, OUTPUT> {
    /// All zeros, for `static` placement. Not a valid start state: call [`Model::reset`] before
    /// the first [`Model::step`] (it sets the fed-back latent from the model's `z_init`).
    pub const fn zeroed() -> Self {
        State {
            h: [0.0; HIDDEN],
            c: [0.0; HIDDEN],
            z_fed: [0.0; LATENT],
            z: [0.0; LATENT],
            x: [0.0; OUTPUT],
        }
    }

    /// Latent `z_k` of the last step in bottleneck units (the encoder's tanh range, clamped to
    /// [−1, 1]); after a reset, `z_init`.
    pub fn latent(&self) -> &[f32; LATENT] {
        &self.z
    }

    /// The normalised latent `ẑ_prev = (z_k − latent_offset) / latent_scale` that the next step
    /// feeds into the LSTM.
    pub fn fed_back_latent(&self) -> &[f32; LATENT] {
        &self.z_fed
    }

    /// Physical output of the last step (metres, DOF order of the model file); zeros after a reset.
    pub fn output(&self) -> &[f32; OUTPUT] {
        &self.x
    }

    /// LSTM hidden state `h`.
    pub fn hidden(&self) -> &[f32; HIDDEN] {
        &self.h
    }

    /// LSTM cell state `c`.
    pub fn cell(&self) -> &[f32; HIDDEN] {
        &self.c
    }
}

#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    // For x → −∞, expf overflows to +inf and the quotient is 0: no NaN from large inputs.
    1.0 / (1.0 + libm::expf(-x))
}

impl<
        'a,
        const FORCING: usize,
        const LATENT: usize,
        const HIDDEN: usize,
        const DEC_HIDDEN: usize,
        const OUTPUT: usize,
    > Model<'a, FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT>
{
    const NONZERO: () = assert!(
        FORCING > 0 && LATENT > 0 && HIDDEN > 0 && DEC_HIDDEN > 0 && OUTPUT > 0,
        "every Model dimension must be at least 1"
    );

    /// Validates a model file and borrows its weights.
    ///
    /// Checks magic, format version, CRC-32, the postcard body, dimensions against the compiled
    /// sizes, decoder activations, DOF names, every array length, that every value is finite,
    /// that all scales (and `dt_s`) are > 0 and that `z_init` lies in [−1, 1]. Any byte string
    /// that fails gives an [`Error`]; none panics.
    ///
    /// ```
    /// # #[cfg(feature = "std")] {
    /// use rom_infer::{encode, Dims, ModelSpec, Precision, StudyModel};
    /// let bytes = encode(&ModelSpec::random(7, Dims::STUDY), Precision::Int8)?;
    /// let model = StudyModel::from_bytes(&bytes)?;
    /// assert_eq!(model.precision(), Precision::Int8);
    /// assert_eq!(model.dof_name(31), Some("y1"));
    /// // A flipped bit anywhere is caught (here: by the CRC).
    /// let mut bad = bytes.clone();
    /// bad[100] ^= 0x10;
    /// assert!(StudyModel::from_bytes(&bad).is_err());
    /// # }
    /// # Ok::<(), rom_infer::Error>(())
    /// ```
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, Error> {
        let () = Self::NONZERO;
        let expected = Dims {
            forcing: dim(FORCING),
            latent: dim(LATENT),
            hidden: dim(HIDDEN),
            dec_hidden: dim(DEC_HIDDEN),
            output: dim(OUTPUT),
        };
        Ok(Model {
            p: parse(bytes, Some(expected))?,
        })
    }

    /// Weight precision of the file.
    pub fn precision(&self) -> Precision {
        self.p.precision
    }

    /// Layer sizes stored in the file (equal to the compiled generics).
    pub fn dims(&self) -> Dims {
        self.p.dims
    }

    /// Sample period the model was trained for, seconds: call [`Model::step`] at this rate.
    pub fn dt_s(&self) -> f32 {
        self.p.dt_s
    }

    /// Name of output DOF `index` (study: `x1`..`x31`, `y1`..`y31`), `None` past the end.
    pub fn dof_name(&self, index: usize) -> Option<&'a str> {
        self.p.dof_names.split('\n').nth(index)
    }

    /// All DOF names in output order.
    pub fn dof_names(&self) -> impl Iterator<Item = &'a str> {
        self.p.dof_names.split('\n')
    }

    /// A state reset to rest (see [`Model::reset`]).
    pub fn new_state(&self) -> State<LATENT, HIDDEN, OUTPUT> {
        let mut s = State::zeroed();
        self.reset(&mut s);
        s
    }

    /// Puts `state` at rest: `h = c = 0`, latent `z_init`, fed-back latent
    /// `(z_init − latent_offset) / latent_scale`, output zeros.
    pub fn reset(&self, state: &mut State<LATENT, HIDDEN, OUTPUT>) {
        state.h = [0.0; HIDDEN];
        state.c = [0.0; HIDDEN];
        state.x = [0.0; OUTPUT];
        for (z, v) in state.z.iter_mut().zip(self.p.z_init.iter()) {
            *z = v;
        }
        self.feed_back(state);
    }

    /// `ẑ_prev ← (z − latent_offset) / latent_scale`.
    #[inline(always)]
    fn feed_back(&self, state: &mut State<LATENT, HIDDEN, OUTPUT>) {
        let lat = self.p.latent_offset.iter().zip(self.p.latent_scale.iter());
        for ((zf, &z), (off, scale)) in state.z_fed.iter_mut().zip(&state.z).zip(lat) {
            *zf = (z - off) / scale;
        }
    }

    /// One sample: physical forcing in, physical displacements out (docs/rom-math.md, "One step").
    ///
    /// `forcing` is in SI units in the model's channel order (study: fx, fy in N, mx, my in N·m).
    /// Returns the `OUTPUT` displacements in metres, also kept in `state` ([`State::output`]);
    /// the latent is available as [`State::latent`]. The step is autoregressive: the LSTM sees
    /// this forcing and the latent the previous step predicted, clamped to the encoder's tanh
    /// range [−1, 1] so a drifting free run stays on the decoder's domain.
    ///
    /// This returns a reference into `state` rather than taking an output argument, so a control
    /// loop keeps a single object per ROM instance. Non-finite forcing makes the state non-finite
    /// until the next [`Model::reset`].
    ///
    /// ```
    /// # #[cfg(feature = "std")] {
    /// use rom_infer::{encode, Dims, ModelSpec, Precision, StudyModel};
    /// let bytes = encode(&ModelSpec::random(1, Dims::STUDY), Precision::F32)?;
    /// let model = StudyModel::from_bytes(&bytes)?;
    /// let mut state = model.new_state();
    /// let x = model.step(&mut state, &[2.0e6, -1.0e6, 3.0e7, 5.0e7]);
    /// assert!(x.iter().all(|v| v.is_finite()));
    /// assert!(state.latent().iter().all(|z| (-1.0..=1.0).contains(z)));
    /// # }
    /// # Ok::<(), rom_infer::Error>(())
    /// ```
    pub fn step<'s>(
        &self,
        state: &'s mut State<LATENT, HIDDEN, OUTPUT>,
        forcing: &[f32; FORCING],
    ) -> &'s [f32; OUTPUT] {
        let p = &self.p;

        // 1. Scaled forcing s; the fed-back latent is state.z_fed.
        let mut s = [0.0f32; FORCING];
        let fscale = p.forcing_offset.iter().zip(p.forcing_scale.iter());
        for ((sv, &u), (off, scale)) in s.iter_mut().zip(forcing).zip(fscale) {
            *sv = (u - off) / scale;
        }

        // 2. Gate pre-activations a = b + w_ih[:, ..FORCING]·s + w_ih[:, FORCING..]·ẑ_prev + w_hh·h,
        //    summed in that order, rows in blocks i, f, g, o.
        let mut gates = [[0.0f32; HIDDEN]; 4];
        let a = gates.as_flattened_mut();
        copy(a, p.b);
        p.w_ih.mul_acc(a, 0, &s);
        p.w_ih.mul_acc(a, FORCING, &state.z_fed);
        p.w_hh.mul_acc(a, 0, &state.h);

        // 3. Cell update, elementwise.
        let [ai, af, ag, ao] = &gates;
        let cells = state.c.iter_mut().zip(state.h.iter_mut());
        for ((c, h), (((&i, &f), &g), &o)) in cells.zip(ai.iter().zip(af).zip(ag).zip(ao)) {
            let i = sigmoid(i);
            let f = sigmoid(f);
            let g = libm::tanhf(g);
            let o = sigmoid(o);
            *c = f * *c + i * g;
            *h = o * libm::tanhf(*c);
        }

        // 4. Linear head ẑ_k = b_head + w_head·h.
        let mut z_hat = [0.0f32; LATENT];
        copy(&mut z_hat, p.b_head);
        p.w_head.mul_acc(&mut z_hat, 0, &state.h);

        // 5. Bottleneck range, then feed back the clamped value.
        let lat = p.latent_offset.iter().zip(p.latent_scale.iter());
        for ((z, zh), (off, scale)) in state.z.iter_mut().zip(z_hat).zip(lat) {
            *z = libm::fminf(libm::fmaxf(zh * scale + off, -1.0), 1.0);
        }
        self.feed_back(state);

        // 6. Decoder d = tanh(b_dec1 + w_dec1·z), x̂ = b_dec2 + w_dec2·d.
        let mut d = [0.0f32; DEC_HIDDEN];
        copy(&mut d, p.b_dec1);
        p.w_dec1.mul_acc(&mut d, 0, &state.z);
        for v in d.iter_mut() {
            *v = libm::tanhf(*v);
        }
        copy(&mut state.x, p.b_dec2);
        p.w_dec2.mul_acc(&mut state.x, 0, &d);

        // 7. Physical output x = x̂ · output_scale + output_offset.
        let oscale = p.output_scale.iter().zip(p.output_offset.iter());
        for (x, (scale, off)) in state.x.iter_mut().zip(oscale) {
            *x = *x * scale + off;
        }
        &state.x
    }
}

/// Dimensions above u32 cannot come from a file; saturating keeps the comparison honest.
const fn dim(n: usize) -> u32 {
    if n > u32::MAX as usize {
        u32::MAX
    } else {
        n as u32
    }
}

#[inline(always)]
fn copy(out: &mut [f32], v: F32Slice<'_>) {
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = x;
    }
}

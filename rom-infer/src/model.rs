//! The runtime: an immutable [`Model`] borrowed from a model file, a small mutable [`State`], and
//! the autoregressive step of docs/rom-math.md.

use crate::activation::{sigmoid, tanh};
use crate::error::Error;
use crate::fixed::{self, StateMut};
use crate::format::{Dims, Precision};
use crate::format::{SKIP_FACTORS, SKIP_NO_FACTOR};
use crate::load::{parse, EnvelopeView, FloatWeights, Parsed, SkipView, SkipWeights, Weights};
use crate::tensor::Matrix;

/// A loaded, validated ROM whose weights stay in the byte string it was loaded from.
///
/// `Model` is a handful of slices into the file (about 250 bytes on a 32-bit target): put the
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
/// - `PLAY`: play operators per forcing channel (default 0: the study's LSTM, whose forcing
///   input is the scaled forcing alone). With `PLAY = P` the LSTM's forcing input is
///   `FORCING · (1 + P)` wide: the scaled forcing, then the `P` operator outputs of channel 0,
///   of channel 1, …; the state holds them as `[[f32; PLAY]; FORCING]`. A file with a play
///   mix (format version 5) keeps these sizes: its `FORCING · PLAY` operators, in the same
///   order (`o = c · PLAY + j`), each read their own linear combination of the scaled forcing
///   instead of channel `c`.
///
/// [`Model::from_bytes`] rejects a file whose dimensions (play count included) differ from
/// these.
#[derive(Debug, Clone, Copy)]
pub struct Model<
    'a,
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize = 0,
> {
    p: Parsed<'a>,
}

/// The study's architecture (docs/rom-math.md): 4 forcing channels, 4 latent, 45 LSTM cells,
/// decoder 4 → 62 (tanh) → 62 (linear) DOFs, no play operators.
pub type StudyModel<'a> = Model<'a, 4, 4, 45, 62, 62>;

/// The state that goes with [`StudyModel`].
pub type StudyState = State<4, 4, 45, 62>;

/// The study's architecture with `PLAY` play operators per forcing channel.
pub type StudyPlayModel<'a, const PLAY: usize> = Model<'a, 4, 4, 45, 62, 62, PLAY>;

/// The state that goes with [`StudyPlayModel`].
pub type StudyPlayState<const PLAY: usize> = State<4, 4, 45, 62, PLAY>;

/// Where the last step's forcing lay relative to the model file's training envelope
/// (docs/rom-math.md, "Envelope"): the flag a virtual sensor raises when the ROM extrapolates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnvelopeStatus {
    /// The model file has no envelope: nothing is known.
    NoEnvelope,
    /// Inside the ellipsoid and the per-channel bounds (also the status after a reset, before
    /// any forcing was seen).
    Inside,
    /// Outside: `ellipsoid` if the Mahalanobis distance exceeds the limit, `bounds` if a
    /// channel lies outside its training minimum and maximum (at least one is true). Non-finite
    /// forcing is outside the bounds.
    Outside {
        /// `√((s − μ)ᵀ Σ⁻¹ (s − μ)) > limit`.
        ellipsoid: bool,
        /// Some channel with `s < min` or `s > max` (or NaN).
        bounds: bool,
    },
}

impl EnvelopeStatus {
    /// Whether the forcing was outside the envelope (false without an envelope).
    pub fn is_outside(self) -> bool {
        matches!(self, EnvelopeStatus::Outside { .. })
    }

    /// As the state stores it: one u32 (0 none, 1 inside, 2 | ellipsoid · 4 | bounds · 8
    /// outside), so that [`State`] has no padding bytes and a byte-wise copy or comparison of
    /// it (C firmware's `memcpy`/`memcmp`) sees only initialised bytes.
    const fn code(self) -> u32 {
        match self {
            EnvelopeStatus::NoEnvelope => 0,
            EnvelopeStatus::Inside => 1,
            EnvelopeStatus::Outside { ellipsoid, bounds } => {
                2 | if ellipsoid { 4 } else { 0 } | if bounds { 8 } else { 0 }
            }
        }
    }

    fn from_code(code: u32) -> EnvelopeStatus {
        match code {
            0 => EnvelopeStatus::NoEnvelope,
            1 => EnvelopeStatus::Inside,
            c => EnvelopeStatus::Outside {
                ellipsoid: c & 4 != 0,
                bounds: c & 8 != 0,
            },
        }
    }
}

/// Everything that changes from step to step: LSTM hidden and cell state, the fed-back latent,
/// the play operators' outputs, the last output, the last envelope status and the inertia
/// correction's forcing history. For the study without play: 4·4 + 2·45·4 + 4·4 + 62·4 + 4 +
/// (2·4·4 + 4) = 680 bytes (644 before format v6's history); each play operator adds 4 bytes
/// (`PLAY = 8`: 808 bytes). A model without an inertia correction never touches the history.
///
/// Make one with [`Model::new_state`] (or [`State::zeroed`] for a `static`, followed by
/// [`Model::reset`]).
///
/// # Generics
/// - `FORCING`, `LATENT`, `HIDDEN`, `OUTPUT`, `PLAY`: as in [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub struct State<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize = 0,
> {
    h: [f32; HIDDEN],
    c: [f32; HIDDEN],
    /// Normalised latent fed into the next step, `ẑ_prev`.
    z_fed: [f32; LATENT],
    /// Latent of the last step in bottleneck units, clamped to [−1, 1] (`z_k`).
    z: [f32; LATENT],
    /// Play operator outputs `y[c][j]` after the last step (scaled units; fixed point: the
    /// engine's Q15 unit of `s / R` as exact multiples of 2⁻¹⁵).
    play: [[f32; PLAY]; FORCING],
    /// Physical output of the last step, metres.
    x: [f32; OUTPUT],
    /// [`EnvelopeStatus::code`] of the last step.
    envelope: u32,
    /// Scaled forcing of the last step, `s_{k−1}` (inertia correction only).
    s_prev: [f32; FORCING],
    /// Scaled forcing of the step before, `s_{k−2}` (inertia correction only).
    s_prev2: [f32; FORCING],
    /// 1 once a step has filled the history, 0 after a reset (a u32, like `envelope`, so the
    /// state has no padding bytes).
    history: u32,
}

impl<
        const FORCING: usize,
        const LATENT: usize,
        const HIDDEN: usize,
        const OUTPUT: usize,
        const PLAY: usize,
    > State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>
{
    /// All zeros, for `static` placement. Not a valid start state: call [`Model::reset`] before
    /// the first [`Model::step`] (it sets the fed-back latent from the model's `z_init` and the
    /// play operators to their rest inputs).
    pub const fn zeroed() -> Self {
        State {
            h: [0.0; HIDDEN],
            c: [0.0; HIDDEN],
            z_fed: [0.0; LATENT],
            z: [0.0; LATENT],
            play: [[0.0; PLAY]; FORCING],
            x: [0.0; OUTPUT],
            envelope: EnvelopeStatus::NoEnvelope.code(),
            s_prev: [0.0; FORCING],
            s_prev2: [0.0; FORCING],
            history: 0,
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

    /// LSTM hidden state `h` (fixed-point models keep it as exact multiples of 2⁻¹⁵, their
    /// Q15 integers).
    pub fn hidden(&self) -> &[f32; HIDDEN] {
        &self.h
    }

    /// LSTM cell state `c` (fixed-point models: exact multiples of 2⁻¹⁵, |c| ≤ 256).
    pub fn cell(&self) -> &[f32; HIDDEN] {
        &self.c
    }

    /// Play operator outputs `y[channel][operator]` after the last step; after a reset each
    /// channel's rest input (with a play mix: operator `o = c · PLAY + j` is row `o` of the
    /// mix, its state after a reset the mix of the rest inputs). Scaled forcing units for f32 and int8 files; for fixed-point files
    /// the engine's unit, the scaled forcing over its range `s / R` (exact multiples of 2⁻¹⁵).
    pub fn play(&self) -> &[[f32; PLAY]; FORCING] {
        &self.play
    }

    /// Whether the last step's forcing lay inside the model's training envelope.
    pub fn envelope(&self) -> EnvelopeStatus {
        EnvelopeStatus::from_code(self.envelope)
    }

    /// Shorthand for `self.envelope().is_outside()`: the last step extrapolated.
    pub fn outside_envelope(&self) -> bool {
        self.envelope().is_outside()
    }
}

impl<
        'a,
        const FORCING: usize,
        const LATENT: usize,
        const HIDDEN: usize,
        const DEC_HIDDEN: usize,
        const OUTPUT: usize,
        const PLAY: usize,
    > Model<'a, FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, PLAY>
{
    const NONZERO: () = assert!(
        FORCING > 0 && LATENT > 0 && HIDDEN > 0 && DEC_HIDDEN > 0 && OUTPUT > 0,
        "every Model dimension must be at least 1"
    );
    const PLAY_FITS: () = assert!(
        PLAY <= crate::load::MAX_PLAY,
        "PLAY exceeds the format's largest play count"
    );
    /// Columns of `w_ih`: scaled forcing, play outputs, fed-back latent.
    const LSTM_IN: usize = FORCING * (1 + PLAY) + LATENT;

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
        let () = Self::PLAY_FITS;
        let expected = Dims {
            forcing: dim(FORCING),
            latent: dim(LATENT),
            hidden: dim(HIDDEN),
            dec_hidden: dim(DEC_HIDDEN),
            output: dim(OUTPUT),
        };
        let p = parse(bytes, Some(expected))?;
        if p.play != PLAY {
            return Err(Error::DimensionMismatch {
                field: "play",
                expected: PLAY,
                found: p.play,
            });
        }
        Ok(Model { p })
    }

    /// Play operators per forcing channel (equal to `PLAY`).
    pub fn play_count(&self) -> usize {
        self.p.play
    }

    /// Whether the file's play operators read combinations of the scaled forcing (format
    /// version 5's play mix: `FORCING` multiply-adds more per operator and step) rather than
    /// one channel each.
    pub fn has_play_mix(&self) -> bool {
        match &self.p.weights {
            Weights::Fixed(w) => !w.play_mix.is_empty(),
            Weights::Float(_) => !self.p.play_mix.is_empty(),
        }
    }

    /// Terms of the file's latent skip (0 without one): each costs one product per factor and
    /// `LATENT` multiply-adds per step, and no RAM.
    pub fn skip_terms(&self) -> usize {
        self.p.skip.as_ref().map_or(0, |s| s.terms)
    }

    /// Whether the file carries a latent skip (docs/rom-math.md, "Latent skip").
    pub fn has_skip(&self) -> bool {
        self.p.skip.is_some()
    }

    /// Whether the file carries the inertia correction of the output (format version 6,
    /// docs/rom-math.md "Inertia correction"): `FORCING · OUTPUT` f32 multiply-adds more per
    /// step, in every precision.
    pub fn has_inertia(&self) -> bool {
        self.p.inertia.is_some()
    }

    /// Whether the file carries a training envelope (else every step reports
    /// [`EnvelopeStatus::NoEnvelope`]).
    pub fn has_envelope(&self) -> bool {
        self.p.envelope.is_some()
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
    pub fn new_state(&self) -> State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY> {
        let mut s = State::zeroed();
        self.reset(&mut s);
        s
    }

    /// Puts `state` at rest: `h = c = 0`, latent `z_init`, fed-back latent
    /// `(z_init − latent_offset) / latent_scale`, output zeros, the inertia correction's
    /// forcing history empty (the next step's forcing fills it: a warm start).
    ///
    /// For a fixed-point file the latent is `z_init` rounded to Q15 (the engine's latent
    /// format, within 2⁻¹⁶ of `z_init`).
    pub fn reset(&self, state: &mut State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>) {
        state.h = [0.0; HIDDEN];
        state.c = [0.0; HIDDEN];
        state.x = [0.0; OUTPUT];
        state.s_prev = [0.0; FORCING];
        state.s_prev2 = [0.0; FORCING];
        state.history = 0;
        state.envelope = if self.p.envelope.is_some() {
            EnvelopeStatus::Inside
        } else {
            EnvelopeStatus::NoEnvelope
        }
        .code();
        copy(&mut state.z, self.p.z_init);
        match self.p.weights {
            Weights::Fixed(w) => {
                for z in state.z.iter_mut() {
                    *z = f32::from(fixed::to_q15(*z)) / fixed::ONE_Q15;
                }
                if w.play_mix.is_empty() {
                    for (y, &r) in state.play.iter_mut().zip(w.play_rest) {
                        // An i16 value (checked at load): exact in f32.
                        y.fill(r as f32 / fixed::ONE_Q15);
                    }
                } else {
                    // Each operator starts at its own input's value at rest, in its unit.
                    let rows = w.play_mix.chunks_exact(FORCING);
                    for (y, m) in state.play.as_flattened_mut().iter_mut().zip(rows) {
                        *y = fixed::play::mix(m, w.play_rest) as f32 / fixed::ONE_Q15;
                    }
                }
            }
            Weights::Float(_) => {
                if self.p.play_mix.is_empty() {
                    for (y, &r) in state.play.iter_mut().zip(self.p.play_rest) {
                        y.fill(r);
                    }
                } else {
                    // Each operator starts at its own input's value at rest.
                    let rows = self.p.play_mix.chunks_exact(FORCING);
                    for (y, w) in state.play.as_flattened_mut().iter_mut().zip(rows) {
                        *y = mix(w, self.p.play_rest);
                    }
                }
            }
        }
        self.feed_back(state);
    }

    /// `ẑ_prev ← (z − latent_offset) / latent_scale`.
    #[inline(always)]
    fn feed_back(&self, state: &mut State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>) {
        let lat = self.p.latent_offset.iter().zip(self.p.latent_scale);
        for ((zf, &z), (&off, &scale)) in state.z_fed.iter_mut().zip(&state.z).zip(lat) {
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
        state: &'s mut State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>,
        forcing: &[f32; FORCING],
    ) -> &'s [f32; OUTPUT] {
        match &self.p.weights {
            Weights::Float(w) => self.step_float(w, state, forcing),
            Weights::Fixed(w) => {
                if let Some(env) = &self.p.envelope {
                    state.envelope = classify_forcing(&self.p, env, forcing);
                }
                let st = StateMut {
                    h: &mut state.h,
                    c: &mut state.c,
                    z: &mut state.z,
                    play: &mut state.play,
                    x: &mut state.x,
                };
                fixed::step::<FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, PLAY>(
                    w,
                    self.p.skip.as_ref(),
                    self.p.forcing_offset,
                    self.p.output_offset,
                    st,
                    forcing,
                );
                self.feed_back(state);
            }
        }
        if let Some(w) = self.p.inertia {
            add_inertia(&self.p, w, state, forcing);
        }
        &state.x
    }

    /// The f32 engine (f32 and int8 files), docs/rom-math.md step by step. Out of line, like
    /// the integer engine, so that each gets its own stack frame (one shared frame would be
    /// the larger of the two for both).
    #[inline(never)]
    fn step_float(
        &self,
        w: &FloatWeights<'_>,
        state: &mut State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>,
        forcing: &[f32; FORCING],
    ) {
        let p = &self.p;

        // 1. Scaled forcing s, its envelope status, the play operators y ← clamp(y, u − r, u + r)
        //    on u = s_c (or, with a mix, u = w_o · s); the fed-back latent is state.z_fed.
        let s = scaled(p, forcing);
        if let Some(env) = &p.envelope {
            state.envelope = classify(env, &s).code();
        }
        if PLAY > 0 {
            if p.play_mix.is_empty() {
                let thresholds = p.play_thresholds.chunks_exact(PLAY);
                for ((ys, &sc), rs) in state.play.iter_mut().zip(&s).zip(thresholds) {
                    for (y, &r) in ys.iter_mut().zip(rs) {
                        *y = play(*y, sc, r);
                    }
                }
            } else {
                let ops = p
                    .play_thresholds
                    .iter()
                    .zip(p.play_mix.chunks_exact(FORCING));
                for (y, (&r, w)) in state.play.as_flattened_mut().iter_mut().zip(ops) {
                    *y = play(*y, mix(w, &s), r);
                }
            }
        }

        // 2. Gate pre-activations a = b + w_ih[:, ..F]·s + w_ih[:, F..F(1+P)]·y
        //    + w_ih[:, F(1+P)..]·ẑ_prev + w_hh·h, summed in that order, rows in blocks i, f, g, o.
        let mut gates = [[0.0f32; HIDDEN]; 4];
        let a = gates.as_flattened_mut();
        copy(a, w.b);
        w.w_ih.mul_acc(a, Self::LSTM_IN, 0, &s);
        if PLAY > 0 {
            w.w_ih
                .mul_acc(a, Self::LSTM_IN, FORCING, state.play.as_flattened());
        }
        w.w_ih
            .mul_acc(a, Self::LSTM_IN, FORCING * (1 + PLAY), &state.z_fed);
        w.w_hh.mul_acc(a, HIDDEN, 0, &state.h);

        // 3. Gate activations, then the cell update, elementwise (separate simple loops so the
        //    host compiler vectorises them; the order of operations per element is the same).
        let [ai, af, ag, ao] = &mut gates;
        for block in [&mut *ai, &mut *af, &mut *ao] {
            for v in block.iter_mut() {
                *v = sigmoid(*v);
            }
        }
        for v in ag.iter_mut() {
            *v = tanh(*v);
        }
        for (c, ((&i, &f), &g)) in state
            .c
            .iter_mut()
            .zip(ai.iter().zip(af.iter()).zip(ag.iter()))
        {
            *c = f * *c + i * g;
        }
        for ((h, &c), &o) in state.h.iter_mut().zip(&state.c).zip(ao.iter()) {
            *h = o * tanh(c);
        }

        // 4. Linear head ẑ_k = b_head + w_head·h, plus the latent skip w_skip·m([s ; y]).
        let mut z_hat = [0.0f32; LATENT];
        copy(&mut z_hat, w.b_head);
        w.w_head.mul_acc(&mut z_hat, HIDDEN, 0, &state.h);
        if let Some(SkipView {
            terms,
            factors,
            w: SkipWeights::Float(ws),
        }) = &p.skip
        {
            add_skip(
                &mut z_hat,
                ws,
                *terms,
                factors,
                &s,
                state.play.as_flattened(),
            );
        }

        // 5. Bottleneck range, then feed back the clamped value.
        let lat = p.latent_offset.iter().zip(p.latent_scale);
        for ((z, zh), (&off, &scale)) in state.z.iter_mut().zip(z_hat).zip(lat) {
            // `clamp` keeps NaN as NaN (a poisoned state stays visibly poisoned).
            *z = (zh * scale + off).clamp(-1.0, 1.0);
        }
        self.feed_back(state);

        // 6. Decoder d = tanh(b_dec1 + w_dec1·z), x̂ = b_dec2 + w_dec2·d.
        let mut d = [0.0f32; DEC_HIDDEN];
        copy(&mut d, w.b_dec1);
        w.w_dec1.mul_acc(&mut d, LATENT, 0, &state.z);
        for v in d.iter_mut() {
            *v = tanh(*v);
        }
        copy(&mut state.x, w.b_dec2);
        w.w_dec2.mul_acc(&mut state.x, DEC_HIDDEN, 0, &d);

        // 7. Physical output x = x̂ · output_scale + output_offset.
        let oscale = p.output_scale.iter().zip(p.output_offset);
        for (x, (&scale, &off)) in state.x.iter_mut().zip(oscale) {
            *x = *x * scale + off;
        }
    }
}

/// The inertia correction (docs/rom-math.md, "Inertia correction"), after either engine's
/// physical output: `x[r] += w[r][j] · d_j` for j in index order, with
/// `d_j = (s_k[j] − 2 s_{k−1}[j]) + s_{k−2}[j]` in f32 on the scaled forcing `s_k`; then the
/// history shifts. The first step after a reset starts from `s_{k−1} = s_{k−2} = s_k`, so
/// `d = 0`. Separate multiplies and adds (no fused multiply-add) so that every target computes
/// the host's bits; it never touches the latent, the LSTM or the envelope status. A
/// non-finite `s` stays in `s_{k−2}` until the next reset, so the output stays non-finite as
/// the f32 engine's does (the fixed-point engine alone maps NaN loads to 0 and recovers).
/// Out of line, with `s` computed here, so that a model without the correction keeps the
/// step's stack frame of before.
#[inline(never)]
fn add_inertia<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize,
>(
    p: &Parsed<'_>,
    w: &[f32],
    state: &mut State<FORCING, LATENT, HIDDEN, OUTPUT, PLAY>,
    forcing: &[f32; FORCING],
) {
    let s = &scaled(p, forcing);
    if state.history == 0 {
        state.s_prev = *s;
        state.s_prev2 = *s;
        state.history = 1;
    }
    let mut d = [0.0f32; FORCING];
    for ((dv, &sk), (&s1, &s2)) in d
        .iter_mut()
        .zip(s)
        .zip(state.s_prev.iter().zip(&state.s_prev2))
    {
        *dv = (sk - 2.0 * s1) + s2;
    }
    for (x, row) in state.x.iter_mut().zip(w.chunks_exact(FORCING)) {
        let mut acc = *x;
        for (&wj, &dj) in row.iter().zip(&d) {
            acc += wj * dj;
        }
        *x = acc;
    }
    for (s2, &s1) in state.s_prev2.iter_mut().zip(&state.s_prev) {
        // Finite values shift; a non-finite one is kept (poisoned until reset).
        if s2.is_finite() {
            *s2 = s1;
        }
    }
    state.s_prev = *s;
}

/// The latent skip into the head's output, term by term so no buffer of `terms` values is
/// needed: `m_t = Π v_f[q]` over the term's factors (the product from 1, left to right),
/// then `z_hat[l] += w[l][t] · m_t` for every latent. `v_f = [s ; y]`: index `q < FORCING` is
/// the scaled forcing, the rest the play outputs (channel-major, as `y`).
#[inline(never)]
fn add_skip<const FORCING: usize, const LATENT: usize>(
    z_hat: &mut [f32; LATENT],
    w: &Matrix<'_>,
    terms: usize,
    factors: &[u16],
    s: &[f32; FORCING],
    y: &[f32],
) {
    for (t, term) in factors.chunks_exact(SKIP_FACTORS).enumerate() {
        let mut m = 1.0f32;
        for &q in term {
            if q == SKIP_NO_FACTOR {
                break;
            }
            let q = usize::from(q);
            let v = match q.checked_sub(FORCING) {
                None => s.get(q),
                Some(j) => y.get(j),
            };
            m *= v.copied().unwrap_or(0.0);
        }
        for (l, z) in z_hat.iter_mut().enumerate() {
            *z += w.get(l, t, terms) * m;
        }
    }
}

/// One play operator step: `y ← max(s − r, min(s + r, y))`, i.e. `y` clamped to `[s − r, s + r]`
/// (`r ≥ 0`, checked at load). Written with comparisons rather than `f32::max`/`min` so that the
/// same instructions run on every target; a NaN `s` leaves `y` unchanged, as the host's
/// `f64::max`/`min` do. An infinite `s` (a finite forcing over a scale near zero in a damaged
/// file, or a mix of huge values) counts as ±`f32::MAX`, so a finite state stays finite.
#[inline(always)]
fn play(y: f32, s: f32, r: f32) -> f32 {
    let s = s.clamp(-f32::MAX, f32::MAX);
    let (lo, hi) = (s - r, s + r);
    if y > hi {
        hi
    } else if y < lo {
        lo
    } else {
        y
    }
}

/// A play operator's input `u = Σ_c w[c] · s[c]`, summed from 0 in channel order (FORMAT.md,
/// field 26e): the kernels' sequential dot product.
#[inline(always)]
fn mix(w: &[f32], s: &[f32]) -> f32 {
    crate::tensor::sequential_dot(w, s, |v| *v)
}

/// Scaled forcing `s = (u − forcing_offset) / forcing_scale`.
#[inline(always)]
fn scaled<const FORCING: usize>(p: &Parsed<'_>, forcing: &[f32; FORCING]) -> [f32; FORCING] {
    let mut s = [0.0f32; FORCING];
    let fscale = p.forcing_offset.iter().zip(p.forcing_scale);
    for ((sv, &fv), (&off, &scale)) in s.iter_mut().zip(forcing).zip(fscale) {
        *sv = (fv - off) / scale;
    }
    s
}

/// The envelope test of docs/rom-math.md: `q = Σ_i d_i Σ_j A_ij d_j` with `d = s − μ` (one
/// `F × F` product), distance `√max(q, 0)` against the limit, and the per-channel bounds.
/// `max(q, 0)` as the host's `f64::max`: a NaN `q` counts as 0, and the bounds, which no NaN
/// passes, flag it instead.
#[inline(never)]
fn classify<const FORCING: usize>(env: &EnvelopeView<'_>, s: &[f32; FORCING]) -> EnvelopeStatus {
    let mut d = [0.0f32; FORCING];
    for ((dv, &sv), &m) in d.iter_mut().zip(s).zip(env.mean) {
        *dv = sv - m;
    }
    let mut q = 0.0f32;
    for (&di, row) in d.iter().zip(env.inv_cov.chunks_exact(FORCING)) {
        let mut acc = 0.0f32;
        for (&a, &dj) in row.iter().zip(&d) {
            acc += a * dj;
        }
        q += di * acc;
    }
    let q = if q > 0.0 { q } else { 0.0 };
    // Inside iff distance ≤ limit, as the host's test; anything else (never NaN here) is outside.
    use core::cmp::Ordering::{Equal, Less};
    let ellipsoid = !matches!(libm::sqrtf(q).partial_cmp(&env.limit), Some(Less | Equal));
    let bounds = !s
        .iter()
        .zip(env.min.iter().zip(env.max))
        .all(|(v, (lo, hi))| lo <= v && v <= hi);
    if ellipsoid || bounds {
        EnvelopeStatus::Outside { ellipsoid, bounds }
    } else {
        EnvelopeStatus::Inside
    }
}

/// [`classify`] of the scaled `forcing`, as the state stores it: for the integer engine, which
/// needs the f32 scaled forcing for this test only. Out of line, so that the scaled forcing is
/// not in the step's own stack frame, under the integer engine's (4 · FORCING bytes of the
/// 2 KB budget of a Cortex-M0).
#[inline(never)]
fn classify_forcing<const FORCING: usize>(
    p: &Parsed<'_>,
    env: &EnvelopeView<'_>,
    forcing: &[f32; FORCING],
) -> u32 {
    classify(env, &scaled(p, forcing)).code()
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
fn copy(out: &mut [f32], v: &[f32]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{encode, random_forcing, ModelSpec};

    #[test]
    fn a_play_input_beyond_the_f32_range_saturates_and_the_state_stays_finite() {
        // The forcing 1e6 over a scale of 4e-39 (a damaged file's subnormal scale) is +inf.
        let s = 1.0e6f32 / 4.0e-39;
        assert!(s.is_infinite());
        for r in [0.0, 1.0, 1.0e38, f32::MAX] {
            for y in [0.0, -3.0e38, 3.0e38] {
                let up = play(y, s, r);
                let down = play(y, -s, r);
                assert!(
                    up.is_finite() && down.is_finite(),
                    "r {r} y {y}: {up} {down}"
                );
                // Exactly the operator at ±f32::MAX.
                assert_eq!(up, play(y, f32::MAX, r));
                assert_eq!(down, play(y, -f32::MAX, r));
            }
        }
        // Inside the range nothing changes; NaN leaves the state as it was.
        assert_eq!(play(0.0, 2.0, 0.5), 1.5);
        assert_eq!(play(0.0, -2.0, 0.5), -1.5);
        assert_eq!(play(0.25, 0.5, 0.5), 0.25);
        assert_eq!(play(0.7, f32::NAN, 0.5), 0.7);
    }

    /// Second, straightforward implementation of docs/rom-math.md in f64 with plain indexing,
    /// sharing nothing with the runtime but the `ModelSpec` it reads.
    struct Reference {
        m: ModelSpec,
        h: Vec<f64>,
        c: Vec<f64>,
        z_prev: Vec<f64>,
        z: Vec<f64>,
        /// Scaled forcing of the last two steps, `(s_{k−1}, s_{k−2})`; `None` after a reset.
        history: Option<(Vec<f64>, Vec<f64>)>,
    }

    // Index loops on purpose: the reference should read like the formulas, not like the runtime.
    #[allow(clippy::needless_range_loop, clippy::manual_memcpy)]
    impl Reference {
        fn new(m: &ModelSpec) -> Self {
            let l = m.dims.latent as usize;
            let h = m.dims.hidden as usize;
            let z_prev = (0..l)
                .map(|j| {
                    (f64::from(m.z_init[j]) - f64::from(m.latent_offset[j]))
                        / f64::from(m.latent_scale[j])
                })
                .collect();
            Reference {
                m: m.clone(),
                h: vec![0.0; h],
                c: vec![0.0; h],
                z_prev,
                z: m.z_init.iter().map(|&v| f64::from(v)).collect(),
                history: None,
            }
        }

        fn step(&mut self, forcing: &[f32]) -> Vec<f64> {
            let m = &self.m;
            let g = |v: &[f32], i: usize| f64::from(v[i]);
            let (nf, nl, nh, nd, no) = (
                m.dims.forcing as usize,
                m.dims.latent as usize,
                m.dims.hidden as usize,
                m.dims.dec_hidden as usize,
                m.dims.output as usize,
            );
            let mut v = vec![0.0; nf + nl];
            for i in 0..nf {
                v[i] = (f64::from(forcing[i]) - g(&m.forcing_offset, i)) / g(&m.forcing_scale, i);
            }
            for j in 0..nl {
                v[nf + j] = self.z_prev[j];
            }
            let mut a = vec![0.0; 4 * nh];
            for r in 0..4 * nh {
                let mut s = g(&m.b, r);
                for k in 0..nf + nl {
                    s += g(&m.w_ih, r * (nf + nl) + k) * v[k];
                }
                for k in 0..nh {
                    s += g(&m.w_hh, r * nh + k) * self.h[k];
                }
                a[r] = s;
            }
            let sig = |x: f64| 1.0 / (1.0 + (-x).exp());
            for j in 0..nh {
                let i = sig(a[j]);
                let f = sig(a[nh + j]);
                let gg = a[2 * nh + j].tanh();
                let o = sig(a[3 * nh + j]);
                self.c[j] = f * self.c[j] + i * gg;
                self.h[j] = o * self.c[j].tanh();
            }
            for l in 0..nl {
                let mut s = g(&m.b_head, l);
                for k in 0..nh {
                    s += g(&m.w_head, l * nh + k) * self.h[k];
                }
                if let Some(sk) = &m.skip {
                    // Latent skip on v_f = s (no play stage in this reference).
                    for (t, f) in sk.factors.iter().enumerate() {
                        let term: f64 = f.iter().map(|&q| v[q]).product();
                        s += g(&sk.w, l * sk.terms() + t) * term;
                    }
                }
                let z = (s * g(&m.latent_scale, l) + g(&m.latent_offset, l)).clamp(-1.0, 1.0);
                self.z[l] = z;
                self.z_prev[l] = (z - g(&m.latent_offset, l)) / g(&m.latent_scale, l);
            }
            let mut d = vec![0.0; nd];
            for r in 0..nd {
                let mut s = g(&m.b_dec1, r);
                for k in 0..nl {
                    s += g(&m.w_dec1, r * nl + k) * self.z[k];
                }
                d[r] = s.tanh();
            }
            let mut x: Vec<f64> = (0..no)
                .map(|r| {
                    let mut s = g(&m.b_dec2, r);
                    for k in 0..nd {
                        s += g(&m.w_dec2, r * nd + k) * d[k];
                    }
                    s * g(&m.output_scale, r) + g(&m.output_offset, r)
                })
                .collect();
            if let Some(inertia) = &m.inertia {
                // x += w · (s_k − 2 s_{k−1} + s_{k−2}), warm start s_{−1} = s_{−2} = s_0.
                let s = v[..nf].to_vec();
                let (s1, s2) = self.history.get_or_insert_with(|| (s.clone(), s.clone()));
                for r in 0..no {
                    for j in 0..nf {
                        x[r] += g(&inertia.w, r * nf + j) * (s[j] - 2.0 * s1[j] + s2[j]);
                    }
                }
                *s2 = std::mem::replace(s1, s);
            }
            x
        }
    }

    /// Largest |runtime − reference| / output_scale over all DOFs and steps, and the same for
    /// the latent.
    fn compare(spec: &ModelSpec, precision: Precision, seed: u64, steps: usize) -> (f64, f64) {
        let file = encode(spec, precision).unwrap();
        let model = StudyModel::from_bytes(&file).unwrap();
        let reference_spec = match precision {
            Precision::Int8 => spec.quantised(),
            _ => spec.clone(),
        };
        let mut reference = Reference::new(&reference_spec);
        let mut state = model.new_state();
        let forcing = random_forcing(seed, spec, steps);
        let (mut worst_x, mut worst_z) = (0.0f64, 0.0f64);
        for fk in forcing.chunks_exact(4) {
            let fa: [f32; 4] = fk.try_into().unwrap();
            let x = *model.step(&mut state, &fa);
            let xr = reference.step(fk);
            for ((a, b), s) in x.iter().zip(&xr).zip(&spec.output_scale) {
                worst_x = worst_x.max((f64::from(*a) - b).abs() / f64::from(*s));
            }
            for (a, b) in state.latent().iter().zip(&reference.z) {
                worst_z = worst_z.max((f64::from(*a) - b).abs());
            }
        }
        (worst_x, worst_z)
    }

    // Tolerance for runtime (f32) vs reference (f64) on the same weights, in normalised output
    // units (and latent units): one step's rounding is at most ~ (terms per dot product ≈ 50) ·
    // 2⁻²⁴ ≈ 3e-6; the forget gate (|f| < 1) makes the recurrence contracting, so errors do not
    // accumulate beyond that order. Measured worst case over 2000 steps and 4 seeds: 3e-7.
    // Any arithmetic slip (gate order, a missed clamp or scaling) gives errors of order 0.1–1.
    const F32_VS_F64_TOL: f64 = 5e-6;

    #[test]
    fn f32_step_matches_f64_reference() {
        for seed in 0..4 {
            let spec = ModelSpec::random(seed, Dims::STUDY);
            let (x, z) = compare(&spec, Precision::F32, 100 + seed, 2000);
            assert!(x < F32_VS_F64_TOL, "seed {seed}: output error {x:e}");
            assert!(z < F32_VS_F64_TOL, "seed {seed}: latent error {z:e}");
        }
    }

    #[test]
    fn f32_and_int8_steps_with_a_latent_skip_match_the_f64_reference() {
        // 35 terms (every product of at most three scaled forcing channels): each adds one
        // f32 rounding per factor and one per multiply-add, ~35 · 4 · 2⁻²⁴ ≈ 8e-6 of the terms'
        // magnitude at worst; the measured error stays within the tolerance of the head alone.
        for seed in 0..4 {
            let spec = ModelSpec::random(seed, Dims::STUDY).with_random_skip(seed, false);
            assert_eq!(spec.skip_terms(), 35);
            for precision in [Precision::F32, Precision::Int8] {
                let (x, z) = compare(&spec, precision, 300 + seed, 2000);
                assert!(
                    x < F32_VS_F64_TOL,
                    "seed {seed} {precision:?}: output {x:e}"
                );
                assert!(
                    z < F32_VS_F64_TOL,
                    "seed {seed} {precision:?}: latent {z:e}"
                );
            }
            // The skip changes the output: without it the same weights differ by far more.
            let plain = ModelSpec {
                skip: None,
                inertia: None,
                ..spec.clone()
            };
            let a = StudyModel::from_bytes(&encode(&spec, Precision::F32).unwrap())
                .unwrap()
                .skip_terms();
            assert_eq!(a, 35);
            let (mut ref_a, mut ref_b) = (Reference::new(&spec), Reference::new(&plain));
            let mut diff = 0.0f64;
            for fk in random_forcing(5, &spec, 200).chunks_exact(4) {
                ref_a.step(fk);
                ref_b.step(fk);
                for (p, q) in ref_a.z.iter().zip(&ref_b.z) {
                    diff = diff.max((p - q).abs());
                }
            }
            assert!(
                diff > 1e-2,
                "seed {seed}: skip moves the latent by only {diff:e}"
            );
        }
    }

    #[test]
    fn f32_and_int8_steps_with_an_inertia_correction_match_the_f64_reference() {
        // The correction adds FORCING = 4 products per output to the reference's f64 sum; the
        // runtime's f32 scaled forcing differs from the reference's by 2⁻²⁴ relative, its second
        // difference (|s| ≲ 3) by ~1e-6 absolute, times |w| ≤ 0.005 output scales: far inside
        // the tolerance. A slip in the rule (order, sign, warm start, history shift) gives
        // errors of the correction's own size, 1e-3 to 1e-2 output scales (asserted below).
        for seed in 0..2 {
            let spec = ModelSpec::random(seed, Dims::STUDY).with_random_inertia(seed);
            for precision in [Precision::F32, Precision::Int8] {
                let (x, z) = compare(&spec, precision, 400 + seed, 2000);
                assert!(
                    x < F32_VS_F64_TOL,
                    "seed {seed} {precision:?}: output {x:e}"
                );
                assert!(
                    z < F32_VS_F64_TOL,
                    "seed {seed} {precision:?}: latent {z:e}"
                );
            }
            // How much the correction moves the output on random_forcing: each DOF's largest
            // change over its range without the correction.
            let plain = ModelSpec {
                inertia: None,
                ..spec.clone()
            };
            let (mut a, mut b) = (Reference::new(&spec), Reference::new(&plain));
            let no = 62;
            let (mut lo, mut hi, mut moved) =
                (vec![f64::MAX; no], vec![f64::MIN; no], vec![0.0; no]);
            for fk in random_forcing(6, &spec, 2000).chunks_exact(4) {
                let (xa, xb) = (a.step(fk), b.step(fk));
                for r in 0..no {
                    lo[r] = lo[r].min(xb[r]);
                    hi[r] = hi[r].max(xb[r]);
                    moved[r] = f64::max(moved[r], (xa[r] - xb[r]).abs());
                }
            }
            let mut rel: Vec<f64> = (0..no).map(|r| moved[r] / (hi[r] - lo[r])).collect();
            rel.sort_by(f64::total_cmp);
            let (min, median, max) = (rel[0], rel[no / 2], rel[no - 1]);
            // `with_random_inertia`'s promise: about 1–5 % of a DOF's range.
            assert!(
                min > 1e-3 && (0.01..0.05).contains(&median) && max < 0.15,
                "seed {seed}: the correction moves a DOF by {min}..{max} of its range, median {median}"
            );
        }
    }

    #[test]
    fn the_inertia_correction_adds_w_times_the_second_difference_in_closed_form() {
        // Scaled forcing quadratic in k, s_k[j] = a_j + b_j k + c_j k², all dyadic with few bits
        // (forcing offsets 0, scales powers of two), so every s, every difference and every
        // product w · d below is exact in f32: d = 0 at step 0 (warm start), s_1 − s_0 =
        // b + c at step 1, 2c from step 2 on. The output with the correction must then be,
        // bit for bit, the output without it plus w · d summed in index order in f32; the
        // latent, the LSTM state and the envelope status must be those without it.
        let mut plain = ModelSpec::random_with_play(5, Dims::STUDY, 0, true);
        plain.forcing_offset = vec![0.0; 4];
        plain.forcing_scale = vec![4194304.0, 4194304.0, 134217728.0, 134217728.0];
        let with = plain.clone().with_random_inertia(5);
        let w = with.inertia.as_ref().unwrap().w.clone();
        let zero = ModelSpec {
            inertia: Some(crate::InertiaSpec {
                w: vec![0.0; 62 * 4],
            }),
            ..plain.clone()
        };
        let abc = [
            (0.5, 0.0625, -0.0009765625),
            (-0.25, -0.03125, 0.001953125),
            (1.0, 0.015625, 0.00048828125),
            (0.0, 0.125, -0.00146484375),
        ];
        let s_at = |k: usize, j: usize| -> f32 {
            let (a, b, c) = abc[j];
            let k = k as f64;
            (a + b * k + c * k * k) as f32
        };
        let forcing = |k: usize| -> [f32; 4] {
            core::array::from_fn(|j| s_at(k, j) * plain.forcing_scale[j])
        };
        let all = [
            Precision::F32,
            Precision::Int8,
            Precision::Fixed16,
            Precision::Fixed8,
        ];
        for precision in all {
            let files = [&plain, &with, &zero].map(|s| encode(s, precision).unwrap());
            let [a, b, z] = files.each_ref().map(|f| StudyModel::from_bytes(f).unwrap());
            assert!(!a.has_inertia() && b.has_inertia() && z.has_inertia());
            let (mut sa, mut sb, mut sz) = (a.new_state(), b.new_state(), z.new_state());
            let mut first = Vec::new();
            for k in 0..40 {
                let fk = forcing(k);
                let d: [f32; 4] = core::array::from_fn(|j| match k {
                    0 => 0.0,
                    1 => s_at(1, j) - s_at(0, j),
                    _ => (2.0 * abc[j].2) as f32,
                });
                // The forcing is what the closed form says.
                for (j, (u, scale)) in fk.iter().zip(&plain.forcing_scale).enumerate() {
                    assert_eq!(u / scale, s_at(k, j));
                }
                let (xa, xb, xz) = (
                    *a.step(&mut sa, &fk),
                    *b.step(&mut sb, &fk),
                    *z.step(&mut sz, &fk),
                );
                for r in 0..62 {
                    let mut want = xa[r];
                    for j in 0..4 {
                        want += w[r * 4 + j] * d[j];
                    }
                    assert_eq!(
                        xb[r].to_bits(),
                        want.to_bits(),
                        "{precision:?} step {k} DOF {r}"
                    );
                    assert_eq!(
                        xz[r].to_bits(),
                        xa[r].to_bits(),
                        "{precision:?}: zero weights"
                    );
                }
                if k == 0 {
                    assert_eq!(xa, xb, "{precision:?}: nothing is added at the first step");
                }
                for s in [&sb, &sz] {
                    assert_eq!(s.latent(), sa.latent());
                    assert_eq!(s.fed_back_latent(), sa.fed_back_latent());
                    assert_eq!(s.hidden(), sa.hidden());
                    assert_eq!(s.cell(), sa.cell());
                    assert_eq!(s.envelope(), sa.envelope());
                }
                first.push(xb);
            }
            assert!(first[39].iter().zip(&first[0]).any(|(p, q)| p != q));
            // A reset restores the warm start: the same forcing replays the same bits.
            b.reset(&mut sb);
            assert_eq!(sb, b.new_state());
            for (k, x) in first.iter().enumerate() {
                assert_eq!(b.step(&mut sb, &forcing(k)), x, "{precision:?} replay {k}");
            }
            // A model without the correction never touches the history.
            let mut rest = a.new_state();
            a.step(&mut rest, &forcing(3));
            assert_eq!(rest.s_prev, [0.0; 4]);
            assert_eq!(rest.history, 0);
            // Non-finite forcing poisons the output until a reset, in every precision (the
            // fixed-point engine alone would map the NaN to 0 and recover).
            b.step(&mut sb, &[f32::NAN, 0.0, 0.0, 0.0]);
            for k in 0..5 {
                let x = b.step(&mut sb, &forcing(k));
                assert!(x.iter().all(|x| x.is_nan()), "{precision:?} {k}");
            }
            b.reset(&mut sb);
            assert_eq!(b.step(&mut sb, &forcing(0)), &first[0]);
        }
    }

    #[test]
    fn int8_step_matches_f64_reference_on_dequantised_weights() {
        for seed in 0..4 {
            let spec = ModelSpec::random(seed, Dims::STUDY);
            let (x, z) = compare(&spec, Precision::Int8, 200 + seed, 2000);
            assert!(x < F32_VS_F64_TOL, "seed {seed}: output error {x:e}");
            assert!(z < F32_VS_F64_TOL, "seed {seed}: latent error {z:e}");
        }
    }

    #[test]
    fn int8_costs_a_few_percent_of_the_output_range_at_most() {
        // int8 vs f32 file of the same random model, free run: per-row quantisation perturbs each
        // weight by ≤ max|w_row|/254; `examples/int8_accuracy.rs` measures over 20 000 steps and
        // 8 seeds a worst difference of 4.0 % of a DOF's range (RMS 0.45 %). A broken quantiser
        // (wrong scale, sign, or row) gives differences of the order of the range itself.
        for seed in 0..2 {
            let spec = ModelSpec::random(seed, Dims::STUDY);
            let f_file = encode(&spec, Precision::F32).unwrap();
            let q_file = encode(&spec, Precision::Int8).unwrap();
            let (f, q) = (
                StudyModel::from_bytes(&f_file).unwrap(),
                StudyModel::from_bytes(&q_file).unwrap(),
            );
            let (mut fs, mut qs) = (f.new_state(), q.new_state());
            let (mut lo, mut hi, mut worst) = ([f32::MAX; 62], [f32::MIN; 62], [0.0f32; 62]);
            for fk in random_forcing(1000 + seed, &spec, 2000).chunks_exact(4) {
                let fk: &[f32; 4] = fk.try_into().unwrap();
                let (xf, xq) = (*f.step(&mut fs, fk), *q.step(&mut qs, fk));
                for i in 0..62 {
                    lo[i] = lo[i].min(xf[i]);
                    hi[i] = hi[i].max(xf[i]);
                    worst[i] = worst[i].max((xf[i] - xq[i]).abs());
                }
            }
            for i in 0..62 {
                let rel = worst[i] / (hi[i] - lo[i]);
                assert!(rel < 0.06, "seed {seed} DOF {i}: {rel}");
            }
        }
    }

    #[test]
    fn clamp_pins_a_saturated_latent_to_the_tanh_range() {
        // A head bias of ±50 normalised units drives z = ẑ·scale + offset far outside (−1, 1):
        // the runtime must return exactly ±1 and feed back (±1 − offset)/scale, as the reference
        // (which clamps in f64) does.
        let mut spec = ModelSpec::random(11, Dims::STUDY);
        spec.b_head = vec![50.0, -50.0, 50.0, -50.0];
        let file = encode(&spec, Precision::F32).unwrap();
        let model = StudyModel::from_bytes(&file).unwrap();
        let mut state = model.new_state();
        for fk in random_forcing(3, &spec, 50).chunks_exact(4) {
            model.step(&mut state, fk.try_into().unwrap());
            assert_eq!(state.latent(), &[1.0, -1.0, 1.0, -1.0]);
            for j in 0..4 {
                let expected = (state.latent()[j] - spec.latent_offset[j]) / spec.latent_scale[j];
                assert_eq!(state.fed_back_latent()[j], expected);
            }
        }
        let (x, z) = compare(&spec, Precision::F32, 3, 500);
        assert!(x < F32_VS_F64_TOL && z < F32_VS_F64_TOL, "{x:e} {z:e}");
    }

    #[test]
    fn reset_restores_the_rest_state_and_replays_identically() {
        let spec = ModelSpec::random(2, Dims::STUDY);
        let file = encode(&spec, Precision::Int8).unwrap();
        let model = StudyModel::from_bytes(&file).unwrap();
        let fresh = model.new_state();
        assert_eq!(fresh.latent().as_slice(), spec.z_init.as_slice());
        let forcing = random_forcing(8, &spec, 300);
        let run = |state: &mut StudyState| -> Vec<[f32; 62]> {
            forcing
                .chunks_exact(4)
                .map(|fk| *model.step(state, fk.try_into().unwrap()))
                .collect()
        };
        let mut state = model.new_state();
        let first = run(&mut state);
        assert_ne!(state, fresh);
        model.reset(&mut state);
        assert_eq!(state, fresh);
        let second = run(&mut state);
        // Bit-identical replay: same inputs, same state, deterministic arithmetic.
        assert!(first
            .iter()
            .flatten()
            .zip(second.iter().flatten())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn a_file_of_other_dimensions_is_rejected_with_the_dimension() {
        let dims = Dims {
            hidden: 20,
            ..Dims::STUDY
        };
        let file = encode(&ModelSpec::random(1, dims), Precision::F32).unwrap();
        assert_eq!(
            StudyModel::from_bytes(&file).unwrap_err(),
            Error::DimensionMismatch {
                field: "hidden",
                expected: 45,
                found: 20
            }
        );
        assert!(Model::<4, 4, 20, 62, 62>::from_bytes(&file).is_ok());
    }

    #[test]
    fn an_identity_play_mix_computes_the_bits_of_no_mix_and_a_mix_moves_the_output() {
        // Row o = c · P + j of the mix the unit vector of channel c: u_o = 0 + 0·s₀ + … + 1·s_c
        // + … is s_c exactly, so the version-5 file steps bit for bit as the version-4 one,
        // for f32 and int8 (whose play stage is f32); in fixed point the unit row is the Q15
        // weight 2¹⁵, `(2¹⁵ · s_q) >>ᵣ 15 = s_q`, and `R_o = R_c`, so every threshold, folded
        // column and skip weight is the unmixed file's too. A random mix changes the outputs.
        type Play<'a> = StudyPlayModel<'a, 4>;
        let plain = ModelSpec::random_with_play(8, Dims::STUDY, 4, true).with_random_skip(8, true);
        let mut identity = plain.clone();
        let p = identity.play.as_mut().unwrap();
        p.mix = Some(
            (0..16)
                .flat_map(|o| (0..4).map(move |c| if o / 4 == c { 1.0 } else { 0.0 }))
                .collect(),
        );
        let mixed = plain.clone().with_random_play_mix(8);
        let forcing = random_forcing(4, &plain, 300);
        let all = [
            Precision::F32,
            Precision::Int8,
            Precision::Fixed16,
            Precision::Fixed8,
        ];
        for precision in all {
            let files = [&plain, &identity, &mixed].map(|s| encode(s, precision).unwrap());
            assert_eq!([files[0][4], files[1][4], files[2][4]], [4, 5, 5]);
            let [a, b, c] = files.each_ref().map(|f| Play::from_bytes(f).unwrap());
            assert!(!a.has_play_mix() && b.has_play_mix() && c.has_play_mix());
            let (mut sa, mut sb, mut sc) = (a.new_state(), b.new_state(), c.new_state());
            assert_eq!(sa, sb, "the same rest state");
            let mut moved = 0.0f32;
            for fk in forcing.chunks_exact(4) {
                let fk: &[f32; 4] = fk.try_into().unwrap();
                let (xa, xb, xc) = (
                    *a.step(&mut sa, fk),
                    *b.step(&mut sb, fk),
                    *c.step(&mut sc, fk),
                );
                assert!(xa.iter().zip(&xb).all(|(p, q)| p.to_bits() == q.to_bits()));
                assert_eq!(sa, sb);
                for (p, q) in xa.iter().zip(&xc) {
                    moved = moved.max((p - q).abs());
                }
            }
            assert!(
                moved > 1e-4,
                "{precision:?}: a random mix moves x by {moved:e} m only"
            );
        }
        // After a reset each mixed operator sits at its input's value at rest, Σ_c w_oc · rest_c.
        let file = encode(&mixed, Precision::F32).unwrap();
        let model = Play::from_bytes(&file).unwrap();
        let state = model.new_state();
        let p = mixed.play.as_ref().unwrap();
        let w = p.mix.as_ref().unwrap();
        for (o, y) in state.play().as_flattened().iter().enumerate() {
            let want: f64 = (0..4)
                .map(|c| f64::from(w[o * 4 + c]) * f64::from(p.rest[c]))
                .sum();
            assert!(
                (f64::from(*y) - want).abs() <= 1e-6 * (1.0 + want.abs()),
                "operator {o}"
            );
        }
        // Fixed point: the same value in the operator's unit u_o / R_o (R_k = 8, R_o = 8 Σ|w|),
        // within the Q15 rounding of the rest inputs (½ step each, weighted by |m| summing to 1),
        // of the mix weights (½ step each, times |rest_q| ≤ 1) and of the final shift (½).
        for precision in [Precision::Fixed16, Precision::Fixed8] {
            let file = encode(&mixed, precision).unwrap();
            let state = Play::from_bytes(&file).unwrap().new_state();
            for (o, y) in state.play().as_flattened().iter().enumerate() {
                let row = &w[o * 4..o * 4 + 4];
                let r_o: f64 = row.iter().map(|v| 8.0 * f64::from(*v).abs()).sum();
                let want: f64 = (0..4)
                    .map(|c| f64::from(row[c]) * f64::from(p.rest[c]))
                    .sum::<f64>()
                    / r_o;
                let tol = (0.5 + 4.0 * 0.5 + 0.5) / 32768.0;
                assert!(
                    (f64::from(*y) - want).abs() <= tol,
                    "{precision:?} operator {o}: {y} vs {want}"
                );
            }
        }
    }

    #[test]
    fn study_state_is_680_bytes_and_808_with_eight_play_operators() {
        // 644 and 772 before format v6 added the inertia history (2 · 4 f32 and a u32).
        assert_eq!(core::mem::size_of::<StudyState>(), 680);
        assert_eq!(core::mem::size_of::<StudyPlayState<8>>(), 808);
    }

    #[test]
    fn accessors_report_the_file() {
        let spec = ModelSpec::random(4, Dims::STUDY);
        let file = encode(&spec, Precision::F32).unwrap();
        let model = StudyModel::from_bytes(&file).unwrap();
        assert_eq!(model.dims(), Dims::STUDY);
        assert_eq!(model.dt_s(), spec.dt_s);
        assert_eq!(model.dof_name(0), Some("x1"));
        assert_eq!(model.dof_name(61), Some("y31"));
        assert_eq!(model.dof_name(62), None);
        assert!(model
            .dof_names()
            .eq(spec.dof_names.iter().map(String::as_str)));
    }
}

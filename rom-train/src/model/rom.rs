//! The trained reduced-order model on the host, in f64: the arithmetic of docs/rom-math.md
//! plus the encoder (which the embedded file leaves out) for evaluating the autoencoder.
//!
//! Its file, `model-host.json` (format tag [`HOST_FORMAT`]), is owned here: [`Rom::save`]
//! writes it, [`Rom::load`] / [`Rom::from_json`] read and check it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::data::envelope::Envelope;
use crate::data::scaling::Scaling;
use crate::error::Error;
use crate::io::write_atomic;
use crate::model::autoencoder::Autoencoder;
use crate::model::inertia::Inertia;
use crate::model::latent_lstm::LatentLstm;
use crate::model::play::PlayBank;
use crate::tensor::Tensor;

/// File format tag of a host model (JSON).
pub const HOST_FORMAT: &str = "ssi-rom-host-model";

/// Everything the ROM is: scalings, autoencoder, LSTM, rest latent, and optionally play
/// operators on the scaled loads and the training envelope of the loads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rom {
    /// Always [`HOST_FORMAT`].
    pub format: String,
    /// Sample period (s).
    pub dt_s: f64,
    /// Output DOF names (`x1..xN, y1..yN`).
    pub dof_names: Vec<String>,
    /// Scaling of the loads (N, N·m); `forcing` in the file, as rom-infer names the loads.
    #[serde(rename = "forcing")]
    pub load_scaling: Scaling,
    /// Output scaling (m).
    pub output: Scaling,
    /// Encoder and decoder (input and output normalised by `output`).
    pub autoencoder: Autoencoder,
    /// The latent LSTM (carries the latent scaling).
    pub lstm: LatentLstm,
    /// Latent of the structure at rest (raw bottleneck units, in (−1, 1)).
    pub z_init: Vec<f64>,
    /// Play operators on the *scaled* loads (thresholds and rest inputs in scaled units, the
    /// same number of thresholds on every channel); their outputs, channel-major, follow the
    /// scaled loads in the LSTM's forcing input ([`Rom::lstm_forcing`]). `None`: the study's
    /// LSTM, whose forcing is the scaled loads alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub play: Option<PlayBank>,
    /// Where the training loads lie, in scaled units; `None` for a model trained without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub envelope: Option<Envelope>,
    /// Quasi-static inertia correction added to the decoder's output; the autoencoder and
    /// the LSTM model the displacements without it ([`Rom::quasi_static`]). `None`: the
    /// decoder's output alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<Inertia>,
}

/// The LSTM's forcing for *scaled* loads `scaled` (`load channels × steps`): the loads, then,
/// with a play bank, its operators' outputs from rest, channel-major. Training builds its
/// inputs through this function and [`Rom::lstm_forcing`] calls it, so the features a model
/// is trained on are the ones it predicts with.
///
/// # Panics
/// If `play` has another number of channels than `scaled`.
pub fn forcing(play: Option<&PlayBank>, scaled: &Tensor) -> Tensor {
    match play {
        None => scaled.clone(),
        Some(bank) => {
            let p = bank.transform(scaled);
            let (nf, np) = (scaled.rows(), p.rows());
            Tensor::from_fn(nf + np, scaled.cols(), |r, k| {
                if r < nf {
                    scaled.col(k)[r]
                } else {
                    p.col(k)[r - nf]
                }
            })
        }
    }
}

impl Rom {
    /// Output DOFs.
    pub fn dofs(&self) -> usize {
        self.dof_names.len()
    }

    /// Normalised rest latent `(z_init − latent_offset) / latent_scale`.
    pub fn z0(&self) -> Vec<f64> {
        let s = &self.lstm.latent_scaling;
        self.z_init
            .iter()
            .enumerate()
            .map(|(l, z)| (z - s.offset[l]) / s.scale[l])
            .collect()
    }

    /// The inertia correction (`dofs × steps`, m) for `loads` (`load channels × steps`, SI);
    /// `None` without [`Rom::inertia`].
    pub fn inertia_correction(&self, loads: &Tensor) -> Option<Tensor> {
        self.inertia
            .as_ref()
            .map(|i| i.correction(loads, self.dt_s))
    }

    /// What the autoencoder and the LSTM model: displacements `x` (`dofs × steps`, m) less
    /// the inertia correction of `loads`; `x` itself without [`Rom::inertia`].
    pub fn quasi_static(&self, x: &Tensor, loads: &Tensor) -> Tensor {
        match &self.inertia {
            Some(i) => i.remove(x, loads, self.dt_s),
            None => x.clone(),
        }
    }

    /// `x` plus the inertia correction of `loads` (the inverse of [`Rom::quasi_static`]).
    pub fn with_inertia(&self, mut x: Tensor, loads: &Tensor) -> Tensor {
        if let Some(c) = self.inertia_correction(loads) {
            for (v, d) in x.data_mut().iter_mut().zip(c.data()) {
                *v += d;
            }
        }
        x
    }

    /// Latent of normalised snapshots.
    pub fn encode(&self, x: &Tensor) -> Tensor {
        self.autoencoder.encode(&self.output.normalise(x))
    }

    /// Physical displacements of raw latents `z` (docs/rom-math.md, steps 6–7).
    pub fn decode(&self, z: &Tensor) -> Tensor {
        self.output.denormalise(&self.autoencoder.decode(z))
    }

    /// Autoencoder reconstruction of physical displacements `x` (`dofs × steps`).
    pub fn reconstruct(&self, x: &Tensor) -> Tensor {
        self.output
            .denormalise(&self.autoencoder.reconstruct(&self.output.normalise(x)))
    }

    /// The LSTM's forcing input for *scaled* loads (`load channels × steps`): the scaled
    /// loads, followed (without [`Rom::play`], nothing follows) by the play operators'
    /// outputs from rest, channel-major; `(load channels + operators) × steps`
    /// ([`forcing`], the one definition training uses too).
    pub fn lstm_forcing(&self, scaled: &Tensor) -> Tensor {
        forcing(self.play.as_ref(), scaled)
    }

    /// Fraction of the samples of `loads` (`load channels × steps`, SI) outside the training
    /// envelope, or `None` if the model has none.
    pub fn outside_envelope(&self, loads: &Tensor) -> Option<f64> {
        let env = self.envelope.as_ref()?;
        Some(env.outside_fraction(&self.load_scaling.normalise(loads)))
    }

    /// Free-run latents `z_k` (`latent × steps`) for loads (`load channels × steps`, SI).
    pub fn predict_latent(&self, loads: &Tensor) -> Tensor {
        let s = self.lstm_forcing(&self.load_scaling.normalise(loads));
        let z = self.lstm.free_run(s.data(), 1, &self.z0());
        let nl = self.lstm.latent();
        Tensor::from_fn(nl, loads.cols(), |l, k| z[k * nl + l])
    }

    /// ROM prediction: displacements (`dofs × steps`, m) for loads (`load channels × steps`,
    /// SI), a free run from rest, with the inertia correction when the model has one.
    pub fn predict(&self, loads: &Tensor) -> Tensor {
        self.with_inertia(self.decode(&self.predict_latent(loads)), loads)
    }

    /// Writes the model as JSON.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        crate::model::validate::validate(self)
            .map_err(|d| Error::Model(format!("refusing to write {}: {d}", path.display())))?;
        let text = serde_json::to_string(self).map_err(|e| Error::Model(e.to_string()))?;
        write_atomic(path, text.as_bytes())
    }

    /// Reads a model written by [`Rom::save`].
    pub fn load(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_json(&bytes, path)
    }

    /// Parses the contents of a model file written by [`Rom::save`]; `path` names it in
    /// errors.
    pub fn from_json(bytes: &[u8], path: &Path) -> Result<Self, Error> {
        if bytes.starts_with(&rom_infer::format::MAGIC) {
            return Err(Error::Model(format!(
                "{}: this is a rom-infer model file (.rom); pass the host model, model-host.json",
                path.display()
            )));
        }
        let rom: Rom = serde_json::from_slice(bytes)
            .map_err(|e| Error::Model(format!("{}: {e}", path.display())))?;
        if rom.format != HOST_FORMAT {
            return Err(Error::Model(format!(
                "{}: format `{}`, expected `{HOST_FORMAT}`",
                path.display(),
                rom.format
            )));
        }
        crate::model::validate::validate(&rom)
            .map_err(|d| Error::Model(format!("{}: {d}", path.display())))?;
        Ok(rom)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// A random model of the given sizes (every scaling of the right length).
    pub(crate) fn random_rom(
        seed: u64,
        load_channels: usize,
        latent: usize,
        hidden: usize,
        dofs: usize,
    ) -> Rom {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let scaling = |n: usize| Scaling {
            offset: (0..n).map(|i| 0.1 * i as f64).collect(),
            scale: (0..n).map(|i| 1.0 + i as f64).collect(),
        };
        Rom {
            format: HOST_FORMAT.into(),
            dt_s: 0.02,
            dof_names: fom_sim::displacement_columns(dofs / 2),
            load_scaling: scaling(load_channels),
            output: scaling(dofs),
            autoencoder: Autoencoder::new(dofs, 6, latent, &mut rng),
            lstm: LatentLstm::new(load_channels, scaling(latent), hidden, &mut rng),
            z_init: vec![0.0; latent],
            play: None,
            envelope: None,
            inertia: None,
        }
    }

    #[test]
    fn a_saved_model_loads_back_equal_and_foreign_files_are_refused() {
        let rom = random_rom(3, 4, 2, 5, 6);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.json");
        rom.save(&path).unwrap();
        assert_eq!(Rom::load(&path).unwrap(), rom);
        // The file keeps rom-infer's name for the loads' scaling.
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"forcing\":{\"offset\""), "{}", &text[..200]);
        let other = text.replace(HOST_FORMAT, "something-else");
        let e = Rom::from_json(other.as_bytes(), &path).unwrap_err();
        assert!(e.to_string().contains("something-else"), "{e}");
    }
}

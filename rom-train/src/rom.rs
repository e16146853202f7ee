//! The trained reduced-order model on the host, in f64: the arithmetic of docs/rom-math.md
//! plus the encoder (which the embedded file leaves out) for evaluating the autoencoder.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::autoencoder::Autoencoder;
use crate::scaling::Scaling;
use crate::sequence::LatentLstm;
use crate::tensor::Tensor;
use crate::Error;

/// File format tag of a host model (JSON).
pub const HOST_FORMAT: &str = "ssi-rom-host-model";

/// Everything the ROM is: scalings, autoencoder, LSTM, rest latent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rom {
    /// Always [`HOST_FORMAT`].
    pub format: String,
    /// Sample period (s).
    pub dt_s: f64,
    /// Output DOF names (`x1..xN, y1..yN`).
    pub dof_names: Vec<String>,
    /// Forcing scaling (N, N·m).
    pub forcing: Scaling,
    /// Output scaling (m).
    pub output: Scaling,
    /// Encoder and decoder (input and output normalised by `output`).
    pub autoencoder: Autoencoder,
    /// The latent LSTM (carries the latent scaling).
    pub lstm: LatentLstm,
    /// Latent of the structure at rest (raw bottleneck units, in (−1, 1)).
    pub z_init: Vec<f64>,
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

    /// Free-run latents `z_k` (`latent × steps`) for loads `u` (`4 × steps`, SI).
    pub fn predict_latent(&self, loads: &Tensor) -> Tensor {
        let s = self.forcing.normalise(loads);
        let z = self.lstm.free_run(s.data(), 1, &self.z0());
        let nl = self.lstm.latent();
        Tensor::from_fn(nl, loads.cols(), |l, k| z[k * nl + l])
    }

    /// ROM prediction: displacements (`dofs × steps`, m) for loads (`4 × steps`, SI).
    pub fn predict(&self, loads: &Tensor) -> Tensor {
        self.decode(&self.predict_latent(loads))
    }

    /// Writes the model as JSON.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let text = serde_json::to_string(self).map_err(|e| Error::Model(e.to_string()))?;
        crate::checkpoint::write_atomic(path, text.as_bytes())
    }

    /// Reads a model written by [`Rom::save`].
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let rom: Rom = serde_json::from_str(&text)
            .map_err(|e| Error::Model(format!("{}: {e}", path.display())))?;
        if rom.format != HOST_FORMAT {
            return Err(Error::Model(format!(
                "{}: format `{}`, expected `{HOST_FORMAT}`",
                path.display(),
                rom.format
            )));
        }
        Ok(rom)
    }
}

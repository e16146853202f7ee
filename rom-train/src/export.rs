//! Export to rom-infer's model file (f32 or int8, every scaling inside; rom-infer owns the
//! format, `rom-infer/FORMAT.md`), and rom-infer's engine on such a file as a [`Predictor`]
//! ([`Embedded`]), which the pipeline scores beside the host model and `predict` runs.
//!
//! rom-infer calls the loads the model's *forcing* (`Dims::forcing`, `forcing_offset`, …);
//! here they are the loads throughout, and [`spec`] maps one name onto the other.

use std::path::Path;

use rom_infer::{Dims, ModelSpec, Precision, StudyModel};

use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::io::write_atomic;
use crate::model::rom::Rom;
use crate::tensor::Tensor;

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn infer_err(e: rom_infer::Error) -> Error {
    Error::Model(format!("rom-infer: {e}"))
}

/// The model file's contents for `rom` (weights row-major, f32).
pub fn spec(rom: &Rom) -> ModelSpec {
    let l = &rom.lstm;
    let dims = Dims {
        forcing: l.load_channels() as u32,
        latent: l.latent() as u32,
        hidden: l.hidden() as u32,
        dec_hidden: rom.autoencoder.dec1.n_out() as u32,
        output: rom.dofs() as u32,
    };
    let ae = &rom.autoencoder;
    ModelSpec {
        dims,
        dt_s: rom.dt_s as f32,
        dof_names: rom.dof_names.clone(),
        forcing_offset: f32s(&rom.load_scaling.offset),
        forcing_scale: f32s(&rom.load_scaling.scale),
        latent_offset: f32s(&l.latent_scaling.offset),
        latent_scale: f32s(&l.latent_scaling.scale),
        output_offset: f32s(&rom.output.offset),
        output_scale: f32s(&rom.output.scale),
        z_init: f32s(&rom.z_init),
        w_ih: f32s(&l.cell.w_ih.to_row_major()),
        w_hh: f32s(&l.cell.w_hh.to_row_major()),
        b: f32s(l.cell.b.data()),
        w_head: f32s(&l.head.w.to_row_major()),
        b_head: f32s(l.head.b.data()),
        w_dec1: f32s(&ae.dec1.w.to_row_major()),
        b_dec1: f32s(ae.dec1.b.data()),
        w_dec2: f32s(&ae.dec2.w.to_row_major()),
        b_dec2: f32s(ae.dec2.b.data()),
    }
}

/// Encodes `rom` as a rom-infer model file.
pub fn encode(rom: &Rom, precision: Precision) -> Result<Vec<u8>, Error> {
    rom_infer::encode(&spec(rom), precision).map_err(infer_err)
}

/// Writes the model file; returns its size in bytes.
pub fn write(rom: &Rom, precision: Precision, path: &Path) -> Result<usize, Error> {
    let bytes = encode(rom, precision)?;
    write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

/// rom-infer's engine on a model file, validated once by [`Embedded::parse`].
///
/// The engine is compiled for the study's sizes (4, 4, 45, 62, 62); a file of other sizes is
/// rejected with its dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Embedded<'a> {
    model: StudyModel<'a>,
}

impl<'a> Embedded<'a> {
    /// Validates the model file `bytes` (magic, version, CRC, dimensions, values) once.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        Ok(Self {
            model: StudyModel::from_bytes(bytes).map_err(infer_err)?,
        })
    }

    /// The file's weight precision.
    pub fn precision(&self) -> Precision {
        self.model.precision()
    }

    /// The sample period the model was trained for (s).
    pub fn dt_s(&self) -> f64 {
        f64::from(self.model.dt_s())
    }

    /// The output DOF names.
    pub fn dof_names(&self) -> Vec<String> {
        self.model.dof_names().map(str::to_string).collect()
    }

    /// Runs the engine from rest over `loads` (`load channels × steps`, SI); displacements
    /// `output × steps` (m).
    ///
    /// # Errors
    /// [`Error::Data`] when `loads` has another number of channels than the model.
    pub fn run(&self, loads: &Tensor) -> Result<Tensor, Error> {
        let channels = self.model.dims().forcing as usize;
        if loads.rows() != channels {
            return Err(Error::Data(format!(
                "{} load channels, the model file has {channels}",
                loads.rows()
            )));
        }
        let mut state = self.model.new_state();
        let mut x = Tensor::zeros(self.model.dims().output as usize, loads.cols());
        for k in 0..loads.cols() {
            let col = loads.col(k);
            let y = self
                .model
                .step(&mut state, &std::array::from_fn(|i| col[i] as f32));
            for (d, v) in x.col_mut(k).iter_mut().zip(y) {
                *d = f64::from(*v);
            }
        }
        Ok(x)
    }
}

impl Predictor for Embedded<'_> {
    fn label(&self) -> String {
        format!("ROM, rom-infer {}", precision_name(self.precision()))
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
        self.run(loads)
    }
}

/// The precision's name as the report and `metrics.json` write it (`f32`, `int8`, `fixed16`,
/// `fixed8`; `unknown` for a precision newer than this build names).
pub fn precision_name(p: Precision) -> &'static str {
    match p {
        Precision::F32 => "f32",
        Precision::Int8 => "int8",
        Precision::Fixed16 => "fixed16",
        Precision::Fixed8 => "fixed8",
        _ => "unknown",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::rom::tests::random_rom;

    #[test]
    fn the_file_records_the_models_own_sizes() {
        // A load width other than fom-sim's 4 channels: the header must say 2, as the
        // weights (w_ih has 4·hidden × (2 + latent) entries) and the loads' scaling do.
        for channels in [2, 4] {
            let r = random_rom(5, channels, 3, 5, 8);
            let (back, _) = rom_infer::decode(&encode(&r, Precision::F32).unwrap()).unwrap();
            let d = back.dims;
            assert_eq!(
                (d.forcing, d.latent, d.hidden, d.dec_hidden, d.output),
                (channels as u32, 3, 5, 6, 8)
            );
            assert_eq!(back.forcing_scale.len(), channels);
            assert_eq!(back.w_ih.len(), 4 * 5 * (channels + 3));
        }
    }
}

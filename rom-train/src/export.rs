//! Export to rom-infer's model file (f32 or int8, every scaling inside) and the embedded
//! engine as a second predictor (`rom-train predict --engine embedded`).

use std::path::Path;

use rom_infer::{Dims, ModelSpec, Precision, StudyModel};

use crate::tensor::Tensor;
use crate::{Error, Rom};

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
        forcing: l.forcing() as u32,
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
        forcing_offset: f32s(&rom.forcing.offset),
        forcing_scale: f32s(&rom.forcing.scale),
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
    crate::checkpoint::write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

/// Runs a model file with rom-infer's engine on loads `4 × steps` (SI); returns
/// displacements `output × steps` (m) and the file's DOF names.
///
/// The engine is compiled for the study's sizes (4, 4, 45, 62, 62); a file of other sizes is
/// rejected with its dimensions.
pub fn predict_embedded(bytes: &[u8], loads: &Tensor) -> Result<(Tensor, Vec<String>, f64), Error> {
    let model = StudyModel::from_bytes(bytes).map_err(infer_err)?;
    let mut state = model.new_state();
    let out = model.dims().output as usize;
    let mut x = Tensor::zeros(out, loads.cols());
    for k in 0..loads.cols() {
        let col = loads.col(k);
        let u = [col[0] as f32, col[1] as f32, col[2] as f32, col[3] as f32];
        let y = model.step(&mut state, &u);
        for (d, v) in x.col_mut(k).iter_mut().zip(y) {
            *d = f64::from(*v);
        }
    }
    let names = model.dof_names().map(str::to_string).collect();
    Ok((x, names, f64::from(model.dt_s())))
}

/// The sample period (s) a model file was trained for.
pub fn spec_dt(bytes: &[u8]) -> Result<f32, Error> {
    rom_infer::decode(bytes)
        .map(|(s, _)| s.dt_s)
        .map_err(infer_err)
}

/// The precision of a model file.
pub fn precision_of(bytes: &[u8]) -> Result<Precision, Error> {
    rom_infer::decode(bytes).map(|(_, p)| p).map_err(infer_err)
}

#[cfg(test)]
pub(crate) mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::autoencoder::Autoencoder;
    use crate::scaling::Scaling;
    use crate::sequence::LatentLstm;

    /// A random model of the given sizes (every scaling of the right length).
    pub(crate) fn random_rom(
        seed: u64,
        forcing: usize,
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
            format: crate::rom::HOST_FORMAT.into(),
            dt_s: 0.02,
            dof_names: fom_sim::displacement_columns(dofs / 2),
            forcing: scaling(forcing),
            output: scaling(dofs),
            autoencoder: Autoencoder::new(dofs, 6, latent, &mut rng),
            lstm: LatentLstm::new(forcing, scaling(latent), hidden, &mut rng),
            z_init: vec![0.0; latent],
        }
    }

    #[test]
    fn the_file_records_the_models_own_sizes() {
        // A forcing width other than fom-sim's 4 channels: the header must say 2, as the
        // weights (w_ih has 4·hidden × (2 + latent) entries) and the forcing scaling do.
        for forcing in [2, 4] {
            let r = random_rom(5, forcing, 3, 5, 8);
            let (back, _) = rom_infer::decode(&encode(&r, Precision::F32).unwrap()).unwrap();
            let d = back.dims;
            assert_eq!(
                (d.forcing, d.latent, d.hidden, d.dec_hidden, d.output),
                (forcing as u32, 3, 5, 6, 8)
            );
            assert_eq!(back.forcing_scale.len(), forcing);
            assert_eq!(back.w_ih.len(), 4 * 5 * (forcing + 3));
        }
    }
}

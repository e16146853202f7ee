//! What the evaluation scores: anything that predicts the displacement history from a load
//! history. The host ROM and rom-infer's engine on an exported file
//! ([`crate::export::Embedded`]) implement it; a baseline model joins the evaluation and the
//! report by implementing it too.

use crate::error::Error;
use crate::model::rom::Rom;
use crate::tensor::Tensor;

/// A model of the structure's displacements under mudline loads.
pub trait Predictor {
    /// A short name for tables and reports (e.g. `ROM, host f64`).
    fn label(&self) -> String;

    /// Displacements `dofs × steps` (m) for `loads` (`load channels × steps`, SI, sampled at
    /// the predictor's time step), starting from rest.
    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error>;
}

impl Predictor for Rom {
    fn label(&self) -> String {
        "ROM, host f64".into()
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
        Ok(Rom::predict(self, loads))
    }
}

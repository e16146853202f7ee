//! Shared model builders and helpers.

use fom_sim::model::{BeamTheory, Layer, PyLaw};
use fom_sim::Model;

/// The study's pile on linear springs of modulus `k_s` (N/m²) over its whole length.
pub fn linear_soil_model(k_s: f64, beam: BeamTheory, elements: usize) -> Model {
    let mut m = Model::default();
    m.pile.beam = beam;
    m.pile.elements = elements;
    m.soil.layers = vec![Layer {
        top: 0.0,
        bottom: m.pile.length,
        py: PyLaw::Linear { modulus: k_s },
    }];
    m
}

/// Relative difference |a/b − 1|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

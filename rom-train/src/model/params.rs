//! The one list of a model's trainable tensors.
//!
//! Each model type lists its tensors once, with the `params!` macro; the optimiser's
//! moments, the gradient-norm clip and the gradient checks all walk that list. A gradient is
//! a value of the model's own type (made by [`Params::zeros_like`]; non-trainable parts such
//! as an activation kind or a scaling are copied along and unused), so parameters and
//! gradients cannot be listed in different orders.

use crate::tensor::Tensor;

/// A type's trainable tensors, in one fixed order.
pub trait Params: Clone {
    /// The tensors, in order.
    fn tensors(&self) -> Vec<&Tensor>;

    /// The same tensors, mutable, in the same order.
    fn tensors_mut(&mut self) -> Vec<&mut Tensor>;

    /// Sets every tensor to zero.
    fn fill_zero(&mut self) {
        for t in self.tensors_mut() {
            t.fill_zero();
        }
    }

    /// A gradient buffer: a copy of `self` with every tensor zero.
    fn zeros_like(&self) -> Self {
        let mut g = self.clone();
        g.fill_zero();
        g
    }
}

/// Implements [`Params`] for a type from one list of tensor field paths, so that the
/// immutable and the mutable list are generated from the same text:
/// `params!(Dense { w, b });`, `params!(LatentLstm { cell.w_ih, cell.w_hh, cell.b, head.w, head.b });`.
macro_rules! params {
    ($ty:ty { $($($field:ident).+),+ $(,)? }) => {
        impl $crate::model::params::Params for $ty {
            fn tensors(&self) -> Vec<&$crate::tensor::Tensor> {
                vec![$(&self.$($field).+),+]
            }
            fn tensors_mut(&mut self) -> Vec<&mut $crate::tensor::Tensor> {
                vec![$(&mut self.$($field).+),+]
            }
        }
    };
}

pub(crate) use params;

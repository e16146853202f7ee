//! The LSTM cell of the latent model, PyTorch's gate order i, f, g, o with one combined bias
//! (docs/rom-math.md, steps 2–3).
//!
//! It works on batches (`features × batch`, one sample per column) so that training is
//! matrix–matrix. The forward step has a paired backward written from the activations the
//! forward stored; the tests at the bottom check it against central finite differences.

use faer::Accum;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::model::activation::{sigmoid_slice, tanh, tanh_slice};
use crate::model::params::params;
use crate::tensor::{add_row_sums, gemm, view, Tensor};

/// An LSTM cell with PyTorch's gate order i, f, g, o and one combined bias.
///
/// `a = w_ih · v + w_hh · h + b`, `i = σ(a_i)`, `f = σ(a_f)`, `g = tanh(a_g)`, `o = σ(a_o)`,
/// `c ← f ⊙ c + i ⊙ g`, `h ← o ⊙ tanh(c)` (docs/rom-math.md, step 2–3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lstm {
    /// Input weights, `4·hidden × inputs`.
    pub w_ih: Tensor,
    /// Recurrent weights, `4·hidden × hidden`.
    pub w_hh: Tensor,
    /// Bias, `4·hidden × 1`.
    pub b: Tensor,
}

params!(Lstm { w_ih, w_hh, b });

/// What one LSTM step stores for its backward pass (all `· × batch`).
#[derive(Clone, Debug)]
pub struct LstmStepCache {
    /// Activated gates `[i; f; g; o]`, `4·hidden × batch`.
    pub gates: Tensor,
    /// New cell state.
    pub c: Tensor,
    /// `tanh(c)`.
    pub tanh_c: Tensor,
    /// New hidden state.
    pub h: Tensor,
}

impl LstmStepCache {
    /// Zeroed buffers for `hidden` cells and `batch` samples.
    pub fn new(hidden: usize, batch: usize) -> Self {
        Self {
            gates: Tensor::zeros(4 * hidden, batch),
            c: Tensor::zeros(hidden, batch),
            tanh_c: Tensor::zeros(hidden, batch),
            h: Tensor::zeros(hidden, batch),
        }
    }
}

impl Lstm {
    /// Glorot-uniform input weights, `U(±1/√hidden)` recurrent weights, forget-gate bias 1
    /// (the usual choice so that early training does not forget the cell state).
    pub fn new(inputs: usize, hidden: usize, rng: &mut ChaCha8Rng) -> Self {
        let a = (6.0 / (inputs + 4 * hidden) as f64).sqrt();
        let r = 1.0 / (hidden as f64).sqrt();
        Self {
            w_ih: Tensor::from_fn(4 * hidden, inputs, |_, _| rng.random_range(-a..a)),
            w_hh: Tensor::from_fn(4 * hidden, hidden, |_, _| rng.random_range(-r..r)),
            b: Tensor::from_fn(4 * hidden, 1, |i, _| {
                if (hidden..2 * hidden).contains(&i) {
                    1.0
                } else {
                    0.0
                }
            }),
        }
    }

    /// Number of cells.
    pub fn hidden(&self) -> usize {
        self.w_hh.cols()
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.w_ih.cols()
    }

    /// One step for a batch: from input `v` (`inputs × n`) and state `h_prev`, `c_prev`
    /// (`hidden × n`) into `out`.
    ///
    /// # Panics
    /// If the shapes disagree.
    pub fn forward_step(&self, out: &mut LstmStepCache, v: &[f64], h_prev: &[f64], c_prev: &[f64]) {
        let LstmStepCache {
            gates,
            c,
            tanh_c,
            h,
        } = out;
        self.forward_raw(
            gates.data_mut(),
            c.data_mut(),
            tanh_c.data_mut(),
            h.data_mut(),
            v,
            h_prev,
            c_prev,
        );
    }

    /// [`Lstm::forward_step`] on plain buffers: writes the activated gates (`4·hidden × n`),
    /// the new `c`, `tanh(c)` and `h` (`hidden × n`). `h_prev` and `c_prev` may be longer
    /// than `hidden × n`; only their first `hidden × n` entries are read.
    ///
    /// # Panics
    /// If the shapes disagree.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_raw(
        &self,
        gates: &mut [f64],
        c: &mut [f64],
        tanh_c: &mut [f64],
        h: &mut [f64],
        v: &[f64],
        h_prev: &[f64],
        c_prev: &[f64],
    ) {
        let hid = self.hidden();
        let n = h.len() / hid;
        assert_eq!(v.len(), self.inputs() * n, "input shape");
        assert_eq!(gates.len(), 4 * hid * n, "gates shape");
        let (h_prev, c_prev) = (&h_prev[..hid * n], &c_prev[..hid * n]);
        if n == 1 {
            // One sample (prediction): column-major axpys beat a general product call.
            gates.fill(0.0);
            matvec_add(gates, &self.w_ih, v);
            matvec_add(gates, &self.w_hh, h_prev);
        } else {
            let g_mat = faer::MatMut::from_column_major_slice_mut(gates, 4 * hid, n);
            gemm(
                g_mat,
                Accum::Replace,
                self.w_ih.mat(),
                view(v, self.inputs()),
            );
            let g_mat = faer::MatMut::from_column_major_slice_mut(gates, 4 * hid, n);
            gemm(g_mat, Accum::Add, self.w_hh.mat(), view(h_prev, hid));
        }
        let bias = self.b.data();
        for j in 0..n {
            let g = &mut gates[j * 4 * hid..(j + 1) * 4 * hid];
            for (a, b) in g.iter_mut().zip(bias) {
                *a += b;
            }
            sigmoid_slice(&mut g[..2 * hid]);
            tanh_slice(&mut g[2 * hid..3 * hid]);
            sigmoid_slice(&mut g[3 * hid..]);
            let r = j * hid..(j + 1) * hid;
            let (c, tc, h, cp) = (
                &mut c[r.clone()],
                &mut tanh_c[r.clone()],
                &mut h[r.clone()],
                &c_prev[r],
            );
            for u in 0..hid {
                c[u] = g[hid + u] * cp[u] + g[u] * g[2 * hid + u];
                tc[u] = tanh(c[u]);
                h[u] = g[3 * hid + u] * tc[u];
            }
        }
    }

    /// Elementwise part of the backward step.
    ///
    /// From `dh` and `dc` (d loss / d of this step's `h` and `c`, everything that flows into
    /// them), writes d loss / d `a` (pre-activation gates) into `da` (`4·hidden × n`) and
    /// d loss / d `c_prev` into `dc_prev`. The matrix part (weight gradients, d loss / d `v`,
    /// d loss / d `h_prev`) follows from `da`; see [`Lstm::backward_step`].
    pub fn backward_gates(
        &self,
        da: &mut [f64],
        dc_prev: &mut [f64],
        step: &LstmStepCache,
        c_prev: &[f64],
        dh: &[f64],
        dc: &[f64],
    ) {
        self.backward_raw(
            da,
            dc_prev,
            step.gates.data(),
            step.tanh_c.data(),
            c_prev,
            dh,
            dc,
        );
    }

    /// [`Lstm::backward_gates`] on plain buffers (activated `gates` and `tanh_c` as written
    /// by [`Lstm::forward_raw`]).
    #[allow(clippy::too_many_arguments)]
    pub fn backward_raw(
        &self,
        da: &mut [f64],
        dc_prev: &mut [f64],
        gates: &[f64],
        tanh_c: &[f64],
        c_prev: &[f64],
        dh: &[f64],
        dc: &[f64],
    ) {
        let hid = self.hidden();
        let n = dh.len() / hid;
        assert_eq!(da.len(), 4 * hid * n, "da shape");
        for j in 0..n {
            let g = &gates[j * 4 * hid..(j + 1) * 4 * hid];
            let r = j * hid..(j + 1) * hid;
            let (tc, dh, dc, cp) = (
                &tanh_c[r.clone()],
                &dh[r.clone()],
                &dc[r.clone()],
                &c_prev[r.clone()],
            );
            let dcp = &mut dc_prev[r];
            let da = &mut da[j * 4 * hid..(j + 1) * 4 * hid];
            for u in 0..hid {
                let (i, f, gg, o) = (g[u], g[hid + u], g[2 * hid + u], g[3 * hid + u]);
                let d_o = dh[u] * tc[u];
                let dct = dc[u] + dh[u] * o * (1.0 - tc[u] * tc[u]);
                da[u] = dct * gg * i * (1.0 - i);
                da[hid + u] = dct * cp[u] * f * (1.0 - f);
                da[2 * hid + u] = dct * i * (1.0 - gg * gg);
                da[3 * hid + u] = d_o * o * (1.0 - o);
                dcp[u] = dct * f;
            }
        }
    }

    /// Full backward of one step: adds parameter gradients to `grad` (a gradient buffer
    /// shaped like this cell), writes d loss / d `v`
    /// into `dv`, d loss / d `h_prev` into `dh_prev` and d loss / d `c_prev` into `dc_prev`.
    ///
    /// Sequence training uses [`Lstm::backward_gates`] per step and forms the weight
    /// gradients of a whole window in one product instead; this is the per-step reference.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_step(
        &self,
        grad: &mut Lstm,
        dv: &mut [f64],
        dh_prev: &mut [f64],
        dc_prev: &mut [f64],
        step: &LstmStepCache,
        v: &[f64],
        h_prev: &[f64],
        c_prev: &[f64],
        dh: &[f64],
        dc: &[f64],
    ) {
        let hid = self.hidden();
        let n = step.h.cols();
        let mut da = vec![0.0; 4 * hid * n];
        self.backward_gates(&mut da, dc_prev, step, c_prev, dh, dc);
        let da_m = view(&da, 4 * hid);
        gemm(
            grad.w_ih.mat_mut(),
            Accum::Add,
            da_m,
            view(v, self.inputs()).transpose(),
        );
        gemm(
            grad.w_hh.mat_mut(),
            Accum::Add,
            da_m,
            view(h_prev, hid).transpose(),
        );
        add_row_sums(grad.b.data_mut(), &da);
        gemm(
            faer::MatMut::from_column_major_slice_mut(dv, self.inputs(), n),
            Accum::Replace,
            self.w_ih.mat().transpose(),
            da_m,
        );
        gemm(
            faer::MatMut::from_column_major_slice_mut(dh_prev, hid, n),
            Accum::Replace,
            self.w_hh.mat().transpose(),
            da_m,
        );
    }
}

/// `y += W · x` for one column-major `W` (`y.len() × x.len()`), as axpys over its columns.
///
/// # Panics
/// If the shapes disagree.
pub fn matvec_add(y: &mut [f64], w: &Tensor, x: &[f64]) {
    assert_eq!(y.len(), w.rows(), "output length");
    assert_eq!(x.len(), w.cols(), "input length");
    for (col, &xj) in w.data().chunks_exact(w.rows()).zip(x) {
        for (yi, wij) in y.iter_mut().zip(col) {
            *yi += wij * xj;
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops mirror the finite-difference formulas
mod tests {
    use super::*;
    use crate::model::gradient_check::{central_diff, rand_vec, rel_err};
    use crate::model::params::Params;
    use rand::SeedableRng;

    #[test]
    fn single_sample_step_matches_batched_step() {
        // The n = 1 path (axpys) against the n = 2 path (faer product) on the same sample.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let cell = Lstm::new(3, 5, &mut rng);
        let v = rand_vec(&mut rng, 3, 1.0);
        let (h, c) = (rand_vec(&mut rng, 5, 0.5), rand_vec(&mut rng, 5, 0.5));
        let mut one = LstmStepCache::new(5, 1);
        cell.forward_step(&mut one, &v, &h, &c);
        let twice = |x: &[f64]| [x, x].concat();
        let mut two = LstmStepCache::new(5, 2);
        cell.forward_step(&mut two, &twice(&v), &twice(&h), &twice(&c));
        for (a, b) in one.h.data().iter().zip(two.h.col(1)) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn lstm_step_backward_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (inp, hid, n) = (3, 4, 2);
        let mut cell = Lstm::new(inp, hid, &mut rng);
        // Non-trivial bias so every gate is away from its symmetric point.
        cell.b = Tensor::from_fn(4 * hid, 1, |_, _| rng.random_range(-0.5..0.5));
        let v = rand_vec(&mut rng, inp * n, 1.0);
        let h0 = rand_vec(&mut rng, hid * n, 0.8);
        let c0 = rand_vec(&mut rng, hid * n, 1.5);
        let rh = rand_vec(&mut rng, hid * n, 1.0);
        let rc = rand_vec(&mut rng, hid * n, 1.0);
        // Loss Σ rh ⊙ h + Σ rc ⊙ c: d loss / d h = rh, d loss / d c = rc.
        let loss = |cell: &Lstm, v: &[f64], h0: &[f64], c0: &[f64]| {
            let mut s = LstmStepCache::new(hid, n);
            cell.forward_step(&mut s, v, h0, c0);
            let a: f64 = s.h.data().iter().zip(&rh).map(|(a, b)| a * b).sum();
            let b: f64 = s.c.data().iter().zip(&rc).map(|(a, b)| a * b).sum();
            a + b
        };
        let mut step = LstmStepCache::new(hid, n);
        cell.forward_step(&mut step, &v, &h0, &c0);
        let mut grad = cell.zeros_like();
        let (mut dv, mut dh0, mut dc0) =
            (vec![0.0; v.len()], vec![0.0; h0.len()], vec![0.0; c0.len()]);
        cell.backward_step(
            &mut grad, &mut dv, &mut dh0, &mut dc0, &step, &v, &h0, &c0, &rh, &rc,
        );
        type Pick = fn(&mut Lstm) -> &mut Tensor;
        let picks: [(Pick, &Tensor, &str); 3] = [
            (|c| &mut c.w_ih, &grad.w_ih, "w_ih"),
            (|c| &mut c.w_hh, &grad.w_hh, "w_hh"),
            (|c| &mut c.b, &grad.b, "b"),
        ];
        for (pick, g, name) in picks {
            let mut p = pick(&mut cell.clone()).data().to_vec();
            for k in 0..p.len() {
                let fd = central_diff(&mut p, k, |p| {
                    let mut c = cell.clone();
                    pick(&mut c).data_mut().copy_from_slice(p);
                    loss(&c, &v, &h0, &c0)
                });
                assert!(
                    rel_err(fd, g.data()[k]) <= 1e-6,
                    "{name}[{k}]: {fd} vs {}",
                    g.data()[k]
                );
            }
        }
        let (mut v2, mut h2, mut c2) = (v.clone(), h0.clone(), c0.clone());
        for k in 0..v.len() {
            let fd = central_diff(&mut v2, k, |x| loss(&cell, x, &h0, &c0));
            assert!(rel_err(fd, dv[k]) <= 1e-6, "v[{k}]");
        }
        for k in 0..h0.len() {
            let fd = central_diff(&mut h2, k, |x| loss(&cell, &v, x, &c0));
            assert!(rel_err(fd, dh0[k]) <= 1e-6, "h0[{k}]");
            let fd = central_diff(&mut c2, k, |x| loss(&cell, &v, &h0, x));
            assert!(rel_err(fd, dc0[k]) <= 1e-6, "c0[{k}]");
        }
    }
}

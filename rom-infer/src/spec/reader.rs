//! The host-side reader: [`decode`] reads any valid model file, whatever its dimensions, into an
//! owned [`ModelSpec`].

use std::string::String;

use super::ModelSpec;
use crate::error::Error;
use crate::format::Precision;
use crate::load::{parse, Parsed};

/// Reads any valid format-v1 file, whatever its dimensions, into an owned spec; int8 weights come
/// back dequantised as `scale[r] · q[r][k]` (so `decode(encode(s, Int8)) == s.quantised()`).
/// For host tools and for comparing an int8 model against a host reference.
pub fn decode(bytes: &[u8]) -> Result<(ModelSpec, Precision), Error> {
    if (bytes.as_ptr() as usize) % 4 != 0 {
        // Host convenience: copy a misaligned buffer into an aligned one.
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        let aligned: &mut [u8] = bytemuck::cast_slice_mut(&mut words);
        let aligned = aligned
            .get_mut(..bytes.len())
            .ok_or(Error::Misaligned { field: "file" })?;
        aligned.copy_from_slice(bytes);
        return decode(aligned);
    }
    let p: Parsed<'_> = parse(bytes, None)?;
    let [_, (_, l), (_, h), (_, d), _] = p.dims.usizes();
    let f = p.dims.forcing as usize;
    let v = |x: &[f32]| x.to_vec();
    let spec = ModelSpec {
        dims: p.dims,
        dt_s: p.dt_s,
        dof_names: p.dof_names.split('\n').map(String::from).collect(),
        forcing_offset: v(p.forcing_offset),
        forcing_scale: v(p.forcing_scale),
        latent_offset: v(p.latent_offset),
        latent_scale: v(p.latent_scale),
        output_offset: v(p.output_offset),
        output_scale: v(p.output_scale),
        z_init: v(p.z_init),
        w_ih: p.w_ih.dequantised(f + l),
        w_hh: p.w_hh.dequantised(h),
        b: v(p.b),
        w_head: p.w_head.dequantised(h),
        b_head: v(p.b_head),
        w_dec1: p.w_dec1.dequantised(l),
        b_dec1: v(p.b_dec1),
        w_dec2: p.w_dec2.dequantised(d),
        b_dec2: v(p.b_dec2),
    };
    Ok((spec, p.precision))
}

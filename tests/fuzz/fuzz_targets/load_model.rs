//! Fuzz target: rom-infer's model-file loader on arbitrary bytes.
//!
//! Properties (a violation aborts the fuzzer with the input saved under `artifacts/`):
//! - `Model::from_bytes` never panics, for the study sizes (without play operators and with 8
//!   per channel, the firmware check's play models, mixed or not, in every precision) and a
//!   small architecture;
//! - it accepts exactly what the host reader `decode` accepts with those dimensions and play
//!   count;
//! - an accepted model steps without panicking and keeps its latent in [−1, 1] (or NaN).
//!
//! An input of even length whose last four bytes are not its CRC-32 gets a correct CRC-32
//! appended, so half of the executions get past the checksum into the postcard decoder and the
//! content checks (a fuzzer would otherwise almost never find a valid CRC); a valid model file
//! in the corpus stays valid.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rom_infer::{crc32, decode, Dims, Model};

/// A copy at a 4-byte-aligned address (what `rom_infer::Aligned` gives firmware).
fn aligned(bytes: &[u8]) -> (Vec<u8>, usize) {
    let mut buf = vec![0u8; bytes.len() + 3];
    let start = buf.as_ptr().align_offset(4);
    buf[start..start + bytes.len()].copy_from_slice(bytes);
    (buf, start)
}

fn check<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
    const P: usize,
>(
    bytes: &[u8],
    host_dims: Option<(Dims, usize)>,
) {
    let want = (
        Dims {
            forcing: F as u32,
            latent: L as u32,
            hidden: H as u32,
            dec_hidden: D as u32,
            output: O as u32,
        },
        P,
    );
    match Model::<F, L, H, D, O, P>::from_bytes(bytes) {
        Ok(model) => {
            assert_eq!(
                host_dims,
                Some(want),
                "from_bytes accepted what decode rejects"
            );
            let mut state = model.new_state();
            let mut u = [0.0f32; F];
            for k in 0..4 {
                for (c, v) in u.iter_mut().enumerate() {
                    *v = 1.0e6 * (k * F + c) as f32;
                }
                model.step(&mut state, &u);
                assert!(state
                    .latent()
                    .iter()
                    .all(|z| z.is_nan() || (-1.0..=1.0).contains(z)));
            }
        }
        Err(_) => assert_ne!(
            host_dims,
            Some(want),
            "decode accepted what from_bytes rejects"
        ),
    }
}

fuzz_target!(|data: &[u8]| {
    let mut input = data.to_vec();
    let has_crc = data.len() >= 4 && {
        let (body, crc) = data.split_at(data.len() - 4);
        crc32(body).to_le_bytes() == crc
    };
    if !has_crc && data.len() % 2 == 0 {
        let crc = crc32(&input);
        input.extend_from_slice(&crc.to_le_bytes());
    }
    let (buf, start) = aligned(&input);
    let bytes = &buf[start..start + input.len()];
    let host_dims = decode(bytes)
        .ok()
        .map(|(spec, _)| (spec.dims, spec.play_count()));
    check::<4, 4, 45, 62, 62, 0>(bytes, host_dims);
    check::<4, 4, 45, 62, 62, 8>(bytes, host_dims);
    check::<4, 2, 3, 5, 6, 0>(bytes, host_dims);
});

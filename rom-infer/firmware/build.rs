//! Puts the memory map of the target's QEMU board on the linker search path as `memory.x`
//! (Cortex-M4F: mps2-an386, `memory-m4.x`; Cortex-M0: microbit, `memory-m0.x`; neither is
//! named `memory.x`, which the linker would find in the package directory first) and rebuilds
//! when the embedded model changes.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let target = env::var("TARGET").unwrap_or_default();
    let map = if target.starts_with("thumbv6m") {
        "memory-m0.x"
    } else {
        "memory-m4.x"
    };
    fs::copy(map, out.join("memory.x")).expect("memory maps are next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-m4.x");
    println!("cargo:rerun-if-changed=memory-m0.x");
    println!("cargo:rerun-if-changed=models");
    for name in [
        "study_f32.postcard",
        "study_int8.postcard",
        "study_fixed16.postcard",
        "study_fixed8.postcard",
        "forcing.bin",
    ] {
        println!("cargo:rerun-if-changed=models/{name}");
    }
}

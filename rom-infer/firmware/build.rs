//! Puts memory.x on the linker search path and rebuilds when the embedded model changes.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=models");
    println!("cargo:rerun-if-changed=models/study_f32.postcard");
    println!("cargo:rerun-if-changed=models/study_int8.postcard");
    println!("cargo:rerun-if-changed=models/forcing.bin");
}

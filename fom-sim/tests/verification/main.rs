//! fom-sim's verification suite: closed forms, beam theory, convergence and bad input.
//! One integration binary; each file is one kind of check.

mod bad_input;
mod cli;
mod common;
mod dynamics;
mod failure;
mod hardening;
mod hetenyi;
mod modal;
mod openfast_files;
mod statics;

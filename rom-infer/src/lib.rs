//! rom-infer: `no_std` LSTM + decoder inference (work in progress, see issue 4).
#![cfg_attr(not(any(test, feature = "std")), no_std)]

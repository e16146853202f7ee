//! rom-train: autoencoder + LSTM reduced-order model trainer (work in progress, see issue 5).

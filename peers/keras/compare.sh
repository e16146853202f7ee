#!/usr/bin/env bash
# Trains the study's ROM twice on one fom-sim dataset (12 presets, prod-13 held out) and
# prints both results: rom-train (`train` + `evaluate`, teacher forcing as in the study) and
# the Keras script. Run from the repository root:
#   peers/keras/compare.sh WORKDIR [VENV]
# WORKDIR receives the dataset, rom-train's run, study.toml and keras.json; VENV (default
# WORKDIR/venv) is created and filled from requirements.txt when missing. Not part of CI.
set -euo pipefail
work=${1:?usage: peers/keras/compare.sh WORKDIR [VENV]}
venv=${2:-$work/venv}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q -r "$here/requirements.txt"
fi
cargo build --release -q -p fom-sim -p rom-train
./target/release/fom-sim dataset --out "$work/dataset" --quiet
# The study's setup as rom-train names it (rom-train/configs/study.toml): pure teacher forcing,
# three streams per case, no latent skip, the encoder's latents as targets, the autoencoder's
# early stopping with patience 8; every other hyperparameter at rom-train's default
# (`rom-train config` prints them). Copied so that WORKDIR records what ran.
cp rom-train/configs/study.toml "$work/study.toml"
rm -rf "$work/rom-train"
/usr/bin/time -f "rom-train train: %e s wall, %U s user" \
  ./target/release/rom-train --quiet train --data "$work/dataset" --out "$work/rom-train" --config "$work/study.toml"
./target/release/rom-train --quiet evaluate --model "$work/rom-train/model-host.json" --data "$work/dataset" \
  --config "$work/study.toml" --json "$work/rom-train-eval.json"
/usr/bin/time -f "keras_rom.py: %e s wall, %U s user" \
  "$venv/bin/python" "$here/keras_rom.py" --data "$work/dataset" --json "$work/keras.json"

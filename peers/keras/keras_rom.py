#!/usr/bin/env python3
"""The study's ROM in Keras, trained on a fom-sim dataset directory, for comparison with
rom-train on the same data.

Method (Simpson et al.; rom-train's `teacher-forcing` configuration, docs/rom-math.md):
- autoencoder 62 -> 62 tanh -> 4 tanh -> 62 tanh -> 62 linear on per-DOF standardised
  displacements (mean/std over the training cases), every 2nd snapshot, 10 % random
  validation split, Adam (Keras defaults) with a per-epoch half-cosine step size from 3e-3 to
  0.03x, batch 64, at most 60 epochs, early stopping (patience 8, best weights restored);
- LSTM of 45 cells + 4-unit linear head; input at step k: [scaled forcing at k, normalised
  latent at k-1] (forcing: mean/std per channel over the training cases; latent: mean/std
  of the encoded training latents; k = 0 feeds the encoded rest state). Teacher forcing:
  the fed latent is the encoded true one. Truncated BPTT over windows of 100 steps on 3
  streams per training case (batch 33), state carried from window to window (stateful LSTM),
  the last 10 % of every case kept for validation; Adam with a per-epoch half-cosine step
  size from 4e-3 to 0.03x, global gradient-norm clip 1; at most 30 epochs; validation after
  every epoch by a free run of every training case from rest, MSE of the normalised latent
  on its last 10 %, early stopping with patience 6, best weights restored;
- free run: the model's own prediction is fed back, clamped to the bottleneck's [-1, 1].

Score: NMSE_j = 100 * sum_t (x_j - xhat_j)^2 / (N * var_j) over t >= 100 s of the held-out
case (population variance over the same window, DOFs of zero variance left out), mean over
the 62 DOFs: rom-train's `eval::nmse`.

Usage: keras_rom.py --data DIR [--json out.json] [--seed 1]
"""

import argparse
import csv
import json
import math
import os
import sys
import time

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import numpy as np  # noqa: E402


def read_csv(path):
    """A fom-sim CSV (header row, then numbers) as (header, float64 array)."""
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header = [h.strip() for h in rows[0]]
    try:
        data = np.array(rows[1:], dtype=np.float64)
    except ValueError as e:
        sys.exit(f"error: {path}: not a numeric table: {e}")
    return header, data


def read_case(root, entry):
    """Forcing (steps x 4: fx, fy, mx, my) and displacements (steps x 62: x1..x31, y1..y31)."""
    lh, loads = read_csv(os.path.join(root, entry["loads"]["path"]))
    rh, resp = read_csv(os.path.join(root, entry["response"]["path"]))
    try:
        forcing = loads[:, [lh.index(c) for c in ("fx", "fy", "mx", "my")]]
    except ValueError:
        sys.exit(f"error: {entry['loads']['path']}: header {lh} lacks fx, fy, mx, my")
    nodes = sum(1 for h in rh if h.startswith("x") and h[1:].isdigit())
    cols = [f"x{i}" for i in range(1, nodes + 1)] + [f"y{i}" for i in range(1, nodes + 1)]
    try:
        disp = resp[:, [rh.index(c) for c in cols]]
    except ValueError:
        sys.exit(f"error: {entry['response']['path']}: missing displacement columns")
    if forcing.shape[0] != disp.shape[0]:
        sys.exit(f"error: case {entry['name']}: {forcing.shape[0]} load rows, {disp.shape[0]} response rows")
    return forcing, disp


def fit_scaling(arrays):
    """Per-column mean and population std over all rows; constant columns get scale 1."""
    x = np.concatenate(arrays, axis=0)
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std = np.where(std > 1e-12 * (1.0 + np.abs(mean)), std, 1.0)
    return mean, std


def cosine_lr(lr, final, epoch, epochs):
    p = 0.0 if epochs <= 1 else epoch / (epochs - 1)
    return lr * (final + (1.0 - final) * 0.5 * (1.0 + math.cos(math.pi * p)))


def nmse(truth, pred, start):
    """rom-train's eval::nmse over rows start.. (steps x dofs): mean percent over DOFs."""
    t, p = truth[start:], pred[start:]
    var = t.var(axis=0)
    se = ((t - p) ** 2).sum(axis=0)
    ok = var > 0.0
    return float(np.mean(100.0 * se[ok] / (t.shape[0] * var[ok])))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="fom-sim dataset directory (manifest.json)")
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=0, help="TensorFlow threads (0 = default)")
    args = ap.parse_args()

    import tensorflow as tf
    import keras

    if args.threads:
        tf.config.threading.set_intra_op_parallelism_threads(args.threads)
        tf.config.threading.set_inter_op_parallelism_threads(args.threads)
    keras.utils.set_random_seed(args.seed)

    manifest_path = os.path.join(args.data, "manifest.json")
    try:
        with open(manifest_path) as f:
            manifest = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"error: {manifest_path}: {e}")
    if manifest.get("format") != "ssi-rom-dataset":
        sys.exit(f"error: {manifest_path}: not a fom-sim dataset manifest")
    cases = manifest["cases"]
    train_e = [c for c in cases if not c["held_out"]]
    test_e = [c for c in cases if c["held_out"]]
    if not train_e or len(test_e) != 1:
        sys.exit("error: expected training cases and exactly one held-out case")
    dt = train_e[0]["loads"]["dt"]

    t_read = time.perf_counter()
    train = [read_case(args.data, c) for c in train_e]
    test = read_case(args.data, test_e[0])
    t_read = time.perf_counter() - t_read
    print(f"read {len(train)} training cases + {test_e[0]['name']} in {t_read:.1f} s", file=sys.stderr)

    # ---- Autoencoder ----
    out_mean, out_std = fit_scaling([d for _, d in train])
    dofs = out_mean.size
    snaps = np.concatenate([((d - out_mean) / out_std)[::2] for _, d in train], axis=0)
    rng = np.random.default_rng(args.seed)
    idx = rng.permutation(snaps.shape[0])
    n_val = int(round(0.1 * snaps.shape[0]))
    x_val, x_tr = snaps[idx[:n_val]], snaps[idx[n_val:]]

    enc1 = keras.layers.Dense(62, activation="tanh")
    enc2 = keras.layers.Dense(4, activation="tanh")
    dec1 = keras.layers.Dense(62, activation="tanh")
    dec2 = keras.layers.Dense(dofs)
    inp = keras.Input(shape=(dofs,))
    z = enc2(enc1(inp))
    ae = keras.Model(inp, dec2(dec1(z)))
    encoder = keras.Model(inp, z)
    ae_epochs = 60
    ae.compile(optimizer=keras.optimizers.Adam(learning_rate=3e-3), loss="mse")
    t0 = time.perf_counter()
    ae_hist = ae.fit(
        x_tr,
        x_tr,
        batch_size=64,
        epochs=ae_epochs,
        validation_data=(x_val, x_val),
        shuffle=True,
        verbose=0,
        callbacks=[
            keras.callbacks.LearningRateScheduler(lambda e, lr: cosine_lr(3e-3, 0.03, e, ae_epochs)),
            keras.callbacks.EarlyStopping(monitor="val_loss", patience=8, restore_best_weights=True),
        ],
    )
    t_ae = time.perf_counter() - t0
    ae_ran = len(ae_hist.history["loss"])
    print(f"autoencoder: {ae_ran} epochs in {t_ae:.1f} s, best val {min(ae_hist.history['val_loss']):.3e}", file=sys.stderr)

    def encode(disp):
        return encoder.predict((disp - out_mean) / out_std, batch_size=4096, verbose=0)

    def decode(zraw):
        d1 = np.tanh(zraw @ dec1.kernel.numpy() + dec1.bias.numpy())
        return (d1 @ dec2.kernel.numpy() + dec2.bias.numpy()) * out_std + out_mean

    # ---- LSTM data ----
    z_train = [encode(d) for _, d in train]
    lat_mean, lat_std = fit_scaling(z_train)
    z_rest = encoder.predict(((np.zeros(dofs) - out_mean) / out_std)[None, :], verbose=0)[0]
    z0 = (z_rest - lat_mean) / lat_std
    f_mean, f_std = fit_scaling([f for f, _ in train])
    f_train = [(f - f_mean) / f_std for f, _ in train]
    zn_train = [(z - lat_mean) / lat_std for z in z_train]

    window, per_case, hidden, nl, nf = 100, 3, 45, 4, 4
    train_len = [int(math.floor(z.shape[0] * 0.9)) for z in zn_train]
    stream_len = min(train_len) // per_case
    windows = stream_len // window
    xs, ys = [], []
    for fc, zc in zip(f_train, zn_train):
        prev = np.vstack([z0[None, :], zc[:-1]])  # teacher: true latent of k-1, z0 at k = 0
        inp_c = np.hstack([fc, prev])
        for s in range(per_case):
            a = s * stream_len
            xs.append(inp_c[a : a + windows * window])
            ys.append(zc[a : a + windows * window])
    X = np.stack(xs).astype(np.float32)
    Y = np.stack(ys).astype(np.float32)
    batch = X.shape[0]

    lstm = keras.layers.LSTM(hidden, return_sequences=True, stateful=True)
    head = keras.layers.Dense(nl)
    seq_in = keras.Input(batch_shape=(batch, window, nf + nl))
    model = keras.Model(seq_in, head(lstm(seq_in)))
    lstm_epochs, lr0 = 30, 4e-3
    opt = keras.optimizers.Adam(learning_rate=lr0, global_clipnorm=1.0)
    model.compile(optimizer=opt, loss="mse")

    def lstm_weights():
        k, rk, b = (w.numpy().astype(np.float64) for w in lstm.weights)
        return k, rk, b, head.kernel.numpy().astype(np.float64), head.bias.numpy().astype(np.float64)

    def free_run(forcings, weights):
        """Free run of several equally long scaled forcings (list of steps x 4) from rest:
        raw latents (steps x batch x 4). Keras' LSTM step (gates i, f, c, o; sigmoid, tanh)."""
        k, rk, b, hw, hb = weights
        f = np.stack(forcings, axis=1)
        steps, nb = f.shape[0], f.shape[1]
        h = np.zeros((nb, hidden))
        c = np.zeros((nb, hidden))
        zp = np.tile(z0, (nb, 1))
        out = np.empty((steps, nb, nl))
        sig = lambda x: 1.0 / (1.0 + np.exp(-x))  # noqa: E731
        for t in range(steps):
            a = np.hstack([f[t], zp]) @ k + h @ rk + b
            i, fg, g, o = (a[:, j * hidden : (j + 1) * hidden] for j in range(4))
            c = sig(fg) * c + sig(i) * np.tanh(g)
            h = sig(o) * np.tanh(c)
            zr = np.clip((h @ hw + hb) * lat_std + lat_mean, -1.0, 1.0)
            out[t] = zr
            zp = (zr - lat_mean) / lat_std
        return out

    # The NumPy step must be Keras' step: teacher-forced outputs of both on one window.
    lstm.reset_states()
    keras_out = model.predict_on_batch(X[:, :window])
    w = lstm_weights()
    kk, rk, bb, hw, hb = w
    h = np.zeros((batch, hidden))
    c = np.zeros((batch, hidden))
    sig = lambda x: 1.0 / (1.0 + np.exp(-x))  # noqa: E731
    ours = np.empty((batch, window, nl))
    for t in range(window):
        a = X[:, t].astype(np.float64) @ kk + h @ rk + bb
        i, fg, g, o = (a[:, j * hidden : (j + 1) * hidden] for j in range(4))
        c = sig(fg) * c + sig(i) * np.tanh(g)
        h = sig(o) * np.tanh(c)
        ours[:, t] = h @ hw + hb
    err = float(np.max(np.abs(ours - keras_out)))
    if err > 1e-4:  # float32 Keras against float64 NumPy over 100 steps
        sys.exit(f"error: NumPy LSTM step differs from Keras by {err}")

    # Validation cases of equal length run as one batch.
    val_from = train_len
    lens = {f.shape[0] for f in f_train}
    if len(lens) != 1:
        sys.exit("error: training cases of different lengths are not supported")

    def val_mse(weights):
        zr = free_run(f_train, weights)
        s, n = 0.0, 0
        for ci, zc in enumerate(zn_train):
            zn = (zr[val_from[ci] :, ci] - lat_mean) / lat_std
            s += float(((zn - zc[val_from[ci] :]) ** 2).sum())
            n += zn.size
        return s / n

    best, best_w, best_epoch, stale, history = math.inf, None, -1, 0, []
    t0 = time.perf_counter()
    for e in range(lstm_epochs):
        opt.learning_rate.assign(cosine_lr(lr0, 0.03, e, lstm_epochs))
        lstm.reset_states()
        losses = [
            float(model.train_on_batch(X[:, wi * window : (wi + 1) * window], Y[:, wi * window : (wi + 1) * window]))
            for wi in range(windows)
        ]
        wts = lstm_weights()
        v = val_mse(wts)
        history.append({"epoch": e + 1, "train": float(np.mean(losses)), "val": v})
        print(f"lstm epoch {e + 1}: train {np.mean(losses):.3e} free-run val {v:.3e}", file=sys.stderr)
        if math.isfinite(v) and v < best:
            best, best_w, best_epoch, stale = v, wts, e + 1, 0
        else:
            stale += 1
            if stale >= 6:
                break
    t_lstm = time.perf_counter() - t0
    lstm_ran = len(history)

    # ---- Held-out case: free run and NMSE ----
    f_test, d_test = test
    zr = free_run([(f_test - f_mean) / f_std], best_w)[:, 0]
    pred = decode(zr)
    start = int(math.ceil(100.0 / dt - 1e-9))
    rom_nmse = nmse(d_test, pred, start)
    ae_nmse = nmse(d_test, decode(encode(d_test)), start)
    result = {
        "held_out": test_e[0]["name"],
        "nmse_steady_percent": rom_nmse,
        "nmse_steady_autoencoder_percent": ae_nmse,
        "autoencoder_seconds": t_ae,
        "autoencoder_epochs_run": ae_ran,
        "autoencoder_batch": 64,
        "lstm_seconds": t_lstm,
        "lstm_epochs_run": lstm_ran,
        "lstm_best_epoch": best_epoch,
        "lstm_batch": batch,
        "lstm_window": window,
        "lstm_history": history,
        "tensorflow": tf.__version__,
        "keras": keras.__version__,
    }
    print(
        f"keras: {test_e[0]['name']} steady-state NMSE (t >= 100 s) ROM {rom_nmse:.3f} % "
        f"(autoencoder alone {ae_nmse:.3f} %); training autoencoder {t_ae:.1f} s "
        f"({ae_ran} epochs, batch 64) + LSTM {t_lstm:.1f} s ({lstm_ran} epochs, best {best_epoch}, "
        f"batch {batch} x {window} steps)"
    )
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(result, f, indent=2)
        os.replace(tmp, args.json)


if __name__ == "__main__":
    main()

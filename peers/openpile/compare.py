"""Pile-head displacement of fom-sim against openpile for the same pile, soil and loads.

The default monopile (30 m embedded, D 9.5 m, t 0.08 m, steel E 210 GPa, nu 0.3) under a
horizontal force H and a moment M at the mudline, static, three load levels, for each soil
law both codes implement. Both codes use Euler-Bernoulli elements: their Timoshenko elements
differ in the shear coefficient (openpile's phi = 12 EI kappa / (A G L^2) with kappa = 0.565
for this tube, fom-sim's phi = 12 EI / (kappa G A L^2) with kappa = 0.5), which would mix an
element difference into a soil comparison. Each case runs at two mesh densities, so that a
difference can be traced to the discretisation: fom-sim lumps each spring at a node over its
tributary length; openpile integrates springs over each element.

Run from the repository root, in a venv of its own (not part of the Rust build or CI):

    python3 -m venv /tmp/openpile-venv
    /tmp/openpile-venv/bin/pip install -r peers/openpile/requirements.txt
    cargo build --release -p fom-sim
    /tmp/openpile-venv/bin/python peers/openpile/compare.py > peers/openpile/results.md

It prints a Markdown table (the one in fom-sim/README.md). The PISA rows (all four reaction
components in both codes) have no sampled-curve column; `--only PISA --dense=100` reruns them
with openpile sampling each curve at 100 points (see dense_openpile), the table in the README;
pisa_sand_components.py takes the sand apart component by component.
"""

import argparse
import csv
import io
import contextlib
import os
import pathlib
import subprocess
import sys
import tempfile


def dense_openpile(points):
    """Makes openpile sample every spring curve at `points` points, geometrically spaced
    from 1e-5 x_u to x_u (its own sampling is 15 points, the first at 1e-4, 1e-3, 5e-3, 0.01,
    0.02, 0.05, 0.1 x_u, then 0.2 to 1 x_u), to separate the curve sampling from the soil
    models: openpile's conic formula and its Winkler solver unchanged, only the number and
    placement of the points. numba compiles into a fresh cache directory, so that openpile's
    compiled curve functions pick up the replaced conic rather than a cached build."""
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="openpile-numba-")
    import importlib.util

    import numpy as np
    from numba import njit

    spec = importlib.util.find_spec("openpile.construct")
    source = pathlib.Path(spec.origin).read_text()
    assert "spring_dim = 15" in source, "openpile's construct.py changed: check the patch"
    module = importlib.util.module_from_spec(spec)
    sys.modules["openpile.construct"] = module
    exec(compile(source.replace("spring_dim = 15", f"spring_dim = {points}"), spec.origin,
                 "exec"), module.__dict__)

    @njit
    def conic(x_u, n, k, y_u, output_length):
        # openpile.core.misc.conic's formula on a geometric grid.
        x = np.zeros(output_length)
        for i in range(1, output_length - 1):
            x[i] = x_u * 10.0 ** (-5.0 + 5.0 * (i - 1) / (output_length - 3))
        x[output_length - 1] = 1.1 * x_u
        y = np.zeros(output_length)
        if y_u == 0:
            return x, y
        a = 1 - 2 * n
        for i in range(output_length):
            if x[i] < x_u:
                if y_u / x_u > k:
                    y[i] = x[i] * y_u / x_u
                else:
                    b = 2 * n * x[i] / x_u - (1 - n) * (1 + x[i] * k / y_u)
                    c = x[i] * (k / y_u) * (1 - n) - n * (x[i] ** 2 / x_u ** 2)
                    y[i] = y_u * 2 * c / (-b + max(b ** 2 - 4 * a * c, 0.0) ** 0.5)
            else:
                y[i] = y_u
        return x, y

    from openpile.utils import Hb_curves, Mb_curves, mt_curves, py_curves

    for m in (py_curves, mt_curves, Hb_curves, Mb_curves):
        m.conic = conic


DENSE = next((int(a.split("=")[1]) for a in sys.argv if a.startswith("--dense=")), 0)
if DENSE:
    dense_openpile(DENSE)

from openpile.construct import CircularPileSection, Layer, Model, Pile, SoilProfile
from openpile.soilmodels import API_clay, API_sand, Cowden_clay, Dunkirk_sand
from openpile.utils import py_curves
from openpile.winkler import winkler

LENGTH_M = 30.0
DIAMETER_M = 9.5
WALL_M = 0.08
WATER_KN_M3 = 10.0  # openpile's unit weight of water: effective = total - 10 below the water line

LOADS = [(2e6, 60e6), (5e6, 150e6), (10e6, 300e6)]  # (H in N, M in N·m)

SAND = dict(phi=35.0, gamma=10.0, k_kn_m3=22e3)
CLAY = dict(su_kpa=200.0, gamma=8.0, eps50=0.01, j=0.5)
# PISA: dense sand, G0 linear from 20 MPa at the mudline to 120 MPa at the toe; a stiff clay.
PISA_SAND = dict(dr=0.75, g0_kpa=[20e3, 120e3], gamma=10.0)
PISA_CLAY = dict(su_kpa=200.0, g0_kpa=80e3, gamma=8.0)


def soils():
    """(name, fom-sim py inline table, openpile lateral model, effective unit weight kN/m3,
    openpile's sampled curve at a depth: z -> (y in m, p in kN/m))."""
    out = []
    for kind in ["static", "cyclic"]:
        out.append(
            (
                f"API sand {kind}",
                '{ type = "api-sand", friction_angle = %r, effective_unit_weight = %r, '
                'subgrade_modulus = %r, loading = "%s" }'
                % (SAND["phi"], SAND["gamma"] * 1e3, SAND["k_kn_m3"] * 1e3, kind),
                API_sand(phi=SAND["phi"], kind=kind, initial_subgrade_modulus=SAND["k_kn_m3"]),
                SAND["gamma"],
                lambda z, kind=kind: py_curves.api_sand(
                    sig=SAND["gamma"] * z, X=z, phi=SAND["phi"], D=DIAMETER_M, kind=kind,
                    k=SAND["k_kn_m3"], output_length=15),
            )
        )
    for kind in ["static", "cyclic"]:
        out.append(
            (
                f"API clay {kind}",
                '{ type = "matlock-clay", undrained_shear_strength = %r, '
                'effective_unit_weight = %r, epsilon50 = %r, j = %r, loading = "%s" }'
                % (CLAY["su_kpa"] * 1e3, CLAY["gamma"] * 1e3, CLAY["eps50"], CLAY["j"], kind),
                API_clay(Su=CLAY["su_kpa"], eps50=CLAY["eps50"], J=CLAY["j"], kind=kind),
                CLAY["gamma"],
                lambda z, kind=kind: py_curves.api_clay(
                    sig=CLAY["gamma"] * z, X=z, Su=CLAY["su_kpa"], eps50=CLAY["eps50"],
                    D=DIAMETER_M, J=CLAY["j"], kind=kind, output_length=15),
            )
        )
    out.append(
        (
            "PISA sand",
            '{ type = "pisa-sand", relative_density = %r, g0 = [%r, %r], '
            'effective_unit_weight = %r }'
            % (PISA_SAND["dr"], PISA_SAND["g0_kpa"][0] * 1e3, PISA_SAND["g0_kpa"][1] * 1e3,
               PISA_SAND["gamma"] * 1e3),
            Dunkirk_sand(Dr=PISA_SAND["dr"] * 100, G0=PISA_SAND["g0_kpa"]),
            PISA_SAND["gamma"],
            None,
        )
    )
    out.append(
        (
            "PISA clay",
            '{ type = "pisa-clay", undrained_shear_strength = %r, g0 = %r }'
            % (PISA_CLAY["su_kpa"] * 1e3, PISA_CLAY["g0_kpa"] * 1e3),
            Cowden_clay(Su=PISA_CLAY["su_kpa"], G0=PISA_CLAY["g0_kpa"]),
            PISA_CLAY["gamma"],
            None,
        )
    )
    return out


def sampled_layers(curve, elements):
    """fom-sim layers holding openpile's own sampled p-y curves: one layer around each node,
    a one-depth table with the y and p points openpile uses at that depth (its curves are 15
    points, linear in between), so that fom-sim runs on exactly openpile's springs."""
    step = LENGTH_M / elements
    text = ""
    for i in range(elements + 1):
        z = i * step
        y, p = curve(z)
        ys, ps = [0.0], [0.0]
        for a, b in zip(y[1:], p[1:]):
            if a > ys[-1]:
                ys.append(float(a))
                # A softening branch (cyclic clay above XR beyond 3 y50) is held at its peak: a
                # table must not decrease, and these loads stay below 0.1 m, far short of
                # 3 y50 = 0.71 m where the softening starts.
                ps.append(max(float(b) * 1e3, ps[-1]))
        if len(ys) == 1:  # a zero curve (openpile's mudline sand): any y, p = 0
            ys, ps = [0.0, 1.0], [0.0, 0.0]
        top, bottom = max(0.0, z - step / 2), min(LENGTH_M, z + step / 2)
        text += ("[[soil.layers]]\ntop = %r\nbottom = %r\npy = { type = \"table\", "
                 "depths = [%r], y = %r, p = [%r] }\n" % (top, bottom, z, ys, ps))
    return text


def fom_sim_head(fom_sim, py, elements, h, m, workdir, layers=None):
    """fom-sim's pile-head displacement (m) under H, M; `layers` replaces the one layer of
    law `py` when given."""
    model = workdir / "model.toml"
    soil = layers or "[[soil.layers]]\ntop = 0.0\nbottom = %r\npy = %s\n" % (LENGTH_M, py)
    model.write_text(
        "[pile]\nelements = %d\nbeam = \"euler-bernoulli\"\n\n%s" % (elements, soil)
    )
    out = workdir / "curve.csv"
    subprocess.run(
        [fom_sim, "pushover", "--model", model, "--fx", repr(h), "--my", repr(m),
         "--steps", "40", "--out", out],
        check=True,
    )
    rows = list(csv.DictReader(out.open()))
    return float(rows[-1]["x1"])


def openpile_head(lateral, gamma, elements, h, m, pisa=False):
    """openpile's pile-head displacement (m) under H, M, with the moment pushing the head
    the same way as the force (fom-sim's +fx with +my); `pisa` adds the distributed moment,
    base shear and base moment springs."""
    pile = Pile(
        name="monopile",
        material="Steel",
        sections=[CircularPileSection(top=0, bottom=-LENGTH_M, diameter=DIAMETER_M,
                                      thickness=WALL_M)],
    )
    soil = SoilProfile(
        name="site",
        top_elevation=0,
        water_line=0,
        layers=[Layer(name="soil", top=0, bottom=-LENGTH_M, weight=gamma + WATER_KN_M3,
                      lateral_model=lateral)],
    )
    # openpile prints warnings on its sampled curves while it builds the model (its float32
    # conic can give NaN on the bilinear distributed moment of the clay; see results.md).
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):
        model = Model(
            name="compare",
            pile=pile,
            soil=soil,
            element_type="EulerBernoulli",
            coarseness=LENGTH_M / elements,
            distributed_moment=pisa,
            base_shear=pisa,
            base_moment=pisa,
            distributed_axial=False,
            base_axial=False,
        )
    # Without axial springs the axial unknowns need one support; it carries no lateral load.
    model.set_support(elevation=-LENGTH_M, Tz=True)
    model.set_pointload(elevation=0.0, Py=h / 1e3, Mx=MOMENT_SIGN * m / 1e3)
    with contextlib.redirect_stdout(io.StringIO()):
        result = winkler(model)
    return abs(float(result.deflection["Deflection [m]"].iloc[0]))


def moment_sign():
    """The sign of openpile's Mx that moves the head the same way as a positive Py."""
    global MOMENT_SIGN
    lateral = API_sand(phi=35.0, kind="static")
    MOMENT_SIGN = 1.0
    signs = []
    for py, mx in [(1e3, 0.0), (0.0, 1e4)]:
        pile = Pile(name="p", material="Steel", sections=[CircularPileSection(
            top=0, bottom=-LENGTH_M, diameter=DIAMETER_M, thickness=WALL_M)])
        soil = SoilProfile(name="s", top_elevation=0, water_line=0, layers=[
            Layer(name="l", top=0, bottom=-LENGTH_M, weight=20.0, lateral_model=lateral)])
        mod = Model(name="sign", pile=pile, soil=soil, element_type="EulerBernoulli",
                    coarseness=1.0, distributed_moment=False, base_shear=False,
                    base_moment=False, distributed_axial=False, base_axial=False)
        mod.set_support(elevation=-LENGTH_M, Tz=True)
        mod.set_pointload(elevation=0.0, Py=py, Mx=mx)
        with contextlib.redirect_stdout(io.StringIO()):
            r = winkler(mod)
        signs.append(float(r.deflection["Deflection [m]"].iloc[0]))
    return 1.0 if (signs[0] > 0) == (signs[1] > 0) else -1.0


MOMENT_SIGN = 1.0


def main():
    global MOMENT_SIGN
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fom-sim", default="target/release/fom-sim", help="fom-sim binary")
    ap.add_argument("--coarse", type=int, default=30, help="elements of the coarse mesh")
    ap.add_argument("--fine", type=int, default=240, help="elements of the fine mesh")
    ap.add_argument("--only", default="", help="run only the soils whose name contains this")
    ap.add_argument("--dense", type=int, default=0,
                    help="give as --dense=N: openpile samples its curves at N points (see "
                         "dense_openpile)")
    args = ap.parse_args()
    MOMENT_SIGN = moment_sign()
    print(f"Pile-head displacement (mm), fom-sim against openpile, Euler-Bernoulli elements; "
          f"{args.coarse} and {args.fine} elements.\n")
    print(f"| soil | H / M (MN / MN·m) | fom-sim {args.coarse} | openpile {args.coarse} | "
          f"difference | fom-sim {args.fine} | openpile {args.fine} | difference | "
          f"fom-sim {args.fine} on openpile's sampled curves | difference |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for name, py, lateral, gamma, curve in soils():
            if args.only not in name:
                continue
            for h, m in LOADS:
                row = [name, f"{h / 1e6:g} / {m / 1e6:g}"]
                for n in [args.coarse, args.fine]:
                    f = fom_sim_head(args.fom_sim, py, n, h, m, work)
                    o = openpile_head(lateral, gamma, n, h, m, pisa=curve is None)
                    row += [f"{f * 1e3:.3f}", f"{o * 1e3:.3f}", f"{(f / o - 1) * 100:+.2f} %"]
                if curve is None:
                    # PISA: the moment and base springs have no p-y table form.
                    row += ["–", "–"]
                else:
                    s = fom_sim_head(args.fom_sim, py, args.fine, h, m, work,
                                     layers=sampled_layers(curve, args.fine))
                    row += [f"{s * 1e3:.3f}", f"{(s / o - 1) * 100:+.2f} %"]
                print("| " + " | ".join(row) + " |")
                sys.stdout.flush()


if __name__ == "__main__":
    main()

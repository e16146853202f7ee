"""Where fom-sim's PISA sand differs from openpile's, component by component.

Run like compare.py, after it (same venv, same fom-sim binary), from the repository root:

    /tmp/openpile-venv/bin/python peers/openpile/pisa_sand_components.py 60 --dense=100 4 x

Arguments: elements, --dense=N (openpile's curves at N points, see compare.dense_openpile),
the number of single-component cases to run (0-4) and, when a fifth argument is given, the
check of openpile's distributed moment below the pivot. It prints, at 5 MN / 150 MN·m unless
noted: (1) the p-y component alone at the three loads (fom-sim's `pisa` table with the
Dunkirk sand p-y parameters and zero moment and base reactions against openpile with its
moment and base springs off); (2) each of the distributed moment, base shear and base moment
with the p-y; (3) openpile's distributed moment acts only where its mobilised lateral load p is
positive: kernel.calculate_mt_springs_stiffness interpolates the m-t table on the signed p, so
where the pile moves the other way (below the pivot) the moment is that of p = 0, zero. fom-sim
with the moment switched off below openpile's pivot reproduces openpile's head displacement.
"""
import os, sys, pathlib, tempfile
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import compare as C
from openpile.utils import py_curves
from openpile.soilmodels import Dunkirk_sand, Cowden_clay
C.MOMENT_SIGN = C.moment_sign()
fs = os.environ.get("FOM_SIM", "target/release/fom-sim")
S = C.PISA_SAND
def g0(z): return (S["g0_kpa"][0] + (S["g0_kpa"][1]-S["g0_kpa"][0]) * z / C.LENGTH_M)
sand_curve = lambda z: py_curves.dunkirk_sand(sig=S["gamma"]*z, X=z, Dr=S["dr"]*100, G0=g0(z), D=C.DIAMETER_M, L=C.LENGTH_M, output_length=15)
dr=S["dr"]; D=C.DIAMETER_M; L=C.LENGTH_M
lat = "{ x_u = %r, k = [%r, %r], n = %r, y_u = [%r, %r] }" % (146.1-92.11*dr, 8.731-0.6982*dr, 8.731-0.6982*dr-0.9178*L/D, 0.917+0.06193*dr, 0.3667+25.89*dr, 0.3667+25.89*dr+0.3375-8.9*dr)
zero = "{ x_u = 1.0, k = 1.0, n = 0.0, y_u = 0.0 }"
pyonly = '{ type = "pisa", normalisation = "sand", g0 = [%r, %r], effective_unit_weight = %r, lateral = %s, moment = %s, base_shear = %s, base_moment = %s }' % (S["g0_kpa"][0]*1e3, S["g0_kpa"][1]*1e3, S["gamma"]*1e3, lat, zero, zero, zero)
full = '{ type = "pisa-sand", relative_density = 0.75, g0 = [20000000.0, 120000000.0], effective_unit_weight = 10000.0 }'
w = pathlib.Path(tempfile.mkdtemp())
n = int(sys.argv[1]) if len(sys.argv) > 1 else 30
for h, m in (C.LOADS if len(sys.argv) < 4 else []):
    o_py = C.openpile_head(Dunkirk_sand(Dr=75, G0=S["g0_kpa"]), S["gamma"], n, h, m, pisa=False)
    o_full = C.openpile_head(Dunkirk_sand(Dr=75, G0=S["g0_kpa"]), S["gamma"], n, h, m, pisa=True)
    f_py = C.fom_sim_head(fs, pyonly, n, h, m, w)
    f_full = C.fom_sim_head(fs, full, n, h, m, w)
    f_samp = C.fom_sim_head(fs, None, n, h, m, w, layers=C.sampled_layers(sand_curve, n))
    print(h/1e6, "py-only: openpile %.3f fom %.3f fom-sampled %.3f | full: openpile %.3f fom %.3f" % (o_py*1e3, f_py*1e3, f_samp*1e3, o_full*1e3, f_full*1e3))

def openpile_flags(n, h, m, dm, bs, bm):
    from openpile.construct import CircularPileSection, Layer, Model, Pile, SoilProfile
    from openpile.winkler import winkler
    import io, contextlib
    pile = Pile(name="p", material="Steel", sections=[CircularPileSection(top=0, bottom=-L, diameter=D, thickness=C.WALL_M)])
    soil = SoilProfile(name="s", top_elevation=0, water_line=0, layers=[Layer(name="l", top=0, bottom=-L, weight=S["gamma"] + 10, lateral_model=Dunkirk_sand(Dr=75, G0=S["g0_kpa"]))])
    mod = Model(name="c", pile=pile, soil=soil, element_type="EulerBernoulli", coarseness=L / n, distributed_moment=dm, base_shear=bs, base_moment=bm, distributed_axial=False, base_axial=False)
    mod.set_support(elevation=-L, Tz=True)
    mod.set_pointload(elevation=0.0, Py=h / 1e3, Mx=C.MOMENT_SIGN * m / 1e3)
    with contextlib.redirect_stdout(io.StringIO()):
        r = winkler(mod)
    return abs(float(r.deflection["Deflection [m]"].iloc[0]))

mu0, mu1 = 0.2605, 0.2605 + (-0.1989 + 0.2019 * dr)
mt = "{ x_u = [%r, %r], k = 17.0, n = 0.0, y_u = [%r, %r] }" % (mu0 / 17, mu1 / 17, mu0, mu1)
ld = L / D
hb = "{ x_u = %r, k = %r, n = %r, y_u = %r }" % (0.5150 + 2.883 * dr + (0.1695 - 0.7018 * dr) * ld, 6.505 - 2.985 * dr + (-0.007969 - 0.4299 * dr) * ld, 0.09978 + 0.7974 * dr + (0.004994 - 0.07005 * dr) * ld, 0.09952 + 0.7996 * dr + (0.03988 - 0.1606 * dr) * ld)
mb = "{ x_u = 44.89, k = 0.3515, n = %r, y_u = %r }" % (0.3 + 0.4986 * dr, 0.09981 + 0.3710 * dr + (0.01998 - 0.09041 * dr) * ld)
def custom(a, b, c):
    return '{ type = "pisa", normalisation = "sand", g0 = [%r, %r], effective_unit_weight = %r, lateral = %s, moment = %s, base_shear = %s, base_moment = %s }' % (S["g0_kpa"][0]*1e3, S["g0_kpa"][1]*1e3, S["gamma"]*1e3, lat, a, b, c)
h, m = C.LOADS[1]
CASES = [("mt", (True, False, False), custom(mt, zero, zero)), ("Hb", (False, True, False), custom(zero, hb, zero)), ("Mb", (False, False, True), custom(zero, zero, mb)), ("all-custom", (True, True, True), custom(mt, hb, mb))]
for name, flags, py in CASES[:int(sys.argv[3]) if len(sys.argv) > 3 else 4]:
    o = openpile_flags(n, h, m, *flags)
    f = C.fom_sim_head(fs, py, n, h, m, w)
    print(name, "openpile %.3f fom %.3f diff %+.2f %%" % (o * 1e3, f * 1e3, (f / o - 1) * 100))

if len(sys.argv) > 4:
    from openpile.construct import CircularPileSection, Layer, Model, Pile, SoilProfile
    from openpile.winkler import winkler
    import io, contextlib
    pile = Pile(name="p", material="Steel", sections=[CircularPileSection(top=0, bottom=-L, diameter=D, thickness=C.WALL_M)])
    soil = SoilProfile(name="s", top_elevation=0, water_line=0, layers=[Layer(name="l", top=0, bottom=-L, weight=S["gamma"] + 10, lateral_model=Dunkirk_sand(Dr=75, G0=S["g0_kpa"]))])
    mod = Model(name="c", pile=pile, soil=soil, element_type="EulerBernoulli", coarseness=L / n, distributed_moment=True, base_shear=False, base_moment=False, distributed_axial=False, base_axial=False)
    mod.set_support(elevation=-L, Tz=True)
    mod.set_pointload(elevation=0.0, Py=h / 1e3, Mx=C.MOMENT_SIGN * m / 1e3)
    with contextlib.redirect_stdout(io.StringIO()):
        r = winkler(mod)
    df = r.deflection
    el = df["Elevation [m]"].to_numpy(); de = df["Deflection [m]"].to_numpy()
    print("head deflection", de[0], "toe", de[-1])
    k = next(i for i in range(1, len(de)) if de[i] * de[0] <= 0)
    zp = -el[k]
    print("pivot depth ~", zp)
    # openpile's moment acts only where its p >= 0, i.e. deflection >= 0
    g = lambda z: S["g0_kpa"][0]*1e3 + (S["g0_kpa"][1]-S["g0_kpa"][0])*1e3*z/L
    up = de[0] > 0
    mz = lambda z: 0.2605 + (-0.1989 + 0.2019 * dr) * z / L
    kz = lambda z: 8.731 - 0.6982 * dr - 0.9178 * z / D
    pu = lambda z: 0.3667 + 25.89 * dr + (0.3375 - 8.9 * dr) * z / L
    def lay(t, b, on):
        mtl = "{ x_u = [%r, %r], k = 17.0, n = 0.0, y_u = [%r, %r] }" % (mz(t)/17, mz(b)/17, mz(t), mz(b)) if on else zero
        latl = "{ x_u = %r, k = [%r, %r], n = %r, y_u = [%r, %r] }" % (146.1-92.11*dr, kz(t), kz(b), 0.917+0.06193*dr, pu(t), pu(b))
        return '[[soil.layers]]\ntop = %r\nbottom = %r\npy = { type = "pisa", normalisation = "sand", g0 = [%r, %r], effective_unit_weight = %r, lateral = %s, moment = %s, base_shear = %s, base_moment = %s }\n' % (t, b, g(t), g(b), S["gamma"]*1e3, latl, mtl, zero, zero)
    layers = lay(0.0, zp, up) + lay(zp, L, not up)
    f = C.fom_sim_head(fs, None, n, h, m, w, layers=layers)
    o = abs(de[0])
    print("fom-sim with the moment only where openpile's p > 0: %.3f vs openpile %.3f (%+.2f %%)" % (f*1e3, o*1e3, (f/o-1)*100))

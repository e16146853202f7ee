"""Points of openpile's conic function for fom-sim's unit test of its own conic.

Prints (x̄, ȳ) pairs of openpile's normalised PISA p-y curves: the General Dunkirk Sand
Model at D_R = 0.75, z/D = 1, z/L = 0.3 and the Cowden clay model at z/D = 1, sampled by
openpile.core.misc.conic (float32). Run in the venv of compare.py:

    /tmp/openpile-venv/bin/python peers/openpile/conic_points.py
"""

import math

from openpile.core.misc import conic


def main():
    dr, z_d, z_l = 0.75, 1.0, 0.3
    sand = (146.1 - 92.11 * dr, 0.917 + 0.06193 * dr, 8.731 - 0.6982 * dr - 0.9178 * z_d,
            0.3667 + 25.89 * dr + (0.3375 - 8.9 * dr) * z_l)
    clay = (241.4, 0.9390 - 0.03345 * z_d, 10.6 - 1.650 * z_d,
            10.7 - 7.101 * math.exp(-0.3085 * z_d))
    for name, (x_u, n, k, y_u) in [("SAND", sand), ("CLAY", clay)]:
        x, y = conic(x_u, n, k, y_u, 15)
        pts = [(float(a), float(b)) for a, b in zip(x, y)]
        print(name, [pts[i] for i in (2, 5, 9, 14)])


if __name__ == "__main__":
    main()

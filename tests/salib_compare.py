"""Recomputes wlppm's Sobol' and Morris indices with SALib from the same design points and outputs.

Usage: salib_compare.py DIR. DIR holds (written by tests/sensitivity_salib.rs):
  sobol_y.txt    one output per line, Saltelli layout (A, AB_1..AB_k, B per base row), k in sobol_k.txt
  morris_x.txt   one design point per line (unit coordinates, space separated)
  morris_y.txt   one output per line; morris_p.txt the number of levels
Prints one JSON object: {"S1": [...], "ST": [...], "mu": [...], "mu_star": [...], "sigma": [...]}.
Exit code 3 when SALib is not installed (the Rust test then skips loudly).
"""
import json
import sys

import numpy as np

try:
    from SALib.analyze import morris, sobol
except ImportError:
    print("SALib is not installed", file=sys.stderr)
    sys.exit(3)

d = sys.argv[1]
k = int(open(f"{d}/sobol_k.txt").read())
y = np.loadtxt(f"{d}/sobol_y.txt")
problem = {"num_vars": k, "names": [f"x{i}" for i in range(k)], "bounds": [[0.0, 1.0]] * k}
si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)

x = np.loadtxt(f"{d}/morris_x.txt", ndmin=2)
ym = np.loadtxt(f"{d}/morris_y.txt")
p = int(open(f"{d}/morris_p.txt").read())
km = x.shape[1]
mproblem = {"num_vars": km, "names": [f"x{i}" for i in range(km)], "bounds": [[0.0, 1.0]] * km}
mi = morris.analyze(mproblem, x, ym, num_levels=p, num_resamples=10, seed=1)

print(json.dumps({
    "S1": list(map(float, si["S1"])),
    "ST": list(map(float, si["ST"])),
    "mu": list(map(float, mi["mu"])),
    "mu_star": list(map(float, mi["mu_star"])),
    "sigma": list(map(float, mi["sigma"])),
}))

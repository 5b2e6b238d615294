"""Life-by-life check of the refresh schedule's per-life error bound (docs/model.md §2,
"Error bound, per life"): |ΔN|/N ≤ m·τ/η.

    target/pyenv/bin/python benches/life_bound.py EXACT_DIR APPROX_DIR TAU K2

EXACT_DIR and APPROX_DIR are results directories of one study run at refresh_tolerance 0 and
TAU; K2 is the fatigue law's exponent (4.66 for the default mix). For each critical and failure
life known in both runs it takes the mode that set the exact life (rut or fatigue), the elasticity
η = N·y'/T of that 95th-percentile curve y in the increment of the exact crossing (from EXACT_DIR's
`series` parts), m = max(L2, 1) for rut and K2 for fatigue, and prints, per criterion and mode, how
many lives there are, η's smallest and median values, the largest relative deviation, how many
exceed 1e-3 and the share within the bound; then the eight largest deviations. The thresholds are
the paper's (critical 10 mm / 0.5, failure 20 mm / 1.0), the study files' defaults.
"""
import glob
import sys

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

THRESHOLDS = {"critical": (10.0, 0.5), "failure": (20.0, 1.0)}
KEY = ["case", "l2", "replicate"]


def parts(d, table):
    return pa.concat_tables([pq.read_table(f) for f in sorted(glob.glob(f"{d}/{table}/*.parquet"))]).to_pandas()


def main(exact, approx, tau, k2):
    lives = parts(exact, "realizations").merge(parts(approx, "realizations"), on=KEY, suffixes=("", "_b"))
    lives = lives.set_index(KEY)
    rows = []
    for (case, l2, rep), s in parts(exact, "series").groupby(KEY):
        if (case, l2, rep) not in lives.index:
            continue
        rec = lives.loc[(case, l2, rep)]
        s = s.sort_values("passes")
        n = np.concatenate([[0.0], s.passes.values])
        curves = {"rut": np.concatenate([[0.0], s.rut_p95_mm.values]), "fatigue": np.concatenate([[0.0], s.fatigue_p95.values])}
        for crit, (t_rut, t_fat) in THRESHOLDS.items():
            n0, n1 = rec[f"{crit}_passes"], rec[f"{crit}_passes_b"]
            if np.isnan(n0) or np.isnan(n1):
                continue
            mode = "rut" if rec[f"{crit}_rut_passes"] == n0 else "fatigue"
            y, t = curves[mode], (t_rut if mode == "rut" else t_fat)
            k = min(max(int(np.searchsorted(n, n0)), 1), len(n) - 1)
            eta = n0 * (y[k] - y[k - 1]) / (n[k] - n[k - 1]) / t
            m = max(l2, 1.0) if mode == "rut" else k2
            rows.append(dict(case=case, l2=l2, replicate=rep, criterion=crit, mode=mode, eta=eta,
                             deviation=abs(n1 - n0) / n0, bound=m * tau / eta))
    d = pd.DataFrame(rows)
    d["over_bound"] = d.deviation / d.bound
    print(d.groupby(["criterion", "mode"]).agg(
        lives=("deviation", "size"), eta_min=("eta", "min"), eta_median=("eta", "median"),
        deviation_max=("deviation", "max"), over_1e3=("deviation", lambda x: int((x > 1e-3).sum())),
        within_bound=("over_bound", lambda x: float((x <= 1).mean()))).to_string())
    print(d.sort_values("deviation", ascending=False).head(8).to_string(index=False))


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))

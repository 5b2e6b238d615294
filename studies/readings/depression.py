#!/usr/bin/env python3
"""The simplified case's L2 = 4 local depression (paper, Fig 7: "a depression approximately 4 m
long and 40 mm deep (20 mm below the 'static' rut depth) ... where the asphalt layer is at its
thinnest") from a `wlppm run` of studies/simplified_case.toml or a variant.

For each weak-spots case at the last snapshot: deepest rut, the mean rut, depth below the mean,
length at half depth below the mean, where it is, the thickness level there and the section's
thickness levels and mean. Usage: python3 studies/readings/depression.py results/<name> ...
"""
import glob, sys
import pyarrow.parquet as pq

for d in sys.argv[1:]:
    prof = pq.read_table(sorted(glob.glob(f"{d}/profiles/*.parquet"))).to_pylist()
    for case in ["weak-spots", "weak-spots-no-feedback", "0-no-feedback"]:
        for l2 in [4.0, 1.0]:
            rows = [r for r in prof if r["case"] == case and r["l2"] == l2]
            if not rows:
                continue
            last = max(r["passes"] for r in rows)
            rows = sorted([r for r in rows if r["passes"] == last], key=lambda r: r["x_m"])
            rut = [r["rut_mm"] for r in rows]
            th = [r["thickness_m"] * 1e3 for r in rows]
            mean = sum(rut) / len(rut)
            i = max(range(len(rut)), key=lambda k: rut[k])
            half = mean + 0.5 * (rut[i] - mean)
            a = i
            while a > 0 and rut[a - 1] >= half:
                a -= 1
            b = i
            while b + 1 < len(rut) and rut[b + 1] >= half:
                b += 1
            levels = sorted(set(round(t, 3) for t in th))
            rank = levels.index(round(th[i], 3))
            print(f"{d} {case} L2={l2} at {last/1e6:.2f} M: max {rut[i]:.1f} mm at x = {rows[i]['x_m']:.1f} m, "
                  f"mean {mean:.2f} mm, {rut[i]-mean:.1f} mm below the mean, {(b-a+1)*0.1:.1f} m at half depth; "
                  f"asphalt there {th[i]:.1f} mm (level {rank + 1} of {len(levels)} from the thinnest; levels "
                  f"{levels[0]:.1f}-{levels[-1]:.1f} mm, section mean {sum(th)/len(th):.1f} mm)")

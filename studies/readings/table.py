#!/usr/bin/env python3
"""Reads the results of `wlppm run` for minor-road studies and prints one line per paper target:
mean, median, 5-95 % spread over the replicates (issue 12's comparison table in RESULTS.md).

Usage: python3 studies/readings/table.py results/<name> [results/<name> ...]
       python3 studies/readings/table.py --md LABEL=results/<name> ...   (markdown, runs as columns)
Needs pyarrow. Statistics of PLRF/SE/lives are read from summary.json (the engine's own); the
passes from critical to failure and case 0's 95th-percentile rut at 0.48 M passes are computed
here from realizations.parquet and the histories.
"""
import glob, json, math, sys
import pyarrow.parquet as pq

def pct(v, q):
    v = sorted(v)
    if not v:
        return float('nan')
    h = (len(v) - 1) * q / 100.0
    lo = math.floor(h)
    hi = min(lo + 1, len(v) - 1)
    if h == lo or math.isinf(v[hi]):
        return v[lo] if h == lo else math.inf
    return v[lo] + (h - lo) * (v[hi] - v[lo])

def stats(v):
    v = [x for x in v if x is not None and not math.isnan(x)]
    if not v:
        return None
    return (sum(v) / len(v), pct(v, 50), pct(v, 5), pct(v, 95), len(v))

def fmt(s, scale=1.0, nd=1):
    if s is None:
        return "–"
    m, med, p5, p95, n = s
    f = lambda x: f"{x * scale:.{nd}f}"
    return f"{f(m)} / {f(med)} ({f(p5)} – {f(p95)})" + ("" if n == 100 else f" n={n}")

def table(path, files):
    return pq.read_table(files if files else glob.glob(f"{path}/*.parquet")).to_pylist()

def main(d):
    summ = json.load(open(f"{d}/summary.json"))
    rows = table(d, sorted(glob.glob(f"{d}/realizations/*.parquet")))
    hist = None
    out = {}
    for l2 in sorted({g["l2"] for g in summ["groups"]}, reverse=True):
        g = {x["case"]: x for x in summ["groups"] if x["l2"] == l2}
        r3 = [r for r in rows if r["l2"] == l2 and r["case"] == "3"]
        modes = {}
        for r in r3:
            modes[r["failure_mode"] or "none"] = modes.get(r["failure_mode"] or "none", 0) + 1
        c2f = [r["failure_passes"] - r["critical_passes"] for r in r3 if r["failure_passes"] is not None and r["critical_passes"] is not None]
        def sj(case, key):
            s = g[case][key]
            return None if s["mean"] is None else (s["mean"], s["median"], s["p05"], s["p95"], s["n"])
        print(f"## {d}  L2 = {l2}")
        print(f"case 3 failure mode       : " + ", ".join(f"{k} {v}" for k, v in sorted(modes.items())))
        print(f"case 3 failure passes (M) : {fmt(sj('3', 'failure_passes'), 1e-6, 3)}")
        print(f"case 3 critical passes (M): {fmt(sj('3', 'critical_passes'), 1e-6, 3)}")
        print(f"case 3 critical->failure  : {fmt(stats(c2f), 1e-6, 3)}")
        print(f"case 0 critical (M)       : {fmt(sj('0', 'critical_passes'), 1e-6, 3)}")
        for c in ["1", "2", "3"]:
            print(f"PLRF case {c} (%)          : {fmt(sj(c, 'plrf_percent'))}")
        for c in ["0", "1", "2"]:
            print(f"SE case {c} (%)            : {fmt(sj(c, 'se_percent'))}")
        if l2 == 3.5:
            if hist is None:
                hist = [h for h in table(d, sorted(glob.glob(f"{d}/histories/*.parquet"))) if h["case"] == "0"]
            # case 0 rut p95 at 0.48 M: linear interpolation in its (deterministic) history.
            h0 = sorted([h for h in hist if h["l2"] == l2 and h["replicate"] == 0], key=lambda h: h["passes"])
            for a, b in zip(h0, h0[1:]):
                if a["passes"] <= 0.48e6 <= b["passes"]:
                    w = (0.48e6 - a["passes"]) / (b["passes"] - a["passes"])
                    print(f"case 0 rut95 at 0.48 M    : {a['rut_p95_mm'] + w * (b['rut_p95_mm'] - a['rut_p95_mm']):.2f} mm")
                    break
        else:
            if hist is None:
                hist = [h for h in table(d, sorted(glob.glob(f"{d}/histories/*.parquet"))) if h["case"] == "0"]
            h0 = sorted([h for h in hist if h["l2"] == l2 and h["replicate"] == 0], key=lambda h: h["passes"])
            for a, b in zip(h0, h0[1:]):
                if a["passes"] <= 0.55e6 <= b["passes"]:
                    w = (0.55e6 - a["passes"]) / (b["passes"] - a["passes"])
                    print(f"case 0 fatigue95 at 0.55 M: {a['fatigue_p95'] + w * (b['fatigue_p95'] - a['fatigue_p95']):.3f}")
                    break
    print()

def metrics(d):
    """Every target of the comparison as {(l2, label): text}."""
    summ = json.load(open(f"{d}/summary.json"))
    rows = table(d, sorted(glob.glob(f"{d}/realizations/*.parquet")))
    hist = [h for h in table(d, sorted(glob.glob(f"{d}/histories/*.parquet"))) if h["case"] == "0" and h["replicate"] == 0]
    out = {}
    for l2 in (3.5, 1.0):
        g = {x["case"]: x for x in summ["groups"] if x["l2"] == l2}
        r3 = [r for r in rows if r["l2"] == l2 and r["case"] == "3"]
        modes = {}
        for r in r3:
            k = r["failure_mode"] or "not failed"
            modes[k] = modes.get(k, 0) + 1
        out[(l2, "case 3 failure mode")] = ", ".join(f"{k} {v}" for k, v in sorted(modes.items(), key=lambda kv: -kv[1]))
        def sj(case, key):
            s = g[case][key]
            return None if s["mean"] is None else (s["mean"], s["median"], s["p05"], s["p95"], s["n"])
        # Quantiles over all replicates, a replicate not failed within the horizon counting as
        # beyond it (so a censored tail shows as "> horizon"); the mean is over the failed ones.
        horizon = max(r["passes"] for r in r3)
        fp = sorted(r["failure_passes"] if r["failure_passes"] is not None else math.inf for r in r3)
        q = lambda x: (f"> {horizon * 1e-6:.1f}" if math.isinf(x) else f"{x * 1e-6:.3f}")
        failed = [x for x in fp if not math.isinf(x)]
        out[(l2, "case 3 failure passes (M)")] = (
            f"{sum(failed) / len(failed) * 1e-6:.3f}{'' if len(failed) == len(fp) else ' (failed only)'} / {q(pct(fp, 50))} ({q(pct(fp, 5))} – {q(pct(fp, 95))})"
        )
        c2f = [r["failure_passes"] - r["critical_passes"] for r in r3 if r["failure_passes"] is not None and r["critical_passes"] is not None]
        out[(l2, "case 3 passes critical → failure (M)")] = fmt(stats(c2f), 1e-6, 3)
        if l2 == 3.5:
            out[(l2, "case 0 critical life (M)")] = fmt(sj("0", "critical_passes"), 1e-6, 3).split(" / ")[0]
            for c in "123":
                out[(l2, f"PLRF case {c} (%)")] = fmt(sj(c, "plrf_percent"))
        for c in "012":
            out[(l2, f"SE case {c} (%)")] = fmt(sj(c, "se_percent"))
        h0 = sorted([h for h in hist if h["l2"] == l2], key=lambda h: h["passes"])
        at, key, label = (0.48e6, "rut_p95_mm", "case 0 rut95 at 0.48 M (mm)") if l2 == 3.5 else (0.55e6, "fatigue_p95", "case 0 fatigue95 at 0.55 M")
        for a, b in zip(h0, h0[1:]):
            if a["passes"] <= at <= b["passes"]:
                w = (at - a["passes"]) / (b["passes"] - a["passes"])
                out[(l2, label)] = f"{a[key] + w * (b[key] - a[key]):.{2 if l2 == 3.5 else 3}f}"
    return out

if sys.argv[1] == "--md":
    runs = [a.split("=", 1) for a in sys.argv[2:]]
    ms = [metrics(d.rstrip("/")) for _, d in runs]
    keys = list(ms[0].keys())
    for l2 in (3.5, 1.0):
        print(f"\n| L2 = {l2:g} | " + " | ".join(lab for lab, _ in runs) + " |")
        print("|---|" + "---|" * len(runs))
        for k in keys:
            if k[0] == l2:
                print(f"| {k[1]} | " + " | ".join(m.get(k, "–") for m in ms) + " |")
else:
    for d in sys.argv[1:]:
        main(d.rstrip("/"))

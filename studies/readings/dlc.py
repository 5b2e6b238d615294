#!/usr/bin/env python3
"""DLC and spatial repeatability of a quarter-car fleet on an Eq 3 road (issue 12, readings 4, 5).

Analytic, from the linear 2-DOF frequency response (the model of src/vehicle/quarter_car.rs)
over the Eq 3 spectrum S(γ) = c·γ^-2.5, c = (IRI/7.4e3)², on the 409.6 m grid the studies use
(γ_k = k/409.6 cycle/m, k = 1 … 2047): DLC_i = σ(F_i − W)/W; correlation ρ_ij of two vehicles'
dynamic forces along the road; and the fleet's aggregate load Σ s_i F_i: its DLC and the ratio of
that to Σ s_i DLC_i (1 = every vehicle loads the same spots, perfect spatial repeatability).

Usage: python3 studies/readings/dlc.py
"""
import cmath, math

MS, MU, KT, G = 4500.0, 500.0, 3.5e6, 9.81
W = (MS + MU) * G
BANDS = [(0.396e6, 11.2, 0.05, (8.9, 13.4)), (0.817e6, 15.6, 0.19, (13.4, 17.9)),
         (1.616e6, 20.1, 0.48, (17.9, 22.4)), (1.017e6, 24.6, 0.28, (22.4, 26.8))]

def h_force(ks, cs, v, gamma, ct=0.0):
    w = 2 * math.pi * gamma * v
    susp = complex(ks, w * cs)
    kt = complex(KT, w * ct)
    body = susp - w * w * MS
    axle = susp + kt - w * w * MU
    d = body * axle - susp * susp
    zu = body * kt / d
    return (1 - zu) * kt

def fleet(cs_of, n_speeds):
    out = []
    for ks, v, share, (lo, hi) in BANDS:
        speeds = [v] if n_speeds == 1 else [lo + (k + 0.5) * (hi - lo) / n_speeds for k in range(n_speeds)]
        for s in speeds:
            out.append((ks, cs_of(ks), s, share / len(speeds)))
    return out

def analyse(name, vehicles, iri=3.0):
    c = (iri / 7.4e3) ** 2
    dg = 1 / 409.6
    gam = [k * dg for k in range(1, 2048)]
    var = [c * g ** -2.5 * dg for g in gam]  # line variances A_k²/2
    H = [[h_force(ks, cs, v, g) for g in gam] for ks, cs, v, _ in vehicles]
    cov = lambda i, j: sum(a * (H[i][k] * H[j][k].conjugate()).real for k, a in enumerate(var))
    n = len(vehicles)
    dlc = [math.sqrt(cov(i, i)) / W for i in range(n)]
    agg = math.sqrt(sum(vehicles[i][3] * vehicles[j][3] * cov(i, j) for i in range(n) for j in range(n))) / W
    mean_dlc = sum(v[3] * d for v, d in zip(vehicles, dlc))
    # Band DLC (the band's traffic as one stream): the share-weighted rms over its speeds.
    print(f"{name}:")
    k = 0
    per_band = []
    for b, (ks, v, share, _) in enumerate(BANDS):
        idx = [i for i in range(n) if vehicles[i][0] == ks]
        rms = math.sqrt(sum(vehicles[i][3] * dlc[i] ** 2 for i in idx) / share)
        per_band.append(rms)
    print("  band DLC (rms over its speeds): " + " / ".join(f"{d:.3f}" for d in per_band))
    rho = lambda i, j: cov(i, j) / math.sqrt(cov(i, i) * cov(j, j))
    # Band-to-band correlation of the bands' aggregate forces (bands 1-3).
    def band_cov(a, b):
        ia = [i for i in range(n) if vehicles[i][0] == BANDS[a][0]]
        ib = [i for i in range(n) if vehicles[i][0] == BANDS[b][0]]
        return sum(vehicles[i][3] * vehicles[j][3] * cov(i, j) for i in ia for j in ib)
    brho = lambda a, b: band_cov(a, b) / math.sqrt(band_cov(a, a) * band_cov(b, b))
    print(f"  band correlations 1-2 {brho(0,1):.2f}, 1-3 {brho(0,2):.2f}, 2-3 {brho(1,2):.2f}, 3-4 {brho(2,3):.2f}")
    print(f"  fleet aggregate-load DLC {agg:.4f}; share-weighted mean DLC {mean_dlc:.4f}; ratio {agg / mean_dlc:.3f}")

steel = lambda ks: 15e3
analyse("today (c_s = 15 kN s/m, band mid-speeds)", fleet(steel, 1))
analyse("speeds_per_band = 3", fleet(steel, 3))
analyse("zeta_s = 0.1", fleet(lambda ks: 2 * 0.1 * math.sqrt(ks * MS), 1))
analyse("zeta_s = 0.2", fleet(lambda ks: 2 * 0.2 * math.sqrt(ks * MS), 1))
analyse("zeta_s = 0.2 and speeds_per_band = 3", fleet(lambda ks: 2 * 0.2 * math.sqrt(ks * MS), 3))
for ks, v, _, _ in BANDS:
    print(f"  k_s {ks/1e6:.3f}: c_s = 15 kN s/m is zeta_s = {15e3 / (2 * math.sqrt(ks * MS)):.3f}")

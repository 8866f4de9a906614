"""NumPy peer of sitescan's full BEV projection (core/src/bev/planes.rs, Bev::project).

Reads the final map that `cargo bench -p sitescan-core --bench bev -- DIR` wrote
(DIR/map_xyzi.f32: x y z max-intensity, f32 little-endian; DIR/grids.json), projects it into
each grid the same way (per pixel: max z, point count, max intensity; row 0 at max y; pixel
coordinates computed in float64 like the Rust code), checks the planes against the Rust ones
(DIR/planes_<grid>.bin) bit for bit, and times two NumPy formulations, REPS times each:

- `ufunc.at`: np.maximum.at / np.bincount scattered into the planes;
- `sort+reduceat`: sort the points by pixel, then np.maximum.reduceat per run of equal pixels.

Usage: bev_peer.py DIR [--reps 5] [--json OUT]
"""

import argparse
import json
import platform
import sys
import time

import numpy as np


def pixel_index(xyzi, g):
    x = xyzi[:, 0].astype(np.float64)
    y = xyzi[:, 1].astype(np.float64)
    col = np.floor((x - g["min_x_m"]) / g["resolution_m"])
    up = np.floor((y - g["min_y_m"]) / g["resolution_m"])
    w, h = g["width_px"], g["height_px"]
    inside = (col >= 0) & (col < w) & (up >= 0) & (up < h)
    idx = ((h - 1 - up[inside]) * w + col[inside]).astype(np.int64)
    return idx, inside


def project_at(xyzi, g):
    n = g["width_px"] * g["height_px"]
    idx, inside = pixel_index(xyzi, g)
    z = np.full(n, -np.inf, np.float32)
    np.maximum.at(z, idx, xyzi[inside, 2])
    count = np.bincount(idx, minlength=n).astype(np.uint32)
    inten = np.full(n, -np.inf, np.float32)
    np.maximum.at(inten, idx, xyzi[inside, 3])
    return z, count, inten


def project_sorted(xyzi, g):
    n = g["width_px"] * g["height_px"]
    idx, inside = pixel_index(xyzi, g)
    order = np.argsort(idx, kind="stable")
    sidx = idx[order]
    pts = xyzi[inside][order]
    starts = np.flatnonzero(np.r_[True, sidx[1:] != sidx[:-1]]) if len(sidx) else np.zeros(0, np.int64)
    pix = sidx[starts]
    z = np.full(n, -np.inf, np.float32)
    inten = np.full(n, -np.inf, np.float32)
    count = np.zeros(n, np.uint32)
    if len(sidx):
        z[pix] = np.maximum.reduceat(pts[:, 2], starts)
        inten[pix] = np.maximum.reduceat(pts[:, 3], starts)
        count[pix] = np.diff(np.r_[starts, len(sidx)])
    return z, count, inten


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    xyzi = np.fromfile(f"{a.dir}/map_xyzi.f32", dtype="<f4").reshape(-1, 4)
    grids = json.load(open(f"{a.dir}/grids.json"))
    out = {
        "versions": {"python": platform.python_version(), "numpy": np.__version__},
        "map_points": len(xyzi),
        "grids": {},
    }
    for name, g in grids.items():
        n = g["width_px"] * g["height_px"]
        raw = np.fromfile(f"{a.dir}/planes_{name}.bin", dtype="<u4")
        want = (raw[:n].view("<f4"), raw[n:2 * n], raw[2 * n:].view("<f4"))
        res = {}
        for label, f in [("ufunc_at", project_at), ("sort_reduceat", project_sorted)]:
            times = []
            for _ in range(a.reps):
                t = time.perf_counter()
                planes = f(xyzi, g)
                times.append(time.perf_counter() - t)
            for got, exp, what in zip(planes, want, ["max z", "count", "max intensity"]):
                if not np.array_equal(got.view(np.uint32), exp.view(np.uint32)):
                    sys.exit(f"{name} {label}: {what} differs from the Rust planes")
            res[label] = {"median_s": float(np.median(times)), "best_s": min(times)}
        out["grids"][name] = res
    text = json.dumps(out, indent=2)
    if a.json:
        open(a.json, "w").write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()

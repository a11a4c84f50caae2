#!/usr/bin/env python3
"""Depth noise of a PrimeSense-family sensor, measured on the table of real scans, beside the
twin's sensor model.

For each organised scan (640x480 PCD): the table is the largest plane (RANSAC over the
points of the most common label when the cloud has labels, as mOSD's table and background
are, else all points); it is cut into 16x16-pixel
patches, each patch's points fitted with a plane of their own, and the standard deviation of
their residuals along the optical axis taken. Patches are binned by depth (0.1 m), and each
bin's median is reported, so that a slow warp of the whole table does not count as noise.

The twin's curves are the models in sim/src/camera/noise.rs, through the same quantisation:
the axial sigma of Nguyen et al. (the `nguyen2012` preset) or the one fitted here (`fitted`,
the default), then disparity steps of 1/8 px
(fx 570.3, baseline 75 mm) and whole millimetres, simulated on tilted patches like the
table's. The fitted `axial_scale` is the one that brings the twin's curve nearest the
measured one (least squares over the bins).

    python3 scripts/table_noise.py ../shared/data/mOSD/test31.pcd ../shared/data/mOSD/test43.pcd ../shared/data/mOSD/test55.pcd

Needs numpy and PCL's pcl_convert_pcd_ascii_binary (scripts/setup.sh installs pcl-tools).
"""

import subprocess
import sys
import tempfile

import numpy as np

FX = 570.3422
BASELINE_M = 0.075
STEP_PX = 0.125
PATCH = 16
BIN_M = 0.1


def read_pcd(path):
    """x, y, z (H x W, NaN where missing) and labels (or None), via PCL's converter."""
    with tempfile.NamedTemporaryFile(suffix=".pcd") as tmp:
        subprocess.run(
            ["pcl_convert_pcd_ascii_binary", path, tmp.name, "0"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        with open(tmp.name, "rb") as f:
            header = {}
            while True:
                line = f.readline().decode("ascii", "replace").strip()
                key, _, value = line.partition(" ")
                header[key] = value
                if key == "DATA":
                    break
            fields = header["FIELDS"].split()
            width, height = int(header["WIDTH"]), int(header["HEIGHT"])
            data = np.loadtxt(f, dtype=np.float64, ndmin=2)
    if data.shape != (width * height, len(fields)):
        raise SystemExit(f"{path}: expected {width}x{height} points of {fields}, got {data.shape}")
    col = {name: data[:, k].reshape(height, width) for k, name in enumerate(fields)}
    labels = col.get("label")
    return col["x"], col["y"], col["z"], labels


def ransac_plane(points, rng, iterations=300, tolerance=0.01):
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = points[rng.choice(len(points), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-9:
            continue
        n /= norm
        d = -n @ a
        count = np.count_nonzero(np.abs(points @ n + d) < tolerance)
        if count > best_count:
            best, best_count = (n, d), count
    return best


def patch_sigmas(x, y, z, mask):
    """(mean depth, sigma along z) of every full-enough patch of the masked pixels."""
    out = []
    h, w = z.shape
    for r in range(0, h - PATCH + 1, PATCH):
        for c in range(0, w - PATCH + 1, PATCH):
            m = mask[r : r + PATCH, c : c + PATCH]
            if m.sum() < 0.8 * PATCH * PATCH:
                continue
            px = x[r : r + PATCH, c : c + PATCH][m]
            py = y[r : r + PATCH, c : c + PATCH][m]
            pz = z[r : r + PATCH, c : c + PATCH][m]
            design = np.column_stack([px, py, np.ones_like(px)])
            coef, *_ = np.linalg.lstsq(design, pz, rcond=None)
            out.append((pz.mean(), np.std(pz - design @ coef, ddof=3)))
    return out


def measured(paths, rng):
    sigmas = []
    for path in paths:
        x, y, z, labels = read_pcd(path)
        valid = np.isfinite(z) & (z > 0)
        background = None
        if labels is not None:
            values, counts = np.unique(labels[valid], return_counts=True)
            background = values[np.argmax(counts)]
        candidates = valid if labels is None else valid & (labels == background)
        pts = np.column_stack([x[candidates], y[candidates], z[candidates]])
        n, d = ransac_plane(pts[rng.choice(len(pts), min(len(pts), 20000), replace=False)], rng)
        dist = np.full(z.shape, np.inf)
        dist[valid] = np.abs(x[valid] * n[0] + y[valid] * n[1] + z[valid] * n[2] + d)
        table = valid & (dist < 0.015)
        if labels is not None:
            table &= labels == background
        sigmas += patch_sigmas(x, y, z, table)
    return sigmas


def axial_sigma_m(z, constant_m=0.0012, quadratic_m=0.0019):
    return constant_m + quadratic_m * (z - 0.4) ** 2


def quantise(z):
    disparity = FX * BASELINE_M / z
    q = np.maximum(np.round(disparity / STEP_PX), 1.0) * STEP_PX
    return np.round(FX * BASELINE_M / q * 1000.0) / 1000.0


def twin_sigma(z, scale, rng, tilt=0.35, form=(0.0012, 0.0019)):
    """The twin's sigma at depth z: a tilted 16x16 patch, noised and quantised as the model
    does, measured as the table is."""
    u, v = np.meshgrid(np.arange(PATCH) - PATCH / 2, np.arange(PATCH) - PATCH / 2)
    runs = []
    for _ in range(40):
        slope = np.tan(tilt) * rng.uniform(0.5, 1.0)
        true = z * (1.0 + slope * v / FX)
        noisy = quantise(true + rng.normal(0.0, scale * axial_sigma_m(z, *form), true.shape))
        px, py = u * noisy / FX, v * noisy / FX
        design = np.column_stack([px.ravel(), py.ravel(), np.ones(px.size)])
        coef, *_ = np.linalg.lstsq(design, noisy.ravel(), rcond=None)
        runs.append(np.std(noisy.ravel() - design @ coef, ddof=3))
    return float(np.median(runs))


def main():
    paths = sys.argv[1:]
    if not paths:
        raise SystemExit(__doc__)
    rng = np.random.default_rng(7)
    patches = np.array(measured(paths, rng))
    bins = {}
    for depth, sigma in patches:
        bins.setdefault(round(np.floor(depth / BIN_M) * BIN_M + BIN_M / 2, 2), []).append(sigma)
    rows = [(c, float(np.median(s)), len(s)) for c, s in sorted(bins.items()) if len(s) >= 5]
    scales = np.linspace(0.0, 1.2, 49)
    cost = [
        sum((twin_sigma(c, s, rng) - m) ** 2 for c, m, _ in rows)
        for s in scales
    ]
    best = float(scales[int(np.argmin(cost))])
    # The form too: the constant and the quadratic term of the axial sigma fitted together.
    forms = [(a, b) for a in np.linspace(0.0002, 0.0016, 15) for b in np.linspace(0.0, 0.0024, 13)]
    form_cost = [
        sum((twin_sigma(c, 1.0, rng, form=f) - m) ** 2 for c, m, _ in rows) for f in forms
    ]
    form = forms[int(np.argmin(form_cost))]
    print(f"scans: {', '.join(paths)}")
    print(f"fitted axial_scale of Nguyen's curve: {best:.3f}")
    print(
        f"fitted form: {form[0] * 1e3:.2f} mm + {form[1] * 1e3:.2f} mm/m^2 (z - 0.4)^2 "
        "(Nguyen's: 1.20 mm + 1.90 mm/m^2 (z - 0.4)^2; the twin's fitted default: 1.40 and 0.60)"
    )
    print(
        "| depth (m) | patches | measured sigma (mm) | twin, nguyen2012 (mm) | twin, its scale fitted (mm) "
        "| twin, form fitted (mm) |"
    )
    print("|---|---|---|---|---|---|")
    for c, m, n in rows + [(1.30, None, "the belt")]:
        measured_mm = "" if m is None else f"{m * 1e3:.2f}"
        print(
            f"| {c:.2f} | {n} | {measured_mm} | {twin_sigma(c, 1.0, rng) * 1e3:.2f} | "
            f"{twin_sigma(c, best, rng) * 1e3:.2f} | {twin_sigma(c, 1.0, rng, form=form) * 1e3:.2f} |"
        )


if __name__ == "__main__":
    main()

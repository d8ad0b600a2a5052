#!/usr/bin/python3
"""How well the discrete pressure gradient reproduces hydrostatics on a tank's settled arrangement.

    scripts/settled_gradient.py RESULT.json [SNAPSHOT.vtp]

RESULT is a sphbench result of a tank at rest (hydrostatic_2d/3d or the like) run with a snapshot
(`--set 'measure.snapshots=[2.0]'`); SNAPSHOT defaults to its last one. For the interior particles
(at least a support radius from the walls and the free surface, where the walls' terms do not
enter) it prints:
  - the fluid pairs' pressure acceleration of the exact hydrostatic field rho0 |g| (H - y) on the
    snapshot's positions (H the highest particle plus dx/2), over |g|: 1 would be a consistent
    gradient, below 1 a gradient too weak, so that the fluid in equilibrium holds a steeper one;
  - the same with the snapshot's own pressures, and the slope of those pressures against y over
    rho0 |g| (a least-squares line through the interior);
  - the zeroth moment sum_j V_j gradW_ij (its RMS times h), the part of the symmetric pressure
    term that no first-order correction removes.
The standard gradient only (physics.pressure_gradient = standard): the corrected one's L_i is not
in the snapshot. Kernels as common/kernel.hpp (cubic spline, Wendland C2; support h = 2 dx); the
mass is the result's run.particle_mass. docs/physics_notes.md cites its figures. Needs scipy.
"""
import json
import math
import os
import re
import sys

import numpy as np
from scipy.spatial import cKDTree


def read_vtp(path, dim):
    """Positions, density and pressure of a sphbench snapshot (common/vtk.cpp: appended raw blocks,
    each a UInt64 byte count and its bytes, in the order points, connectivity, offsets, velocity,
    density, pressure, id)."""
    with open(path, "rb") as f:
        b = f.read()
    at = b.index(b'<AppendedData encoding="raw">')
    start = b.index(b"_", at) + 1
    head = b[:at].decode()
    offsets = [int(o) for o in re.findall(r'offset="(\d+)"', head)]
    n = int(re.search(r'NumberOfPoints="(\d+)"', head).group(1))
    real = np.float64 if 'type="Float64" NumberOfComponents="3"' in head else np.float32

    def block(k, dtype):
        o = start + offsets[k]
        nbytes = int(np.frombuffer(b[o:o + 8], np.uint64)[0])
        return np.frombuffer(b[o + 8:o + 8 + nbytes], dtype)

    x = block(0, real).reshape(n, 3)[:, :dim].astype(np.float64)
    return x, block(4, real).astype(np.float64), block(5, real).astype(np.float64)


def kernel(name, dim, h):
    """(W(r), dW/dr / r) of common/kernel.hpp."""
    if name == "cubic_spline":
        sigma = (40 / (7 * math.pi) if dim == 2 else 8 / math.pi) / h ** dim

        def w(r):
            q = np.minimum(r / h, 1)
            return np.where(q <= 0.5, sigma * (6 * q ** 3 - 6 * q ** 2 + 1), 2 * sigma * (1 - q) ** 3) * (r < h)

        def g(r):
            q = np.minimum(r / h, 1)
            return np.where(q <= 0.5, sigma * (18 * q - 12) / h ** 2,
                            -sigma * 6 * (1 - q) ** 2 / (h * np.maximum(r, 0.5 * h))) * (r < h)
    else:
        sigma = (7 / math.pi if dim == 2 else 21 / (2 * math.pi)) / h ** dim

        def w(r):
            q = np.minimum(r / h, 1)
            return sigma * (1 - q) ** 4 * (1 + 4 * q) * (r < h)

        def g(r):
            q = np.minimum(r / h, 1)
            return -sigma * 20 * (1 - q) ** 3 / h ** 2 * (r < h)
    return w, g


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    try:
        with open(argv[1], encoding="utf-8") as f:
            result = json.load(f)
        run = result["run"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"settled_gradient: {argv[1]}: expected a sphbench result with a run block ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    if len(argv) == 3:
        snap = argv[2]
    else:
        snaps = result.get("snapshots") or []
        if not snaps:
            print(f"settled_gradient: {argv[1]}: no snapshots (run with --set 'measure.snapshots=[T]')", file=sys.stderr)
            return 2
        last = snaps[-1]
        snap = last["file"] if isinstance(last, dict) else last
        if not os.path.isabs(snap):
            snap = os.path.join(os.path.dirname(os.path.abspath(argv[1])), snap)
    dim, dx, h, m = run["dimension"], run["spacing"], run["support_radius"], run["particle_mass"]
    rho0 = run["physics"]["rest_density"]
    g_vec = np.array(run["physics"]["gravity"], dtype=float)
    gn = float(np.linalg.norm(g_vec))
    up = -g_vec / gn
    if (run.get("physics") or {}).get("pressure_gradient", "standard") != "standard":
        print("settled_gradient: note: the run used the corrected gradient; this measures the standard one on its arrangement")
    try:
        x, rho, p = read_vtp(snap, dim)
    except (OSError, ValueError, AttributeError) as e:
        print(f"settled_gradient: {snap}: expected a sphbench snapshot (.vtp) ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    _, dW = kernel(run["physics"]["kernel"], dim, h)
    pairs = cKDTree(x).query_pairs(h, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    xij = x[i] - x[j]
    grad = xij * dW(np.linalg.norm(xij, axis=1))[:, None]  # gradW_ij with respect to x_i
    n = len(x)

    def per_particle(vi, vj):  # sum over the pairs: vi to i, vj to j
        out = np.zeros((n,) + vi.shape[1:])
        np.add.at(out, i, vi)
        np.add.at(out, j, vj)
        return out

    def pressure_acceleration(pf):
        c = m * (pf[i] / rho[i] ** 2 + pf[j] / rho[j] ** 2)
        return per_particle(-c[:, None] * grad, c[:, None] * grad)

    height = x @ up
    top = height.max() + 0.5 * dx
    lo = np.array(run["container"]["min"], dtype=float)
    hi = np.array(run["container"]["max"], dtype=float)
    inner = np.all((x > lo + h) & (x < hi - h), axis=1) & (height < top - h)
    if inner.sum() < 10:
        print(f"settled_gradient: {snap}: fewer than 10 interior particles", file=sys.stderr)
        return 2
    exact = pressure_acceleration(rho0 * gn * (top - height)) @ up / gn
    own = pressure_acceleration(p) @ up / gn
    slope = np.polyfit(height[inner], p[inner], 1)[0]
    zeroth = per_particle((m / rho[j])[:, None] * grad, -(m / rho[i])[:, None] * grad)
    print(f"{snap}: {n} particles, {int(inner.sum())} interior, surface at {top:.4f} m")
    print(f"  exact hydrostatic field on this arrangement: pressure acceleration along -g / |g| = "
          f"{exact[inner].mean():.4f} (spread {exact[inner].std():.4f})")
    print(f"  the snapshot's own pressure: {own[inner].mean():.4f}; its slope -dp/dy / (rho0 |g|) = {-slope / (rho0 * gn):.4f}")
    print(f"  zeroth moment |sum_j V_j gradW_ij| h: RMS {math.sqrt((zeroth[inner] ** 2).sum(axis=1).mean()) * h:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

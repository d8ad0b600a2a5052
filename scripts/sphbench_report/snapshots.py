"""Snapshots (the paper's figures 1-2): particles coloured by speed, solver variants side by side."""
import os

from .load import config_label, number, variant_label, varying_keys, warn
from .style import SNAPSHOT_COLOURMAP, SNAPSHOT_DPI, pyplot, save
from .text import md_escape, slug
from .vtk import read_snapshot

VARIANT_ORDER = {"classic": 0, "improved": 1, None: 2}


def build_snapshots(cells):
    """Figures of snapshots: per configuration, the lowest repeat of each solver variant that
    wrote snapshots."""
    groups = {}
    for c in sorted(cells, key=lambda c: c.order):
        snaps = (c.result or {}).get("snapshots")
        if not isinstance(snaps, list) or not snaps:
            continue
        g = groups.setdefault(c.config, {})
        label = variant_label(c)
        if label not in g or (c.repeat or 0) < (g[label].repeat or 0):
            g[label] = c
    varying = varying_keys(groups.keys())
    out = []
    for config, by_label in groups.items():
        cs = sorted(by_label.values(), key=lambda c: (VARIANT_ORDER[c.variant], variant_label(c)))
        out.append({"config": config, "label": config_label(config, varying), "cells": cs})
    return out


def plot_snapshots(group, path):
    """Rows: snapshot times; columns: solver variants; colour: speed, one scale for all panels."""
    import numpy as np
    plt = pyplot()
    cells = group["cells"]
    times = sorted({number(s.get("time")) for c in cells for s in c.result["snapshots"]
                    if isinstance(s, dict) and number(s.get("time")) is not None})
    data, problems = {}, []
    for c in cells:
        base = os.path.dirname(c.path)
        for s in c.result["snapshots"]:
            if not isinstance(s, dict) or number(s.get("time")) is None or not isinstance(s.get("file"), str):
                continue
            f = os.path.join(base, s["file"])
            try:
                pos, vel = read_snapshot(f)
            except (OSError, ValueError) as e:
                problems.append(f"{f}: {e}")
                warn(f"snapshot {f}: {e}")
                continue
            data[(c.id, number(s["time"]))] = (pos, np.linalg.norm(vel, axis=1), number(s.get("sim_time")))
    if not data:
        return problems, False
    allpos = np.concatenate([p for p, _, _ in data.values()])
    # One colour scale for all panels, up to the 99th percentile of every speed shown: the few
    # fastest splash droplets (several times faster than the rest) would otherwise leave the
    # bulk of the fluid in one colour. Faster particles take the top colour (the bar's arrow).
    speeds = np.concatenate([v for _, v, _ in data.values()])
    top = float(speeds.max()) if len(speeds) else 0.0
    vmax = float(np.percentile(speeds, 99)) if len(speeds) else 0.0
    vmax = vmax if vmax > 0 else (top or 1.0)
    # The frame: the container (x-y) where the results give it, else the particles' extent.
    lo, hi = allpos[:, :2].min(axis=0), allpos[:, :2].max(axis=0)
    boxes = [((c.result.get("run") or {}).get("container") or {}) for c in cells]
    try:
        blo = np.array([[float(b["min"][0]), float(b["min"][1])] for b in boxes]).min(axis=0)
        bhi = np.array([[float(b["max"][0]), float(b["max"][1])] for b in boxes]).max(axis=0)
        if np.all(bhi > blo):
            lo, hi = np.minimum(lo, blo), np.maximum(hi, bhi)
    except (KeyError, IndexError, TypeError, ValueError):
        pass
    span = np.maximum(hi - lo, 1e-9)
    lo, hi = lo - 0.03 * span, hi + 0.03 * span
    span = hi - lo
    panel_w = 4.2
    panel_h = min(max(panel_w * span[1] / span[0], 1.5), 6.0)
    fig, axes = plt.subplots(len(times), len(cells), figsize=(panel_w * len(cells) + 1.2, panel_h * len(times) + 0.8),
                             squeeze=False, layout="constrained")
    spacing = number((cells[0].result.get("run") or {}).get("spacing")) or float(span[0]) / 50
    dpi = SNAPSHOT_DPI
    mappable = None
    dots = []
    for i, t in enumerate(times):
        for j, c in enumerate(cells):
            ax = axes[i][j]
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=7)
            key = (c.id, t)
            title = f"{variant_label(c)}, t = {t:g} s"
            if c.status != "ok":
                failed_at = number(c.result.get("failed_at"))
                title = f"[{c.status}" + (f" at {failed_at:.3g} s" if failed_at is not None else "") + "] " + title
            if key not in data:
                ax.set_title(title + " (no snapshot)", fontsize=8)
                continue
            pos, speed, sim_time = data[key]
            if c.dimension == 3:  # projected onto x-y, nearest (largest z) drawn last
                order = np.argsort(pos[:, 2], kind="stable")
                pos, speed = pos[order], speed[order]
            mappable = ax.scatter(pos[:, 0], pos[:, 1], c=speed, s=1.0, cmap=SNAPSHOT_COLOURMAP, vmin=0.0, vmax=vmax,
                                  linewidths=0, rasterized=True)
            dots.append((ax, mappable))
            if sim_time is not None and abs(sim_time - t) > 1e-9:
                title += f" (state at {sim_time:.4g} s)"
            ax.set_title(title, fontsize=8)
    if mappable is not None:
        clipped = top > vmax * (1 + 1e-9)
        fig.colorbar(mappable, ax=axes.ravel().tolist(), shrink=0.8, extend="max" if clipped else "neither",
                     label="speed (m/s)" + (f"; scale to the 99th percentile, fastest {top:.3g}" if clipped else ""))
    dim = cells[0].dimension
    fig.suptitle(f"{group['label']}: snapshots, coloured by speed"
                 + (" (3D, projected onto x-y)" if dim == 3 else ""), fontsize=10)
    # Each particle a dot of diameter 0.8 dx, from the panels' size once laid out.
    fig.set_dpi(dpi)
    fig.canvas.draw()
    for ax, dot in dots:
        points_per_metre = ax.get_window_extent().width * 72.0 / dpi / float(span[0])
        dot.set_sizes([max(0.3, (0.8 * spacing * points_per_metre) ** 2)])
    save(fig, path, dpi)
    return problems, True


def section(rep):
    """One figure per configuration whose cells wrote snapshots (the scenario's measure.snapshots)."""
    if not rep.wanted("snapshots"):
        return
    groups = build_snapshots(rep.cells_for("snapshots"))
    if not groups:
        rep.skipped.append("snapshots: no cell wrote snapshots (the scenario's measure.snapshots)")
        return
    md = rep.md
    md += ["## Snapshots (figures 1–2)", ""]
    used = set()
    for g in groups:
        fname = "snapshots_" + slug(g["label"])
        while fname in used:
            fname += "_"
        used.add(fname)
        problems, made = plot_snapshots(g, rep.path(fname + ".png"))
        if not made:
            rep.skipped.append(f"snapshots of {g['label']}: no snapshot file could be read")
            continue
        rep.written.append(fname + ".png")
        cols = ", ".join(f"{variant_label(c)} (`{c.id}`)" for c in g["cells"])
        md += [f"![{md_escape(g['label'])}]({fname}.png)", "",
               f"{md_escape(g['label'])}: fluid particles at each snapshot time (rows), side by side: {cols}; "
               "coloured by speed on one scale for all panels (up to the 99th percentile of the speeds "
               "shown; faster particles take the top colour)"
               + ("; 3D positions projected onto the x-y plane." if g["cells"][0].dimension == 3 else "."), ""]
        for p in problems:
            md += [f"Unreadable snapshot: {md_escape(p)}", ""]

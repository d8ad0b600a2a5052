"""The ablation of pcisph_splash's error term: density error and fps per term and particle count."""
import csv
import io
import re

from .load import config_label, variant_label, varying_keys
from .style import cycle_colours, pyplot, save
from .text import csv_number, fmt_ms, md_escape, mean_std

ABLATION_METRICS = (("density_error_avg", "density error (mean compression)"),
                    ("density_error_max", "density error max (per-step largest, mean)"),
                    ("fps", "fps (steps / wall s)"))


def has_error_term_axis(folder):
    axes = (folder.index or {}).get("axes")
    if isinstance(axes, dict):
        return any(re.fullmatch(r"solver\.[^.]+\.error_term", k) for k in axes)
    terms = {c.solver_parameters.get("error_term") for c in folder.cells if c.solver == "pcisph_splash"}
    return len(terms) > 1


def build_ablation(cells):
    """Panels (per scenario and configuration other than particles) of series (per solver
    variant) of points (per particle count): mean and std over repeats of each metric."""
    panels = {}
    for c in sorted(cells, key=lambda c: c.order):
        scenario, items = c.config
        rest = tuple((k, v) for k, v in items if k != "particles")
        p = panels.setdefault((scenario, rest), {"dimension": c.dimension, "series": {}, "excluded": []})
        if not c.ok:
            p["excluded"].append(c)
            continue
        s = p["series"].setdefault(variant_label(c), {"solver": c.solver, "variant": c.variant,
                                                      "error_term": c.solver_parameters.get("error_term"),
                                                      "points": {}})
        s["points"].setdefault(c.particles(), []).append(c)
    # Panels where nothing finished are left out: their cells are in report.md's failures.
    panels = {k: p for k, p in panels.items() if p["series"]}
    varying = varying_keys(panels.keys())
    out = []
    for (scenario, rest), p in panels.items():
        series = []
        for label, s in sorted(p["series"].items(), key=lambda kv: (kv[1]["solver"] != "pcisph_splash",
                                                                    kv[1]["variant"] is None, kv[0])):
            points = []
            for particles in sorted(s["points"], key=lambda x: (x is None, x or 0)):
                cs = s["points"][particles]
                stats = {m: mean_std([v for v in (c.summary(m) for c in cs) if v is not None])
                         for m, _ in ABLATION_METRICS + (("iterations_avg", ""),)}
                fluid = sorted({c.fluid_particles for c in cs if c.fluid_particles})
                points.append({"particles": particles, "fluid_particles": fluid, "stats": stats,
                               "cells": [c.id for c in cs]})
            series.append({"label": label, **{k: s[k] for k in ("solver", "variant", "error_term")}, "points": points})
        out.append({"scenario": scenario, "label": config_label((scenario, rest), varying),
                    "dimension": p["dimension"], "series": series, "excluded": p["excluded"]})
    return out


def plot_ablation(panels, path):
    plt = pyplot()
    from matplotlib.ticker import NullLocator
    cols = max(len(panels), 1)
    fig, axes = plt.subplots(len(ABLATION_METRICS), cols, figsize=(4.6 * cols, 3.2 * len(ABLATION_METRICS)),
                             squeeze=False)
    # One colour per series label in every panel (a panel may lack a series whose runs diverged).
    labels = []
    for panel in panels:
        for s in panel["series"]:
            if s["label"] not in labels:
                labels.append(s["label"])
        for c in panel["excluded"]:
            if variant_label(c) not in labels:
                labels.append(variant_label(c))
    colour = cycle_colours(labels)
    for j, panel in enumerate(panels):
        xs_all = sorted({pt["particles"] for s in panel["series"] for pt in s["points"] if pt["particles"]})
        log = len(xs_all) > 1 and xs_all[-1] / xs_all[0] > 3
        for i, (metric, ylabel) in enumerate(ABLATION_METRICS):
            ax = axes[i][j]
            values = [pt["stats"][metric][0] for s in panel["series"] for pt in s["points"]
                      if pt["particles"] and pt["stats"][metric][0] is not None]
            # A density error spanning more than 20x (a term that lets the fluid compress) would
            # flatten the others at zero: log scale.
            if metric != "fps" and values and min(values) > 0 and max(values) / min(values) > 20:
                ax.set_yscale("log")
            for k, s in enumerate(panel["series"]):
                pts = [(pt["particles"], pt["stats"][metric]) for pt in panel["series"][k]["points"]
                       if pt["particles"] and pt["stats"][metric][0] is not None]
                if not pts:
                    continue
                # Spread the series a little along x so that error bars do not overlap.
                off = (k - (len(panel["series"]) - 1) / 2) * 0.02
                x = [p * (1 + off) if log else p * (1 + off / 2) for p, _ in pts]
                y = [st[0] for _, st in pts]
                e = [st[1] or 0.0 for _, st in pts]
                style = "-" if s["solver"] == "pcisph_splash" else "--"
                if ax.get_yscale() == "log":  # an error bar below zero cannot be drawn
                    e = [[min(ei, 0.999 * yi) for ei, yi in zip(e, y)], e]
                ax.errorbar(x, y, yerr=e, label=s["label"], linestyle=style, marker="o", capsize=3,
                            color=colour[s["label"]])
            if log:
                ax.set_xscale("log")
            ax.set_xticks(xs_all)
            ax.set_xticklabels([f"{x:,}" for x in xs_all], fontsize=7)
            ax.xaxis.set_minor_locator(NullLocator())  # the particle counts only (a log y keeps its minor ticks)
            ax.set_ylabel(ylabel, fontsize=8)
            ax.grid(alpha=0.3)
            if i == 0:
                title = f"{panel['label']} ({panel['dimension']}D)"
                left = {}
                for c in panel["excluded"]:
                    key = (variant_label(c), c.status)
                    left[key] = left.get(key, 0) + 1
                if left:  # series (or points) without a finished run are not drawn: say so
                    title += "\nleft out: " + "; ".join(f"{l}: {n} {st}" for (l, st), n in left.items())
                ax.set_title(title, fontsize=8 if left else 9)
                ax.legend(fontsize=7)
            if i == len(ABLATION_METRICS) - 1:
                ax.set_xlabel("particles")
    fig.suptitle("Ablation of the error term\nmean over seeds, error bars = std", fontsize=10)
    fig.tight_layout()
    save(fig, path)


def ablation_csv(panels):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    head = ["scenario", "panel", "dimension", "particles", "fluid_particles", "series", "solver", "error_term", "n"]
    for m in [m for m, _ in ABLATION_METRICS] + ["iterations_avg"]:
        head += [m + "_mean", m + "_std"]
    w.writerow(head + ["cells"])
    for p in panels:
        for s in p["series"]:
            for pt in s["points"]:
                row = [p["scenario"], p["label"], p["dimension"], pt["particles"],
                       " ".join(str(x) for x in pt["fluid_particles"]), s["label"], s["solver"], s["error_term"] or "",
                       len(pt["cells"])]
                for m in [m for m, _ in ABLATION_METRICS] + ["iterations_avg"]:
                    row += [csv_number(pt["stats"][m][0]), csv_number(pt["stats"][m][1])]
                w.writerow(row + [" ".join(pt["cells"])])
    return out.getvalue()


def ablation_markdown(panels):
    lines = ["# Ablation of the error term", "",
             "Per scenario, solver variant and particle count: summary `density_error_avg`, `density_error_max`, "
             "`fps` and `iterations_avg`, mean ± sample standard deviation over the seeds (n runs).", ""]
    for p in panels:
        lines += [f"## {md_escape(p['label'])} ({p['dimension']}D)", "",
                  "| solver | particles | n | density_error_avg | density_error_max | fps | iterations_avg |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for s in p["series"]:
            for pt in s["points"]:
                st = pt["stats"]
                lines.append(f"| {md_escape(s['label'])} | {pt['particles']} | {len(pt['cells'])} | "
                             + " | ".join(fmt_ms(*st[m][:2]) for m in ("density_error_avg", "density_error_max", "fps",
                                                                       "iterations_avg")) + " |")
        lines.append("")
        if p["excluded"]:
            lines += ["Left out: " + "; ".join(f"`{c.id}` ({c.status})" for c in p["excluded"]), ""]
    return "\n".join(lines)


def section(rep):
    """The ablation figure and its numbers, from the folders that want it and have an error_term axis."""
    if not rep.wanted("ablation"):
        return
    sources = [f for f in rep.folders if f.wants("ablation") and has_error_term_axis(f)]
    if not sources:
        if any(f.report is not None and "ablation" in f.report for f in rep.folders):
            rep.skipped.append("ablation: the matrix has no error_term axis")
        return
    panels = build_ablation([c for f in sources for c in f.cells])
    plot_ablation(panels, rep.path("ablation.png"))
    rep.written.append("ablation.png")
    rep.write("ablation.csv", ablation_csv(panels))
    rep.write("ablation.md", ablation_markdown(panels) + "\n")
    rep.md += ["## Ablation of the error term", "", "![ablation](ablation.png)", "",
               "Summary density error (mean and per-step maximum) and fps against the particle count, one "
               "line per error term (and per other solver, dashed), one column per scenario (dimension); "
               "mean over seeds, error bars = std. Numbers: [ablation.md](ablation.md), "
               "[ablation.csv](ablation.csv).", ""]

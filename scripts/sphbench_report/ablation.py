"""The ablation of pcisph_splash's error term: density error and fps per term and particle count."""
import csv
import io
import re

from .load import config_label, variant_label, varying_keys
from .study import divergence_time
from .style import cycle_colours, pyplot, save
from .text import csv_number, fmt, fmt_ms, md_escape, mean_std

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


# The survival table's errors and splash fraction: summary metrics, of a diverged run up to its divergence.
SURVIVAL_METRICS = (("density_error_avg", "mean compression"), ("density_error_max", "largest compression"),
                    ("splash_fraction_max", "splash fraction"))


def variant_parameters(cell):
    """(error_term, pressure_update) of a pcisph_splash cell (its resolved parameters, else the
    defaults); None for another solver."""
    if cell.solver != "pcisph_splash":
        return None
    p = cell.solver_parameters
    return (str(p.get("error_term", "max")), str(p.get("pressure_update", "accumulate")))


def build_survival(cells):
    """Per panel (scenario and configuration other than particles) and variant (error_term x
    pressure_update, and any other solver) and particle count: how many runs there were, how
    many ran to the end, their times of divergence, and the summary errors and splash fraction
    of every run with a result (a diverged run up to its divergence)."""
    panels = {}
    for c in sorted(cells, key=lambda c: c.order):
        scenario, items = c.config
        rest = tuple((k, v) for k, v in items if k != "particles")
        p = panels.setdefault((scenario, rest), {"dimension": c.dimension, "rows": {}})
        key = (variant_label(c), c.particles())
        p["rows"].setdefault(key, {"label": key[0], "particles": key[1], "variant": variant_parameters(c),
                                   "solver": c.solver, "cells": []})["cells"].append(c)
    varying = varying_keys(panels.keys())
    out = []
    for (scenario, rest), p in panels.items():
        rows = []
        for r in p["rows"].values():
            cs = r["cells"]
            ran = [c for c in cs if c.status in ("ok", "diverged") and c.result is not None]
            times = [t for t in (divergence_time(c) for c in cs) if t is not None]
            ends = [c.summary("sim_time") for c in ran]
            stats = {m: mean_std([v for v in (c.summary(m) for c in ran) if v is not None]) for m, _ in SURVIVAL_METRICS}
            rows.append(dict(r, n=len(ran), ended=sum(c.status == "ok" for c in ran), times=times,
                             t_diverged=mean_std(times), sim_time=mean_std([t for t in ends if t is not None]),
                             stats=stats, not_run=[c for c in cs if c not in ran]))
        # pcisph_splash first (density, divergence, max; accumulate before assign), then the rest.
        terms = ("density", "divergence", "max")
        rows.sort(key=lambda r: (r["variant"] is None, (terms.index(r["variant"][0]) if r["variant"] and r["variant"][0]
                                                        in terms else 9, r["variant"][1] != "accumulate")
                                 if r["variant"] else (9, 0), r["label"], r["particles"] or 0))
        out.append({"scenario": scenario, "label": config_label((scenario, rest), varying),
                    "dimension": p["dimension"], "rows": rows})
    return out


def survival_markdown(panels):
    lines = ["# Ablation: which variants run to the end", "",
             "Per scenario, variant (`error_term` × `pressure_update` of pcisph_splash, and any other solver of the "
             "matrix) and particle count: the runs (n), the fraction that ran to the end, the mean (± std) "
             "simulated time at which the others diverged, and the summary errors and splash fraction over every "
             "run — a diverged run's up to its divergence, so a variant that dies early is compared on the part it "
             "survived (mean ± std over the runs). Unstable variants (`divergence`, `assign`) are ablations: their "
             "divergence is their result.", ""]
    for p in panels:
        lines += [f"## {md_escape(p['label'])} ({p['dimension']}D)", "",
                  "| variant | particles | n | ran to the end | mean t of divergence (s) | simulated (s) | "
                  + " | ".join(h for _, h in SURVIVAL_METRICS) + " |",
                  "|---|---:|---:|---:|---:|---:|" + "---:|" * len(SURVIVAL_METRICS)]
        for r in p["rows"]:
            frac = f"{r['ended']}/{r['n']}" + (f" ({fmt(r['ended'] / r['n'], 2)})" if r["n"] else "")
            particles = "–" if r["particles"] is None else r["particles"]
            lines.append(f"| {md_escape(r['label'])} | {particles} | {r['n']} | {frac} | "
                         f"{fmt_ms(*r['t_diverged'][:2], 3)} | {fmt_ms(*r['sim_time'][:2], 3)} | "
                         + " | ".join(fmt_ms(*r["stats"][m][:2], 3) for m, _ in SURVIVAL_METRICS) + " |")
        lines.append("")
        missing = [c for r in p["rows"] for c in r["not_run"]]
        if missing:
            lines += ["Without a result (not counted): " + "; ".join(f"`{c.id}` ({c.status})" for c in missing), ""]
    return "\n".join(lines)


def survival_csv(panels):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    head = ["scenario", "panel", "dimension", "variant", "solver", "error_term", "pressure_update", "particles", "n",
            "ended", "ended_fraction", "t_diverged_mean", "t_diverged_std", "t_diverged", "sim_time_mean"]
    for m, _ in SURVIVAL_METRICS:
        head += [m + "_mean", m + "_std"]
    w.writerow(head + ["cells"])
    for p in panels:
        for r in p["rows"]:
            term, update = r["variant"] or ("", "")
            row = [p["scenario"], p["label"], p["dimension"], r["label"], r["solver"], term, update, r["particles"],
                   r["n"], r["ended"], csv_number(r["ended"] / r["n"]) if r["n"] else "",
                   csv_number(r["t_diverged"][0]), csv_number(r["t_diverged"][1]),
                   " ".join(repr(t) for t in r["times"]), csv_number(r["sim_time"][0])]
            for m, _ in SURVIVAL_METRICS:
                row += [csv_number(r["stats"][m][0]), csv_number(r["stats"][m][1])]
            w.writerow(row + [" ".join(c.id for c in r["cells"])])
    return out.getvalue()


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
    survival = build_survival([c for f in sources for c in f.cells])
    text = survival_markdown(survival)
    rep.write("ablation_variants.md", text + "\n")
    rep.write("ablation_variants.csv", survival_csv(survival))
    rep.md += ["## Ablation: which variants run to the end", "",
               "Files: [ablation_variants.md](ablation_variants.md), [ablation_variants.csv](ablation_variants.csv)."]
    rep.md += ["#" + l if l.startswith("#") else l for l in text.split("\n")[1:]]
    rep.md.append("")

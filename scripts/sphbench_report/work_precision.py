"""The work-precision study: achieved density error against cost over a sweep of tolerances, per solver variant."""
import csv
import io

from .study import (add_section, divergence_time, evaluations_per_sim_second, ordered, scenes_of, stats,
                    status_text, swept_solver_parameters, variant_key, variant_text, wall_per_sim_second)
from .style import LINE_STYLES, below_legend, pyplot, save
from .text import csv_number, fmt, fmt_ms, md_escape

# The solver parameters that a curve runs along (a tolerance, or WCSPH's speed of sound): the
# first of these that a cell's matrix sweeps is its curve's parameter; the other swept solver
# parameters tell the curves apart.
SWEEP_PARAMETERS = ("max_density_error", "c")
# The two costs (x) and the two errors (y): (key, axis label).
COSTS = (("wall", "cost: wall s per simulated s"),
         ("evaluations", "cost: pressure evaluations per simulated s"))
ERRORS = (("density_error_avg", "mean compression (density_error_avg)"),
          ("density_error_max", "per-step largest compression (density_error_max)"))
COST_OF = {"wall": wall_per_sim_second, "evaluations": evaluations_per_sim_second}


def sweep_parameter(cell):
    params = swept_solver_parameters(cell)
    return next((p for p in SWEEP_PARAMETERS if p in params), None)


def build_work_precision(cells):
    """Scenes [{key, label, curves: [{label, solver, parameter, points: [{value, cells, status,
    diverged, stats: {metric: (mean, std, n)}}]}]}]; a point is the mean over its seeds of every
    run with a result, a diverged run up to its divergence (the point is then marked diverged)."""
    out = []
    for key, label, scene_cells in scenes_of(cells):
        curves = {}
        for c in scene_cells:
            p = sweep_parameter(c)
            curves.setdefault(variant_key(c, exclude=(p,) if p else ()), []).append(c)
        built = []
        for v in ordered(curves):
            cs = curves[v]
            param = sweep_parameter(cs[0])
            points = {}
            for c in cs:
                value = swept_solver_parameters(c).get(param) if param else None
                points.setdefault(value, []).append(c)
            pts = []
            for value in sorted(points, key=lambda x: (x is None, x if isinstance(x, (int, float)) else 0)):
                pc = sorted(points[value], key=lambda c: c.order)
                ran = [c for c in pc if c.result is not None]
                st = {m: stats([c.summary(m) for c in ran]) for m, _ in ERRORS}
                st.update({k: stats([f(c) for c in ran]) for k, f in COST_OF.items()})
                st["iterations_avg"] = stats([c.summary("iterations_avg") for c in ran])
                st["max_iterations_hit"] = stats([c.summary("max_iterations_hit") for c in ran])
                pts.append({"value": value, "cells": pc, "status": status_text(pc),
                            "diverged": any(c.status != "ok" for c in pc), "stats": st,
                            "t_diverged": [t for t in (divergence_time(c) for c in pc) if t is not None]})
            built.append({"label": variant_text(v), "solver": v[0], "parameter": param, "points": pts})
        out.append({"key": key, "label": label, "curves": built})
    return out


# 20 colours (matplotlib's tab20, dark and light of ten hues) for up to 20 curves; a marker per solver.
CURVE_COLOURS = [f"tab:{c}" for c in ("blue", "orange", "green", "red", "purple", "brown", "pink", "gray", "olive",
                                      "cyan")]
SOLVER_MARKERS = ("o", "s", "^", "D", "v", "P", "*", "h")


def styles(scenes):
    """{curve label: (colour, line style, marker)}: a colour per curve (in the order of the
    results, tab20 beyond ten), a marker per solver, a line style per variant of a solver."""
    solvers, curves = [], []
    for sc in scenes:
        for cv in sc["curves"]:
            if cv["solver"] not in solvers:
                solvers.append(cv["solver"])
            if (cv["solver"], cv["label"]) not in curves:
                curves.append((cv["solver"], cv["label"]))
    palette = CURVE_COLOURS if len(curves) <= len(CURVE_COLOURS) else [f"tab20:{k}" for k in range(20)]
    out, per_solver = {}, {}
    for k, (solver, label) in enumerate(curves):
        j = per_solver.get(solver, 0)
        per_solver[solver] = j + 1
        colour = palette[k % len(palette)]
        if colour.startswith("tab20:"):
            colour = pyplot().get_cmap("tab20")(int(colour[6:]))
        out[label] = (colour, LINE_STYLES[j % len(LINE_STYLES)], SOLVER_MARKERS[solvers.index(solver) % len(SOLVER_MARKERS)])
    return out


def plot_work_precision(scenes, path):
    plt = pyplot()
    from matplotlib.lines import Line2D
    rows = max(len(scenes), 1) * len(ERRORS)
    fig, axes = plt.subplots(rows, len(COSTS), figsize=(6.2 * len(COSTS), 3.6 * rows), squeeze=False)
    style = styles(scenes)
    for s, sc in enumerate(scenes):
        for e, (metric, ylabel) in enumerate(ERRORS):
            for k, (cost, xlabel) in enumerate(COSTS):
                ax = axes[s * len(ERRORS) + e][k]
                for cv in sc["curves"]:
                    colour, line, marker = style[cv["label"]]
                    pts = [(p["stats"][cost][0], p["stats"][metric][0], p["diverged"]) for p in cv["points"]]
                    pts = [p for p in pts if p[0] and p[1] and p[0] > 0 and p[1] > 0]
                    if not pts:
                        continue
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], color=colour, linestyle=line, marker=marker,
                            markersize=4, linewidth=1.2, label=cv["label"])
                    bad = [p for p in pts if p[2]]
                    if bad:  # diverged points: a large cross over the curve's marker
                        ax.plot([p[0] for p in bad], [p[1] for p in bad], linestyle="none", marker="X",
                                markersize=10, markeredgecolor="black", markeredgewidth=0.8, color=colour)
                ax.set_xscale("log")
                ax.set_yscale("log")
                ax.grid(alpha=0.3, which="both")
                ax.set_xlabel(xlabel, fontsize=8)
                ax.set_ylabel(ylabel, fontsize=8)
                ax.set_title(sc["label"], fontsize=9)
    if not scenes:
        axes[0][0].text(0.5, 0.5, "no results", ha="center", va="center")
    fig.suptitle("Work-precision: error against cost, one curve per solver variant (mean over seeds; "
                 "X = a seed diverged, its run up to the divergence)", fontsize=10)
    handles, labels = [], []
    for label, (colour, line, marker) in style.items():
        handles.append(Line2D([], [], color=colour, linestyle=line, marker=marker, markersize=4))
        labels.append(label)
    handles.append(Line2D([], [], color="gray", linestyle="none", marker="X", markersize=9, markeredgecolor="black"))
    labels.append("diverged (a seed)")
    below_legend(fig, handles, labels)
    save(fig, path)


def pareto(scene, cost, metric="density_error_avg"):
    """The points of the scene that ran to the end for every seed and that no other such point
    beats on both the cost and the error: [(cost, error, curve label, value)], cheapest first."""
    pts = [(p["stats"][cost][0], p["stats"][metric][0], cv["label"], cv["parameter"], p["value"])
           for cv in scene["curves"] for p in cv["points"] if not p["diverged"]]
    pts = [p for p in pts if p[0] is not None and p[1] is not None]
    front = [p for p in pts if not any(q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1]) for q in pts)]
    return sorted(front)


def work_precision_markdown(scenes):
    lines = ["# Work-precision", "",
             "Per scene, solver variant and value of its swept parameter (the tolerance `max_density_error`, "
             "or WCSPH's speed of sound `c`): the achieved mean compression (summary `density_error_avg`) and "
             "per-step largest compression (`density_error_max`), the cost in wall seconds per simulated "
             "second (summary `wall_s / sim_time`, the machine's and its load's) and in pressure evaluations "
             "per simulated second (`(iterations_avg + divergence_iterations_avg) / dt_avg`, one per step for a "
             "solver without iterations: machine-independent), the mean iterations and `max_iterations` stops; "
             "mean ± sample std over the seeds. A run that diverged counts up to its divergence (status says "
             "when).", ""]
    for sc in scenes:
        lines += [f"## {md_escape(sc['label'])}", "",
                  "| variant | swept | status | mean compression | largest compression | wall s / sim s | "
                  "evaluations / sim s | iterations | max_iterations stops |",
                  "|---|---|---|---:|---:|---:|---:|---:|---:|"]
        for cv in sc["curves"]:
            for p in cv["points"]:
                st = p["stats"]
                swept = "–" if cv["parameter"] is None else f"{cv['parameter']}={p['value']}"
                lines.append(f"| {md_escape(cv['label'])} | {swept} | {md_escape(p['status'])} | "
                             + " | ".join(fmt_ms(*st[m][:2], 3) for m in ("density_error_avg", "density_error_max",
                                                                          "wall", "evaluations", "iterations_avg",
                                                                          "max_iterations_hit")) + " |")
        lines.append("")
        for cost, what in (("wall", "wall s / sim s"), ("evaluations", "evaluations / sim s")):
            front = pareto(sc, cost)
            if front:
                lines.append(f"Best error for its cost ({what}, mean compression; the points no other point "
                             "beats on both, cheapest first): "
                             + "; ".join(f"{md_escape(l)}{'' if par is None else f' {par}={v}'} "
                                         f"({fmt(c, 3)}, {fmt(e, 3)})" for c, e, l, par, v in front) + ".")
                lines.append("")
    return "\n".join(lines)


def work_precision_csv(scenes):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    keys = ("density_error_avg", "density_error_max", "wall", "evaluations", "iterations_avg", "max_iterations_hit")
    head = ["scenario", "scene", "variant", "solver", "parameter", "value", "n", "status"]
    for k in keys:
        head += [k + "_mean", k + "_std"]
    w.writerow(head + ["cells"])
    for sc in scenes:
        for cv in sc["curves"]:
            for p in cv["points"]:
                row = [sc["key"][0], sc["label"], cv["label"], cv["solver"], cv["parameter"] or "",
                       "" if p["value"] is None else p["value"], len(p["cells"]), p["status"]]
                for k in keys:
                    row += [csv_number(p["stats"][k][0]), csv_number(p["stats"][k][1])]
                w.writerow(row + [" ".join(c.id for c in p["cells"])])
    return out.getvalue()


def section(rep):
    """work_precision.png, .md and .csv, from the folders whose report block names work_precision
    (a folder without one would give a curve per solver of whatever it holds: not a study)."""
    folders = [f for f in rep.folders if f.report is not None and "work_precision" in f.report]
    if not folders:
        return
    scenes = build_work_precision([c for f in folders for c in f.cells])
    add_section(rep, "work_precision", "Work-precision",
                "Achieved density error (mean and per-step largest compression) against cost (wall seconds and "
                "pressure evaluations per simulated second), log-log, one curve per solver variant over its "
                "tolerances (WCSPH over its speed of sound); mean over seeds, X where a seed diverged. Numbers: "
                "[work_precision.md](work_precision.md), [work_precision.csv](work_precision.csv).",
                work_precision_markdown(scenes), work_precision_csv(scenes),
                lambda path: plot_work_precision(scenes, path))

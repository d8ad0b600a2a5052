"""The solver comparison: every solver of the results side by side per scene, over the time windows."""
import csv
import io

from .study import add_section, divergence_time, ordered, scenes_of, stats, variant_key, variant_text
from .tables import window_values
from .text import csv_number, fmt, fmt_ms, md_escape

# The per-window metrics of the table: (sample key, heading).
WINDOW_METRICS = (("density_error_avg", "mean compression (`density_error_avg`)"),
                  ("density_error_max", "per-step largest compression (`density_error_max`)"),
                  ("iterations_avg", "pressure iterations per step (`iterations_avg`)"))
# The whole run's numbers, one row per solver: (summary key, heading).
RUN_METRICS = (("steps", "steps"), ("dt_avg", "mean dt (s)"), ("fps", "fps"), ("wall_s", "wall s"),
               ("density_error_avg", "mean compression"), ("density_error_max", "largest compression"),
               ("iterations_avg", "iterations"), ("divergence_iterations_avg", "divergence iterations"),
               ("max_iterations_hit", "max_iterations stops"), ("splash_fraction_max", "splash fraction"))


def build_solvers(cells):
    """Scenes (scenario and configuration), each with its columns (a solver with its swept
    solver parameters, in the results' order, which is the registry's for "solver": "all"):
    [{key, label, dimension, fluid_particles, columns: [{label, cells, shown, shown_diverged}],
    windows: [(window, t_start, t_end)]}]."""
    out = []
    for key, label, cs in scenes_of(cells):
        by_variant = {}
        for c in cs:
            by_variant.setdefault(variant_key(c), []).append(c)
        columns = []
        for v in ordered(by_variant):
            vc = sorted(by_variant[v], key=lambda c: c.order)
            ran = [c for c in vc if c.result is not None]
            ok = [c for c in ran if c.ok]
            # The windows come from the runs that reached the end; where none did, from the
            # diverged runs up to their divergence (marked).
            shown = ok or [c for c in ran if c.status == "diverged"]
            columns.append({"label": variant_text(v), "solver": v[0], "cells": vc, "shown": shown,
                            "shown_diverged": not ok and bool(shown)})
        windows = {}
        for c in cs:
            for s in c.samples():
                if isinstance(s, dict) and isinstance(s.get("window"), int) and s["window"] not in windows:
                    windows[s["window"]] = (s.get("t_start"), s.get("t_end"))
        fluid = sorted({c.fluid_particles for c in cs if c.fluid_particles})
        out.append({"key": key, "label": label, "dimension": next((c.dimension for c in cs), None),
                    "fluid_particles": fluid, "columns": columns,
                    "windows": [(w, *windows[w]) for w in sorted(windows)]})
    return out


def window_stat(column, metric, window):
    return stats([window_values(c, metric).get(window, (None,))[0] for c in column["shown"]])


def run_stat(column, metric):
    return stats([c.summary(metric) for c in column["shown"]])


# Counts, shown whole (fmt's 4 digits would round 23,335 steps to 23340).
COUNT_METRICS = ("steps", "max_iterations_hit")


def fmt_run(metric, st):
    m, s, _ = st
    if metric in COUNT_METRICS and m is not None and s in (None, 0.0) and float(m).is_integer():
        return f"{int(m):,}"
    return fmt_ms(m, s)


def column_status(column):
    """'ok', or how many runs did not finish, each with its time and reason."""
    cells = column["cells"]
    bad = [c for c in cells if c.status != "ok"]
    if not bad:
        return "ok" if len(cells) == 1 else f"ok ({len(cells)}/{len(cells)})"
    parts = []
    for c in bad:
        t = divergence_time(c)
        text = c.status + ("" if t is None else f" at t = {t:.4g} s")
        if c.reason:
            text += f": {c.reason}"
        parts.append(text)
    return (f"{len(cells) - len(bad)}/{len(cells)} ok; " if len(cells) > 1 else "") + "; ".join(parts)


def solvers_markdown(scenes):
    lines = ["# Every solver side by side", "",
             "Per scene: each registered solver of the results at its parameters (the scene's time-step rule). "
             "Per time window: the mean over the window's measured steps of the mean compression "
             "max(ρ − ρ0, 0) / ρ0 over fluid particles, of the per-step largest compression, and of the pressure "
             "iterations per step; then the whole run's numbers. Mean ± sample standard deviation over the "
             "repeats (seeds) where there are several. A column marked † did not run to the end: its values are "
             "those of its runs up to the divergence (time and reason in the run table); – is no value.", ""]
    if not scenes:
        return "\n".join(lines + ["No results.", ""])
    for sc in scenes:
        fp = sc["fluid_particles"]
        parts = f" — {fp[0]:,} fluid particles" if len(fp) == 1 else (
            f" — {fp[0]:,}–{fp[-1]:,} fluid particles" if fp else "")
        dim = f", {sc['dimension']}D" if sc["dimension"] else ""
        lines += [f"## {md_escape(sc['label'])}{parts}{dim}", ""]
        heads = [md_escape(col["label"]) + (" †" if col["shown_diverged"] else "") for col in sc["columns"]]
        for metric, title in WINDOW_METRICS:
            lines += [f"### {title}", "", "| window | t (s) | " + " | ".join(heads) + " |",
                      "|---:|---|" + "---:|" * len(heads)]
            for w, t0, t1 in sc["windows"]:
                t = "–" if t0 is None else f"{t0:.4g}–{t1:.4g}"
                vals = [fmt_ms(*window_stat(col, metric, w)[:2]) for col in sc["columns"]]
                lines.append(f"| {w} | {t} | " + " | ".join(vals) + " |")
            lines.append("")
        lines += ["### the whole run", "",
                  "| solver | status | " + " | ".join(h for _, h in RUN_METRICS) + " |",
                  "|---|---|" + "---:|" * len(RUN_METRICS)]
        for col, head in zip(sc["columns"], heads):
            vals = [fmt_run(m, run_stat(col, m)) for m, _ in RUN_METRICS]
            lines.append(f"| {head} | {md_escape(column_status(col))} | " + " | ".join(vals) + " |")
        lines.append("")
    return "\n".join(lines)


def solvers_csv(scenes):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["scenario", "scene", "solver", "column", "window", "t_start", "t_end", "metric", "mean", "std", "n",
                "status", "cells"])
    for sc in scenes:
        for col in sc["columns"]:
            ids = " ".join(c.id for c in col["shown"])
            status = column_status(col)
            for metric, _ in WINDOW_METRICS:
                for win, t0, t1 in sc["windows"]:
                    m, s, n = window_stat(col, metric, win)
                    w.writerow([sc["key"][0], sc["label"], col["solver"], col["label"], win, csv_number(t0),
                                csv_number(t1), metric, csv_number(m), csv_number(s), n, status, ids])
            for metric, _ in RUN_METRICS:
                m, s, n = run_stat(col, metric)
                w.writerow([sc["key"][0], sc["label"], col["solver"], col["label"], "run", "", "", metric,
                            csv_number(m), csv_number(s), n, status, ids])
    return out.getvalue()


def section(rep):
    """solvers.md and solvers.csv, from the folders that want the `solvers` table."""
    if not rep.wanted("solvers"):
        return
    # A folder without a report block wants every item; the comparison is only drawn where
    # there is more than one solver.
    cells = [c for c in rep.cells_for("solvers")]
    scenes = [s for s in build_solvers(cells) if len(s["columns"]) > 1 or any(
        f.report is not None and "solvers" in f.report for f in rep.folders)]
    if not scenes:
        return
    add_section(rep, "solvers", "Every solver side by side",
                "Files: [solvers.md](solvers.md), [solvers.csv](solvers.csv). " + fmt_summary(scenes),
                solvers_markdown(scenes), solvers_csv(scenes))


def fmt_summary(scenes):
    """One sentence per scene: the smallest mean compression and the highest fps among the solvers
    that ran to the end."""
    parts = []
    for sc in scenes:
        done = [(col, run_stat(col, "density_error_avg")[0], run_stat(col, "fps")[0])
                for col in sc["columns"] if not col["shown_diverged"] and col["shown"]]
        err = [d for d in done if d[1] is not None]
        fps = [d for d in done if d[2] is not None]
        if not err:
            continue
        best = min(err, key=lambda d: d[1])
        fast = max(fps, key=lambda d: d[2]) if fps else None
        text = f"{sc['label']}: smallest mean compression {best[0]['label']} ({fmt(best[1])})"
        if fast:
            text += f", highest fps {fast[0]['label']} ({fmt(fast[2])})"
        parts.append(text + ".")
    return " ".join(parts)

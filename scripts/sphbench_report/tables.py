"""Tables 1 and 2: fps and density error per time window, classic against improved PCISPH."""
import csv
import io
import math

from .figures import FIGURES, plot_table
from .load import config_label, number, varying_keys
from .text import csv_number, fmt, fmt_ms, md_escape, mean_std

# The paper's values (DESIGN.md section 1): only the ranges over the nine time points are known.
PAPER = {
    "table1": {"classic": (45.5, 59.2), "improved": (45.2, 52.2)},
    "table2": {"classic": (0.0038, 0.0158), "improved": (0.0034, 0.0068)},
}


def window_measured(cell):
    """Measured steps per window number, when the result tells (a window's 'measured_steps',
    or a complete series, stride 1); {} when it does not."""
    samples = cell.samples()
    counts = {}
    if samples and all(isinstance(s, dict) and "measured_steps" in s for s in samples):
        return {s.get("window"): s.get("measured_steps") for s in samples}
    r = cell.result or {}
    series = r.get("series") or {}
    t = series.get("t")
    end = number(((r.get("run") or {}).get("time") or {}).get("end"))
    measured = number((r.get("summary") or {}).get("measured_steps"))
    if series.get("stride") != 1 or not isinstance(t, list) or end is None or end <= 0 or measured != len(t):
        return {}
    n = len(samples)
    for s in samples:
        counts[s.get("window")] = 0
    for ts in t:
        if number(ts) is None:
            return {}
        k = min(n - 1, int(math.floor(ts / end * n)))  # the driver's rule (benchmarks/driver.cpp)
        counts[k + 1] = counts.get(k + 1, 0) + 1
    return counts


def window_values(cell, metric):
    """{window: value} of a cell's samples; windows without steps (or without measured steps,
    for a density metric) are left out: the result file writes 0 there."""
    measured = window_measured(cell) if metric != "fps" else {}
    out = {}
    for s in cell.samples():
        if not isinstance(s, dict):
            continue
        w = s.get("window")
        v = number(s.get(metric))
        if not isinstance(w, int) or v is None or not s.get("steps"):
            continue
        if measured and measured.get(w) == 0:
            continue
        out[w] = (v, number(s.get("t_start")), number(s.get("t_end")))
    return out


def build_table(cells, metric):
    """Groups of the table: [{config, label, windows: [{window, t_start, t_end, classic: (m, s,
    n, ids), improved: ...}], excluded: [cells not ok]}]."""
    groups = {}
    for c in sorted(cells, key=lambda c: c.order):
        if c.variant is None:
            continue
        g = groups.setdefault(c.config, {"config": c.config, "classic": [], "improved": [], "excluded": []})
        (g[c.variant] if c.ok else g["excluded"]).append(c)
    # Groups where nothing finished are left out: their cells are in report.md's failures.
    groups = {k: g for k, g in groups.items() if g["classic"] or g["improved"]}
    varying = varying_keys(groups.keys())
    out = []
    for g in groups.values():
        values = {v: [(c, window_values(c, metric)) for c in g[v]] for v in ("classic", "improved")}
        # Every window of the runs, also those without a value (shown as '–').
        windows = sorted({s.get("window") for v in ("classic", "improved") for c in g[v] for s in c.samples()
                          if isinstance(s, dict) and isinstance(s.get("window"), int)})
        rows = []
        for w in windows:
            row = {"window": w, "t_start": None, "t_end": None}
            for v in ("classic", "improved"):
                got = [wv[w][0] for _, wv in values[v] if w in wv]
                m, s, n = mean_std(got)
                row[v] = (m, s, n, [c.id for c in g[v]])
                for c in g[v]:
                    for smp in c.samples():
                        if isinstance(smp, dict) and smp.get("window") == w and row["t_start"] is None:
                            row["t_start"], row["t_end"] = number(smp.get("t_start")), number(smp.get("t_end"))
            rows.append(row)
        particles = sorted({c.fluid_particles for v in ("classic", "improved") for c in g[v] if c.fluid_particles})
        out.append({"config": g["config"], "label": config_label(g["config"], varying), "windows": rows,
                    "excluded": g["excluded"], "fluid_particles": particles,
                    "dimension": next((c.dimension for v in ("classic", "improved") for c in g[v]), None),
                    "cells": {v: [c.id for c in g[v]] for v in ("classic", "improved")}})
    return out


TABLE_INFO = {
    "table1": {"metric": "fps", "title": "Table 1: frame rate (fps) per time window",
               "what": "solver steps per wall second in each time window (measurement and output excluded)",
               "paper": "Paper (Niu, Lin, Li 2024, Table 1; 8,000-particle 3D splash; Taichi on one NVIDIA GPU, "
                        "Windows): classic 45.5–59.2 fps, improved 45.2–52.2 fps over the nine time points. "
                        "Only these ranges are known here, not the per-window values. GPU frame rates are not "
                        "comparable with these CPU ones: compare the ratio improved / classic instead (the paper "
                        "claims a cost of a few percent).",
               "digits": 4},
    "table2": {"metric": "density_error_avg", "title": "Table 2: density error per time window",
               "what": "mean over the window's measured steps of the mean compression max(ρ − ρ0, 0) / ρ0 "
                       "over fluid particles (`density_error_avg`)",
               "paper": "Paper (Niu, Lin, Li 2024, Table 2; 8,000-particle 3D splash; Taichi on one NVIDIA GPU): "
                        "corrected density error classic 0.0038–0.0158, improved 0.0034–0.0068 over the nine time "
                        "points. Only these ranges are known here, not the per-window values; the paper's "
                        "definition of the error may differ from sphbench's. Claim: the improved term roughly "
                        "halves the density error.",
               "digits": 4},
}


def table_markdown(name, groups):
    info = TABLE_INFO[name]
    d = info["digits"]
    lines = [f"# {info['title']}", "",
             f"Each cell: {info['what']}; mean ± sample standard deviation over the repeats (seeds) of the "
             "configuration (± 0: they agree to rounding), n runs (n is shown where there are several). "
             "Classic = `pcisph`; improved = "
             "`pcisph_splash` with `error_term = max` (accumulating pressure update). Cells that diverged or "
             "failed are left out and listed under their table; – is no value (no step, or no measured step, in that "
             "window). The CSV file has the same numbers at full precision.", "", info["paper"], ""]
    if not groups:
        lines += ["No cell of classic `pcisph` or improved `pcisph_splash` (error_term max) finished with status "
                  "`ok`: nothing to tabulate (report.md lists the cells that did not finish).", ""]
        return "\n".join(lines)
    paper = PAPER[name]
    for g in groups:
        fp = g["fluid_particles"]
        parts = ""
        if fp:
            parts = f" — {fp[0]:,} fluid particles" if len(fp) == 1 else f" — {fp[0]:,}–{fp[-1]:,} fluid particles"
        dim = f", {g['dimension']}D" if g["dimension"] else ""
        lines += [f"## {md_escape(g['label'])}{parts}{dim}", ""]
        ns = {v: {r[v][2] for r in g["windows"] if r[v][2]} for v in ("classic", "improved")}
        uniform = {v: len(ns[v]) == 1 for v in ns}
        head = {v: "" if not uniform[v] or ns[v] == {1} else f", n = {next(iter(ns[v]))}" for v in ns}
        lines += [f"| window | t (s) | classic (`pcisph`{head['classic']}) | improved (`pcisph_splash`, max"
                  f"{head['improved']}) | improved / classic |",
                  "|---:|---|---:|---:|---:|"]
        means = {"classic": [], "improved": []}
        for r in g["windows"]:
            cols = []
            for v in ("classic", "improved"):
                m, s, n, _ = r[v]
                cols.append(fmt_ms(m, s, d) + (f" (n={n})" if n > 1 and not uniform[v] else ""))
                if m is not None:
                    means[v].append(m)
            mc, mi = r["classic"][0], r["improved"][0]
            ratio = fmt(mi / mc, 3) if mc and mi is not None else "–"
            t = "–" if r["t_start"] is None else f"{r['t_start']:.4g}–{r['t_end']:.4g}"
            lines.append(f"| {r['window']} | {t} | {cols[0]} | {cols[1]} | {ratio} |")
        rng = [f"{fmt(min(means[v]), d)}–{fmt(max(means[v]), d)}" if means[v] else "–" for v in ("classic", "improved")]
        lines.append(f"| range | | {rng[0]} | {rng[1]} | |")
        lines.append(f"| paper's range | | {paper['classic'][0]}–{paper['classic'][1]} | "
                     f"{paper['improved'][0]}–{paper['improved'][1]} | |")
        lines.append("")
        if g["excluded"]:
            lines.append("Left out: " + "; ".join(f"`{c.id}` ({c.status}{': ' + md_escape(c.reason) if c.reason else ''})"
                                                  for c in g["excluded"]))
            lines.append("")
    return "\n".join(lines)


def table_csv(groups):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["scenario", "group", "window", "t_start", "t_end", "classic_mean", "classic_std", "classic_n",
                "improved_mean", "improved_std", "improved_n", "improved_over_classic", "classic_cells",
                "improved_cells"])
    for g in groups:
        for r in g["windows"]:
            mc, sc, nc, idc = r["classic"]
            mi, si, ni, idi = r["improved"]
            ratio = mi / mc if mc and mi is not None else None
            w.writerow([g["config"][0], g["label"], r["window"], csv_number(r["t_start"]), csv_number(r["t_end"]),
                        csv_number(mc), csv_number(sc), nc, csv_number(mi), csv_number(si), ni, csv_number(ratio),
                        " ".join(idc), " ".join(idi)])
    return out.getvalue()


# The table's summary line in report.md.
TABLE_INTRO = {
    "table1": "Frame rate of classic and improved PCISPH in each of the run's time windows, as in the paper's Table 1.",
    "table2": "Mean density error (compression) of classic and improved PCISPH in each time window, as in the "
              "paper's Table 2.",
}


def section(rep):
    """Tables 1 and 2 (table*.md, table*.csv) and their figures 3 and 4, for the folders that want them."""
    md = rep.md
    for name, fig in (("table1", "figure3"), ("table2", "figure4")):
        if not (rep.wanted(name) or rep.wanted(fig)):
            continue
        cells = rep.cells_for(name) if rep.wanted(name) else rep.cells_for(fig)
        groups = build_table(cells, TABLE_INFO[name]["metric"])
        if rep.wanted(name):
            text = table_markdown(name, groups)
            rep.write(name + ".md", text + "\n")
            rep.write(name + ".csv", table_csv(groups))
            md += [f"## {TABLE_INFO[name]['title']}", "",
                   f"Files: [{name}.md]({name}.md), [{name}.csv]({name}.csv). " + TABLE_INTRO[name], ""]
            body = text.split("\n")
            md += ["#" + l if l.startswith("## ") else l for l in body[2:]]  # nest the groups one level down
            md.append("")
        if rep.wanted(fig):
            if groups:
                plot_table(fig, groups, rep.path(fig + ".png"))
                rep.written.append(fig + ".png")
                md += [f"## Figure {fig[-1]}", "", f"![{fig}]({fig}.png)", "", FIGURES[fig]["caption"], ""]
            else:
                rep.skipped.append(f"{fig}: no classic or improved cell finished with status ok")

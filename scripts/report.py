#!/usr/bin/python3
"""Turns sphbench matrix results into the paper's tables and figures.

    /usr/bin/python3 scripts/report.py DIR [DIR2 ...] [--out OUTDIR]

Each DIR is the out-dir of `sphbench matrix` (an index `matrix.json`, schema
sphbench.matrix_index/1, and one result `<cell id>.json`, schema sphbench.result/1, per cell),
or a folder of `sphbench run` results without an index. Writes into OUTDIR (default
DIR/report, DIR the first folder):

    table1.md, table1.csv    fps per time window, classic `pcisph` vs improved `pcisph_splash`
                             (error_term max), mean +- std over repeats, per scenario
    table2.md, table2.csv    the same for density_error_avg
    figure3.png, figure4.png line plots of the two tables over the windows
    snapshots_*.png          side-by-side particle snapshots coloured by speed (figures 1-2)
    ablation.png/.md/.csv    density error and fps per error term and particle count
    validation.md/.csv, validation_front.png, validation_hydrostatic.png
                             the Martin & Moyce (1952) dam break and the hydrostatic tank
                             (cells of dam_break_mm* and hydrostatic* scenarios, compared by
                             scripts/validate_front.py) from folders without a report block
                             or with one that names nothing (scenarios/matrices/validation*.json)
    report.md                all of the above, the cells that did not finish, the context

A matrix index with a "report" block feeds only the tables and plots it names; a folder
without one feeds all. Reads only result files: it never runs a simulation. Checks the schema
string of every file it reads and ignores keys it does not know. Exit status 0 on success,
2 on bad input (a missing folder, no results, another schema version, malformed JSON), with
one line on standard error.

Needs Debian's python3-numpy and python3-matplotlib (imported only for the figures).
"""
import argparse
import csv
import io
import json
import math
import os
import re
import sys

RESULT_SCHEMA = "sphbench.result/1"
INDEX_SCHEMA = "sphbench.matrix_index/1"
INDEX_FILE = "matrix.json"

# Report items a matrix can ask for (its "report" block).
TABLES = ("table1", "table2")
PLOTS = ("figure3", "figure4", "snapshots", "ablation")

# Parameters of pcisph_splash that make a variant rather than a configuration.
VARIANT_PARAMETERS = ("error_term", "pressure_update")
# Cell parameters that are not part of a cell's configuration (they tell repeats apart).
REPEAT_PARAMETERS = ("repeat", "repeats", "seed")

# The paper's values (DESIGN.md section 1): only the ranges over the nine time points are known.
PAPER = {
    "table1": {"classic": (45.5, 59.2), "improved": (45.2, 52.2)},
    "table2": {"classic": (0.0038, 0.0158), "improved": (0.0034, 0.0068)},
}


class InputError(Exception):
    """Bad input: main prints it as one line and exits with status 2."""


def warn(message):
    print(f"{os.path.basename(sys.argv[0]) or 'report.py'}: warning: {message}", file=sys.stderr)


def load_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    except (ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid JSON: {e}")


def schema_of(doc):
    return doc.get("schema") if isinstance(doc, dict) else None


# ----------------------------------------------------------------------------------------------
# Loading

class Cell:
    """One cell of a matrix: its index entry and, when it ran, its result."""

    def __init__(self, folder, entry, result, path):
        self.folder = folder
        self.entry = entry
        self.result = result  # None when the cell has no result file
        self.path = path  # the result file
        run = (result or {}).get("run") or {}
        self.id = str(entry.get("id"))
        self.index = entry.get("index", 0)
        self.scenario = str(((run.get("scenario") or {}).get("name")) or entry.get("scenario") or "?")
        self.solver = str(run.get("solver") or entry.get("solver") or "?")
        self.dimension = run.get("dimension", entry.get("dimension"))
        self.repeat = entry.get("repeat")
        self.seed = run.get("seed", entry.get("seed"))
        context = (result or {}).get("context") or {}
        self.threads = entry.get("threads", context.get("threads"))
        self.parameters = dict(entry.get("parameters") or {})
        if result is not None:
            self.status = str(result.get("status", "?"))
            self.reason = result.get("reason", "")
        else:
            self.status = "missing" if entry.get("status") in (None, "ok", "diverged", "missing") else str(entry.get("status"))
            self.reason = entry.get("reason", "") or ("no result file" if self.status == "missing" else "")
        # Resolved solver parameters: the result's, else the matrix axes for this solver.
        self.solver_parameters = dict(run.get("parameters") or {})
        prefix = "solver." + self.solver + "."
        for k, v in self.parameters.items():
            if k.startswith(prefix):
                self.solver_parameters.setdefault(k[len(prefix):], v)
        self.variant = variant_of(self.solver, self.solver_parameters)
        self.config = config_of(self)
        self.fluid_particles = run.get("fluid_particles")

    @property
    def ok(self):
        return self.status == "ok" and self.result is not None

    def summary(self, key):
        return number((self.result or {}).get("summary", {}).get(key))

    def samples(self):
        s = (self.result or {}).get("samples")
        return s if isinstance(s, list) else []

    def particles(self):
        """The cell's particle count: the matrix's particles axis, else the fluid count."""
        p = self.parameters.get("particles")
        return p if isinstance(p, (int, float)) else self.fluid_particles


def number(v):
    """v as a float when it is a finite number, else None (null, missing, text)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def variant_of(solver, params):
    """'classic', 'improved' or None (any other solver or pcisph_splash setting)."""
    if solver == "pcisph":
        return "classic"
    if (solver == "pcisph_splash" and params.get("error_term", "max") == "max"
            and params.get("pressure_update", "accumulate") == "accumulate"):
        return "improved"
    return None


def variant_label(cell):
    if cell.solver == "pcisph":
        return "pcisph (classic)"
    if cell.solver == "pcisph_splash":
        term = cell.solver_parameters.get("error_term", "max")
        text = f"pcisph_splash {term}"
        update = cell.solver_parameters.get("pressure_update", "accumulate")
        if update != "accumulate":
            text += f", {update}"
        if cell.variant == "improved":
            text += " (improved)"
        return text
    return cell.solver


def config_of(cell):
    """What a cell shares with its repeats and with the other solvers of its table row: the
    scenario, the thread count and every axis value except the solver, the variant parameters
    and the repeat. A solver parameter `solver.<s>.<p>` of the cell's own solver counts as
    `solver.*.<p>`, so that e.g. a tolerance axis set for both PCISPH solvers pairs them."""
    items = {}
    prefix = "solver." + cell.solver + "."
    for k, v in cell.parameters.items():
        if k in ("solver",) + REPEAT_PARAMETERS:
            continue
        if k.startswith("solver."):
            if not k.startswith(prefix):
                continue
            p = k[len(prefix):]
            if p in VARIANT_PARAMETERS:
                continue
            k = "solver.*." + p
        items[k] = v
    if "threads" not in items and cell.threads is not None:
        items["threads"] = cell.threads
    return (cell.scenario, tuple(sorted((k, json.dumps(v, sort_keys=True)) for k, v in items.items())))


class Folder:
    def __init__(self, path, index, cells):
        self.path = path
        self.index = index  # the matrix index, or None for a folder of plain results
        self.cells = cells
        report = (index or {}).get("report")
        self.report = None
        if isinstance(report, dict):
            names = [n for key in ("tables", "plots") for n in (report.get(key) or []) if isinstance(n, str)]
            for n in names:
                if n not in TABLES + PLOTS:
                    warn(f"{os.path.join(path, INDEX_FILE)}: unknown report item '{n}' ignored")
            self.report = set(names)

    def wants(self, item):
        return self.report is None or item in self.report

    def name(self):
        return str((self.index or {}).get("name") or os.path.basename(os.path.normpath(self.path)))


def read_result(path, folder):
    doc = load_json(path)
    schema = schema_of(doc)
    if schema != RESULT_SCHEMA:
        if isinstance(schema, str) and schema.startswith("sphbench.result/"):
            raise InputError(f"{folder} has results of schema {schema}, this report reads {RESULT_SCHEMA} ({path})")
        raise InputError(f"{path}: not a sphbench result: schema {json.dumps(schema)}, expected \"{RESULT_SCHEMA}\"")
    for key, kind, name in (("status", str, "a string"), ("run", dict, "an object"), ("summary", dict, "an object"),
                            ("samples", list, "an array")):
        if not isinstance(doc.get(key), kind):
            raise InputError(f"{path}: /{key}: expected {name}")
    for key, kind, name in (("context", dict, "an object"), ("series", dict, "an object"),
                            ("snapshots", list, "an array")):
        if key in doc and not isinstance(doc[key], kind):
            raise InputError(f"{path}: /{key}: expected {name}")
    return doc


def load_folder(path):
    """Reads one result folder; raises InputError on anything a report cannot use."""
    if not os.path.isdir(path):
        raise InputError(f"{path}: no such folder")
    index_path = os.path.join(path, INDEX_FILE)
    if os.path.isfile(index_path):
        index = load_json(index_path)
        schema = schema_of(index)
        if schema != INDEX_SCHEMA:
            if isinstance(schema, str) and schema.startswith("sphbench.matrix_index/"):
                raise InputError(f"{path} has a matrix index of schema {schema}, this report reads {INDEX_SCHEMA}")
            raise InputError(f"{index_path}: not a matrix index: schema {json.dumps(schema)}, expected \"{INDEX_SCHEMA}\"")
        entries = index.get("cells")
        if not isinstance(entries, list):
            raise InputError(f"{index_path}: /cells: expected an array of cells")
        cells, lost = [], []
        for k, e in enumerate(entries):
            if not isinstance(e, dict) or not isinstance(e.get("id"), str):
                raise InputError(f"{index_path}: /cells/{k}: expected an object with a string id")
            file = e.get("file") if isinstance(e.get("file"), str) else e["id"] + ".json"
            rpath = os.path.join(path, file)
            result = read_result(rpath, path) if os.path.isfile(rpath) else None
            if result is None and e.get("status") in ("ok", "diverged"):
                lost.append(file)
            cells.append(Cell(path, e, result, rpath))
        if not any(c.result is not None for c in cells):
            raise InputError(f"no results in {path} ({INDEX_FILE} lists {len(cells)} cells, none has a result file)")
        if lost:
            warn(f"{path}: {len(lost)} cells that {INDEX_FILE} lists as finished have no result file "
                 f"({lost[0]}{', ...' if len(lost) > 1 else ''}); they count as missing")
        return Folder(path, index, cells)
    # No index: every result file in the folder is a cell of its own.
    cells = []
    for name in sorted(os.listdir(path)):
        full = os.path.join(path, name)
        if not name.endswith(".json") or not os.path.isfile(full):
            continue
        doc = load_json(full)
        schema = schema_of(doc)
        if not (isinstance(schema, str) and schema.startswith("sphbench.result/")):
            continue
        doc = read_result(full, path)
        run = doc.get("run") or {}
        solver = str(run.get("solver", "?"))
        params = {"solver": solver}
        for k, v in (run.get("parameters") or {}).items():
            if k in VARIANT_PARAMETERS:
                params["solver." + solver + "." + k] = v
        entry = {"id": name[:-5], "index": len(cells), "solver": solver, "parameters": params,
                 "file": name, "status": doc.get("status")}
        cells.append(Cell(path, entry, doc, full))
    if not cells:
        raise InputError(f"no results in {path} (no {INDEX_FILE} and no {RESULT_SCHEMA} files)")
    return Folder(path, None, cells)


def load_folders(paths):
    """Reads every folder. A cell id found in several folders is taken once: from the first
    folder that has its result (shards of one matrix list each other's cells as missing)."""
    folders = [load_folder(p) for p in paths]
    chosen, twice = {}, []
    for f in folders:
        for c in f.cells:
            first = chosen.get(c.id)
            if first is None or (first.result is None and c.result is not None):
                chosen[c.id] = c
            elif c.result is not None:
                twice.append((c.id, first.folder, c.folder))
    if twice:
        cid, a, b = twice[0]
        warn(f"{len(twice)} cells have results in two folders (e.g. {cid} in {a} and {b}); "
             "each is taken from the first folder given")
    order = 0
    for f in folders:
        f.cells = [c for c in f.cells if chosen[c.id] is c]
        for c in sorted(f.cells, key=lambda c: c.index if isinstance(c.index, int) else 0):
            c.order = order  # the order of the cells in tables and figures: folder, then index
            order += 1
    return folders


# ----------------------------------------------------------------------------------------------
# Statistics and formatting

def mean_std(values):
    """(mean, sample standard deviation or None, n) of a list of floats."""
    n = len(values)
    if n == 0:
        return None, None, 0
    if n == 1:
        return values[0], None, 1
    m = math.fsum(values) / n
    s = math.sqrt(math.fsum((v - m) ** 2 for v in values) / (n - 1))
    return m, s, n


def fmt(v, digits=4):
    """v rounded to `digits` significant digits, without an exponent between 1e-4 and 1e6."""
    if v is None:
        return "–"
    if v == 0:
        return "0"
    if not (1e-4 <= abs(v) < 1e6):
        return format(v, f".{digits}g")
    decimals = digits - 1 - math.floor(math.log10(abs(v)))
    r = round(v, decimals)
    return f"{r:.{decimals}f}" if decimals > 0 else str(int(r))


def fmt_ms(m, s, digits=4):
    if m is None:
        return "–"
    return fmt(m, digits) + ("" if s is None else " ± " + fmt(s, 2))


def csv_number(v):
    return "" if v is None else repr(float(v))


def md_escape(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def slug(text):
    s = re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")
    return s[:80] or "cells"


def config_label(config, varying):
    """The scenario and the configuration values that vary between its groups."""
    scenario, items = config
    keys = varying.get(scenario, set())
    parts = [f"{k}={json.loads(v)}" for k, v in items if k in keys]
    return scenario + ("" if not parts else " · " + ", ".join(parts))


def varying_keys(configs):
    """{scenario: configuration keys whose value differs between its configurations}."""
    by_scenario = {}
    for scenario, items in configs:
        by_scenario.setdefault(scenario, []).append(dict(items))
    varying = {}
    for scenario, dicts in by_scenario.items():
        keys = set().union(*dicts)
        varying[scenario] = {k for k in keys if len({d.get(k) for d in dicts}) > 1}
    return varying


# ----------------------------------------------------------------------------------------------
# Tables 1 and 2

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
             "configuration, n runs (n is shown where there are several). Classic = `pcisph`; improved = "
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


# ----------------------------------------------------------------------------------------------
# Figures

def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def grid(n):
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def plot_table(name, groups, path):
    plt = pyplot()
    metric = TABLE_INFO[name]["metric"]
    rows, cols = grid(max(len(groups), 1))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    styles = {"classic": ("classic (pcisph)", "tab:blue", "o"), "improved": ("improved (pcisph_splash, max)", "tab:red", "s")}
    for k, ax in enumerate(axes.flat):
        if k >= len(groups):
            ax.set_visible(False)
            continue
        g = groups[k]
        for v, (label, colour, marker) in styles.items():
            pts = [(r["window"], r[v][0], r[v][1] or 0.0) for r in g["windows"] if r[v][0] is not None]
            if not pts:
                continue
            x, y, e = zip(*pts)
            ax.errorbar(x, y, yerr=e, label=label, color=colour, marker=marker, capsize=3, linewidth=1.5)
        ax.set_title(g["label"], fontsize=9)
        ax.set_xlabel("time window")
        ax.set_ylabel("fps (steps / wall s)" if metric == "fps" else "density error (mean compression)")
        ws = [r["window"] for r in g["windows"]]
        if ws:
            ax.set_xticks(ws)
        ax.grid(alpha=0.3)
    if not groups:
        axes[0][0].text(0.5, 0.5, "no classic / improved cells", ha="center", va="center")
    fig.suptitle(("Figure 3: frame rate per window" if name == "table1" else "Figure 4: density error per window")
                 + " (error bars: std over repeats)", fontsize=11)
    # One legend below the panels: inside, it covered points and error bars.
    handles, labels = {}, []
    for ax in axes.flat:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in handles:
                handles[l] = h
                labels.append(l)
    if labels:
        below_legend(fig, [handles[l] for l in labels], labels)
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def read_vtk(path):
    """Positions (n x 3) and velocities (n x 3) of a legacy ASCII VTK polydata file as
    common/vtk.cpp writes it (POINTS, VERTICES, POINT_DATA with VECTORS and SCALARS)."""
    import numpy as np
    with open(path, encoding="ascii") as f:
        head = [f.readline() for _ in range(3)]
        tokens = f.read().split()
    if not head[0].startswith("# vtk DataFile") or head[2].strip() != "ASCII":
        raise ValueError("not a legacy ASCII VTK file")
    pos = vel = None
    i, n = 0, None
    try:
        while i < len(tokens):
            t = tokens[i].upper()
            if t == "POINTS":
                n = int(tokens[i + 1])
                pos = np.array(tokens[i + 3:i + 3 + 3 * n], dtype=float).reshape(n, 3)
                i += 3 + 3 * n
            elif t in ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"):
                i += 3 + int(tokens[i + 2])
            elif t == "VECTORS":
                data = np.array(tokens[i + 3:i + 3 + 3 * n], dtype=float).reshape(n, 3)
                if tokens[i + 1] == "velocity":
                    vel = data
                i += 3 + 3 * n
            elif t == "SCALARS":
                i += 3
                if tokens[i].upper() != "LOOKUP_TABLE":
                    comps = int(tokens[i])
                    i += 1
                else:
                    comps = 1
                i += 2 + comps * n
            else:  # DATASET, POINT_DATA, CELL_DATA and their counts
                i += 1
    except (IndexError, ValueError) as e:
        raise ValueError(f"malformed VTK file ({e})")
    if pos is None:
        raise ValueError("no POINTS")
    if vel is None:
        vel = np.zeros_like(pos)
    return pos, vel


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
                pos, vel = read_vtk(f)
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
    dpi = 100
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
            mappable = ax.scatter(pos[:, 0], pos[:, 1], c=speed, s=1.0, cmap="viridis", vmin=0.0, vmax=vmax,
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
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return problems, True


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
    colour = {l: f"C{k % 10}" for k, l in enumerate(labels)}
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
    fig.savefig(path, dpi=110)
    plt.close(fig)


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


# ----------------------------------------------------------------------------------------------
# Validation: the Martin & Moyce (1952) dam break and the hydrostatic tank, through
# scripts/validate_front.py's comparison (imported, not copied)

VALIDATION_PREFIXES = ("dam_break_mm", "hydrostatic")
SOLVER_ORDER = {"wcsph": 0, "pcisph": 1, "pcisph_splash": 2}


def validate_front_module():
    here = os.path.dirname(os.path.abspath(__file__))
    if here not in sys.path:
        sys.path.insert(0, here)
    import validate_front
    return validate_front


def feeds_validation(folder):
    """The validation section cannot be named in a matrix's report block (sphbench's matrix
    loader knows only the tables and plots above): a folder feeds it when it has no report
    block or one that names nothing, as scenarios/matrices/validation*.json have."""
    return folder.report is None or not folder.report


def is_validation_cell(cell):
    return cell.scenario.startswith(VALIDATION_PREFIXES)


def build_validation(cells):
    """{'front': [rows], 'hydrostatic': [rows], 'skipped': [(cell, reason)]}: one row per ok cell
    of a dam_break_mm* or hydrostatic* scenario, with validate_front's comparison of its result."""
    vf = validate_front_module()
    table = vf.load_table(vf.DEFAULT_DATA)
    out = {"front": [], "hydrostatic": [], "skipped": [], "shift": vf.SHIFT, "table": table,
           "last_fraction": vf.LAST_FRACTION}
    for c in sorted(cells, key=lambda c: c.order):
        if not c.ok:
            continue  # listed under "Cells that did not finish"
        try:
            kind, comp = vf.analyse(c.path, c.result, table)
            row = {"cell": c, "comparison": comp, "label": variant_label(c)}
            if kind == "front":
                row["resolution"] = comp["particles_across"]
                _, row["T"], row["Z"] = vf.front_curve(c.result)
            else:
                row["resolution"] = comp["H"] / comp["spacing"]
            out[kind].append(row)
        except vf.Skip as e:
            out["skipped"].append((c, str(e)))
        except (KeyError, TypeError, IndexError, ValueError, ZeroDivisionError) as e:
            out["skipped"].append((c, f"unexpected result layout ({type(e).__name__}: {e})"))
    for kind in ("front", "hydrostatic"):
        out[kind].sort(key=lambda r: (r["cell"].scenario, SOLVER_ORDER.get(r["cell"].solver, 9), r["label"],
                                      r["resolution"], r["cell"].order))
    return out


def _pct(v, digits=2):
    return "–" if v is None else f"{100 * v:+.{digits}f}%"


def _rms_pct(v):
    return "–" if v is None else f"{100 * v:.2f}%"


def validation_markdown(v):
    shift = v["shift"]
    lines = []
    if v["front"]:
        n = len(v["table"])
        lines += [f"Dam break against Martin & Moyce (1952), Table 2 ({n} points, T = {v['table'][0][0]:g}–"
                  f"{v['table'][-1][0]:g}): relative deviation (Z_sim − Z_exp) / Z_exp of the front Z = x_front / a "
                  f"(the fluid's edge: outermost centre + dx/2), Z_sim interpolated linearly at the table's T; RMS "
                  f"and the largest (signed, at T) over the points; with T as is, and shifted by +{shift} (Z_sim read "
                  f"at T − {shift}: the experiment's release lag). `scripts/validate_front.py` computes them.", "",
                  "| scenario | solver | a/dx | RMS | largest (at T) | "
                  f"RMS, T + {shift} | largest, T + {shift} (at T) | cell |",
                  "|---|---|---:|---:|---:|---:|---:|---|"]
        for r in v["front"]:
            c, u, s = r["comparison"], r["comparison"]["unshifted"], r["comparison"]["shifted"]
            uu = [_rms_pct(u["rms"]), f"{_pct(u['max_signed'])} ({u['max_at_T']:g})"] if u else ["–", "–"]
            lines.append(f"| {md_escape(c['scenario'])} | {md_escape(r['label'])} | {r['resolution']:.0f} | "
                         f"{uu[0]} | {uu[1]} | {_rms_pct(s['rms'])} | {_pct(s['max_signed'])} ({s['max_at_T']:g}) | "
                         f"`{md_escape(r['cell'].id)}` |")
        lines.append("")
    if v["hydrostatic"]:
        frac = "fifth" if v["last_fraction"] == 0.2 else f"{v['last_fraction']:g}"
        lines += [f"Hydrostatic tank: each probe's pressure averaged over the last {frac} of the run "
                  "against ρ0 g (H − y); RMS and largest relative error over the probes; bottom: the lowest probe "
                  "(the mean of a line of probes at the lowest height) against ρ0 g (H − y) there; floor: the "
                  "probes' least-squares line extrapolated to y = 0 against ρ0 g H.", "",
                  "| scenario | solver | rows (H/dx) | probes | RMS | largest (at y, m) | bottom (y, m) | floor | cell |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---|"]
        for r in v["hydrostatic"]:
            c = r["comparison"]
            fl = c["floor"]["rel_error"] if c["floor"] else None
            big = max((q for q in c["probes"] if q["rel_error"] is not None), key=lambda q: abs(q["rel_error"]))
            lines.append(f"| {md_escape(c['scenario'])} | {md_escape(r['label'])} | {r['resolution']:.0f} | "
                         f"{len(c['probes'])} | {_rms_pct(c['rms'])} | {_pct(big['rel_error'])} ({c['max_at_y']:.4g}) | "
                         f"{_pct(c['bottom']['rel_error'])} ({c['bottom']['y']:.4g}) | {_pct(fl)} | "
                         f"`{md_escape(r['cell'].id)}` |")
        lines.append("")
    if v["skipped"]:
        lines += ["Not compared: " + "; ".join(f"`{md_escape(c.id)}` ({md_escape(why)})" for c, why in v["skipped"]), ""]
    return "\n".join(lines)


VALIDATION_CSV_HEAD = ["kind", "scenario", "solver", "label", "dimension", "resolution", "spacing", "fluid_particles",
                       "rms", "max_signed", "max_at", "rms_shifted", "max_signed_shifted", "max_at_shifted",
                       "bottom_rel_error", "bottom_y", "floor_rel_error", "cell"]


def validation_csv(v):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(VALIDATION_CSV_HEAD)
    for r in v["front"]:
        c, u, s = r["comparison"], r["comparison"]["unshifted"], r["comparison"]["shifted"]
        w.writerow(["front", c["scenario"], c["solver"], r["label"], c["dimension"], csv_number(r["resolution"]),
                    csv_number(c["spacing"]), c["fluid_particles"],
                    csv_number(u and u["rms"]), csv_number(u and u["max_signed"]), csv_number(u and u["max_at_T"]),
                    csv_number(s["rms"]), csv_number(s["max_signed"]), csv_number(s["max_at_T"]), "", "", "",
                    r["cell"].id])
    for r in v["hydrostatic"]:
        c = r["comparison"]
        big = max((q for q in c["probes"] if q["rel_error"] is not None), key=lambda q: abs(q["rel_error"]))
        w.writerow(["hydrostatic", c["scenario"], c["solver"], r["label"], c["dimension"], csv_number(r["resolution"]),
                    csv_number(c["spacing"]), c["fluid_particles"], csv_number(c["rms"]),
                    csv_number(big["rel_error"]), csv_number(c["max_at_y"]), "", "", "",
                    csv_number(c["bottom"]["rel_error"]), csv_number(c["bottom"]["y"]),
                    csv_number(c["floor"]["rel_error"] if c["floor"] else None), r["cell"].id])
    return out.getvalue()


def _solver_styles(rows):
    """A colour per solver label and a line style per resolution (finest solid)."""
    colours = ["tab:green", "tab:blue", "tab:red", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:gray"]
    labels = []
    for r in rows:
        if r["label"] not in labels:
            labels.append(r["label"])
    res = sorted({round(r["resolution"], 6) for r in rows}, reverse=True)
    styles = ["-", "--", ":", "-."]
    return ({l: colours[k % len(colours)] for k, l in enumerate(labels)},
            {x: styles[k % len(styles)] for k, x in enumerate(res)})


def below_legend(fig, handles, labels):
    """One legend for the whole figure, below the panels (the curves fill the panels)."""
    ncol = min(len(labels), 4)
    rows = (len(labels) + ncol - 1) // ncol
    height = fig.get_size_inches()[1]
    bottom = min(0.4, (0.25 + 0.2 * rows) / height)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 0.95))


def plot_validation_front(v, path):
    plt = pyplot()
    rows = v["front"]
    scenarios = sorted({r["cell"].scenario for r in rows})
    shift = v["shift"]
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(11, 4.2 * len(scenarios)), squeeze=False)
    colour, style = _solver_styles(rows)
    Te = [t for t, _ in v["table"]]
    Ze = [z for _, z in v["table"]]
    for i, sc in enumerate(scenarios):
        for j, shifted in enumerate((False, True)):
            ax = axes[i][j]
            for r in [r for r in rows if r["cell"].scenario == sc]:
                T, Z = r["T"], r["Z"]
                if shifted:  # before the shifted release the column stands where it started
                    T, Z = [0.0] + [t + shift for t in T], [Z[0]] + list(Z)
                ax.plot(T, Z, color=colour[r["label"]], linestyle=style[round(r["resolution"], 6)],
                        linewidth=1.3, label=f"{r['label']}, a/dx = {r['resolution']:.0f}")
            ax.plot(Te, Ze, "ko", markersize=5, markerfacecolor="none", label="Martin & Moyce (1952)")
            ax.set_xlim(0, max(Te) * 1.05)
            ax.set_ylim(0.8, max(Ze) * 1.15)
            ax.set_xlabel("T = t √(2g/a)" + (f"   (simulation shifted by +{shift})" if shifted else ""))
            ax.set_ylabel("Z = x_front / a")
            ax.set_title(f"{sc}: " + (f"T + {shift}" if shifted else "T as is"), fontsize=9)
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    below_legend(fig, handles, labels)
    fig.suptitle("Dam-break surge front against Martin & Moyce (1952)", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_validation_hydrostatic(v, path):
    plt = pyplot()
    rows = v["hydrostatic"]
    scenarios = sorted({r["cell"].scenario for r in rows})
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(11, 4.2 * len(scenarios)), squeeze=False)
    colour, style = _solver_styles(rows)
    markers = ["o", "s", "^", "D"]
    res = sorted({round(r["resolution"], 6) for r in rows}, reverse=True)
    for i, sc in enumerate(scenarios):
        rs = [r for r in rows if r["cell"].scenario == sc]
        H = max(r["comparison"]["H"] for r in rs)
        pH = max(r["comparison"]["rho0_g_H"] for r in rs)
        ax, ax2 = axes[i]
        ax.plot([pH / 1000, 0], [0, H], "k-", linewidth=1, label="ρ0 g (H − y)")
        for r in rs:
            probes = [q for q in r["comparison"]["probes"] if q["rel_error"] is not None]
            m = markers[res.index(round(r["resolution"], 6)) % len(markers)]
            lab = f"{r['label']}, {r['resolution']:.0f} rows"
            ax.plot([q["p_sim"] / 1000 for q in probes], [q["y"] for q in probes], linestyle="none", marker=m,
                    color=colour[r["label"]], markerfacecolor="none", label=lab)
            ax2.plot([100 * q["rel_error"] for q in probes], [q["y"] for q in probes],
                     linestyle=style[round(r["resolution"], 6)], marker=m, color=colour[r["label"]],
                     markerfacecolor="none", label=lab)
        ax.set_xlabel("pressure (kPa), mean over the last fifth")
        ax.set_ylabel("y (m) above the floor")
        ax.set_title(f"{sc}: pressure profile", fontsize=9)
        ax.set_ylim(-0.02 * H, 1.05 * H)
        ax.grid(alpha=0.3)
        ax2.axvline(0, color="k", linewidth=1)
        ax2.set_xlabel("(p − ρ0 g (H − y)) / ρ0 g (H − y)  (%)")
        ax2.set_ylabel("y (m)")
        ax2.set_title(f"{sc}: relative error per probe", fontsize=9)
        ax2.set_ylim(-0.02 * H, 1.05 * H)
        ax2.grid(alpha=0.3)
    handles, labels = axes[0][1].get_legend_handles_labels()
    h0, l0 = axes[0][0].get_legend_handles_labels()
    below_legend(fig, h0[:1] + handles, l0[:1] + labels)
    fig.suptitle("Hydrostatic tank: probe pressure after settling against the analytic profile", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------------------------
# report.md

CONTEXT_KEYS = (("git_commit", "commit"), ("cpu", "CPU"), ("hardware_threads", "hardware threads"),
                ("threads", "threads"), ("real", "Real"), ("compiler", "compiler"), ("build_type", "build type"),
                ("flags", "flags"), ("host", "host"))


def context_rows(folders):
    counts = {k: {} for k, _ in CONTEXT_KEYS}
    starts = []
    for f in folders:
        contexts = [c.result.get("context") for c in f.cells if c.result is not None]
        contexts = [x for x in contexts if isinstance(x, dict)] or [((f.index or {}).get("context") or {})]
        for ctx in contexts:
            for k, _ in CONTEXT_KEYS:
                if k in ctx:
                    v = str(ctx[k])
                    counts[k][v] = counts[k].get(v, 0) + 1
            if isinstance(ctx.get("start_time"), str):
                starts.append(ctx["start_time"])
    rows = []
    for k, label in CONTEXT_KEYS:
        vals = counts[k]
        if not vals:
            continue
        if len(vals) == 1:
            text = f"`{md_escape(next(iter(vals)))}`"
        else:
            text = "; ".join(f"`{md_escape(v)}` ({n} runs)" for v, n in sorted(vals.items(), key=lambda kv: -kv[1]))
            if k in ("git_commit", "real", "flags", "compiler", "cpu"):
                text += " — **mixed**"
        rows.append((label, text))
    if starts:
        rows.append(("runs started", f"{min(starts)} – {max(starts)}" if len(set(starts)) > 1 else starts[0]))
    return rows


def write(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def make_report(paths, out):
    folders = load_folders(paths)
    os.makedirs(out, exist_ok=True)
    cells_for = lambda item: [c for f in folders if f.wants(item) for c in f.cells]  # noqa: E731
    md = ["# sphbench report", ""]
    md.append("Made by `scripts/report.py` from the results below; it reads results only and runs no "
              "simulation.")
    md.append("")
    md += ["| folder | matrix | cells | ok | diverged | failed | missing | complete | interrupted |",
           "|---|---|---:|---:|---:|---:|---:|---|---|"]
    for f in folders:
        st = {}
        for c in f.cells:
            st[c.status] = st.get(c.status, 0) + 1
        idx = f.index or {}
        name = f.name() + (f" (`{md_escape(idx['matrix_file'])}`)" if isinstance(idx.get("matrix_file"), str) else "")
        yn = lambda k: ("yes" if idx.get(k) else "no") if k in idx else "–"  # noqa: E731
        md.append(f"| `{md_escape(f.path)}` | {md_escape(name)} | {len(f.cells)} | {st.get('ok', 0)} | "
                  f"{st.get('diverged', 0)} | {st.get('failed', 0)} | {st.get('missing', 0)} | {yn('complete')} | "
                  f"{yn('interrupted')} |")
    md += ["", "## Context", "", "| | |", "|---|---|"]
    md += [f"| {label} | {text} |" for label, text in context_rows(folders)]
    md.append("")
    written = []
    skipped = []
    wanted = lambda item: any(f.wants(item) for f in folders)  # noqa: E731

    tables = {}
    for name, fig in (("table1", "figure3"), ("table2", "figure4")):
        if not (wanted(name) or wanted(fig)):
            continue
        metric = TABLE_INFO[name]["metric"]
        groups = build_table(cells_for(name) if wanted(name) else cells_for(fig), metric)
        tables[name] = groups
        if wanted(name):
            text = table_markdown(name, groups)
            write(os.path.join(out, name + ".md"), text + "\n")
            write(os.path.join(out, name + ".csv"), table_csv(groups))
            written += [name + ".md", name + ".csv"]
            md += [f"## {TABLE_INFO[name]['title']}", "",
                   f"Files: [{name}.md]({name}.md), [{name}.csv]({name}.csv). "
                   + ("Frame rate of classic and improved PCISPH in each of the run's time windows, as in the "
                      "paper's Table 1." if name == "table1" else
                      "Mean density error (compression) of classic and improved PCISPH in each time window, as "
                      "in the paper's Table 2."), ""]
            body = text.split("\n")
            md += ["#" + l if l.startswith("## ") else l for l in body[2:]]  # nest the groups one level down
            md.append("")
        if wanted(fig):
            if groups:
                plot_table(name, groups, os.path.join(out, fig + ".png"))
                written.append(fig + ".png")
                md += [f"## Figure {fig[-1]}", "", f"![{fig}]({fig}.png)", "",
                       ("Line plot of Table 1 (like the paper's figure 3): fps per window, classic vs improved, "
                        "error bars = std over repeats." if fig == "figure3" else
                        "Line plot of Table 2 (like the paper's figure 4): density error per window, classic vs "
                        "improved, error bars = std over repeats."), ""]
            else:
                skipped.append(f"{fig}: no classic or improved cell finished with status ok")

    if wanted("snapshots"):
        groups = build_snapshots(cells_for("snapshots"))
        if not groups:
            skipped.append("snapshots: no cell wrote snapshots (the scenario's measure.snapshots)")
        else:
            md += ["## Snapshots (figures 1–2)", ""]
            used = set()
            for g in groups:
                fname = "snapshots_" + slug(g["label"])
                while fname in used:
                    fname += "_"
                used.add(fname)
                problems, made = plot_snapshots(g, os.path.join(out, fname + ".png"))
                if not made:
                    skipped.append(f"snapshots of {g['label']}: no snapshot file could be read")
                    continue
                written.append(fname + ".png")
                cols = ", ".join(f"{variant_label(c)} (`{c.id}`)" for c in g["cells"])
                md += [f"![{md_escape(g['label'])}]({fname}.png)", "",
                       f"{md_escape(g['label'])}: fluid particles at each snapshot time (rows), side by side: {cols}; "
                       "coloured by speed on one scale for all panels (up to the 99th percentile of the speeds "
                       "shown; faster particles take the top colour)"
                       + ("; 3D positions projected onto the x-y plane." if g["cells"][0].dimension == 3 else "."), ""]
                for p in problems:
                    md += [f"Unreadable snapshot: {md_escape(p)}", ""]

    if wanted("ablation"):
        sources = [f for f in folders if f.wants("ablation") and has_error_term_axis(f)]
        if not sources:
            if any(f.report is not None and "ablation" in f.report for f in folders):
                skipped.append("ablation: the matrix has no error_term axis")
        else:
            panels = build_ablation([c for f in sources for c in f.cells])
            plot_ablation(panels, os.path.join(out, "ablation.png"))
            write(os.path.join(out, "ablation.csv"), ablation_csv(panels))
            write(os.path.join(out, "ablation.md"), ablation_markdown(panels) + "\n")
            written += ["ablation.png", "ablation.csv", "ablation.md"]
            md += ["## Ablation of the error term", "", "![ablation](ablation.png)", "",
                   "Summary density error (mean and per-step maximum) and fps against the particle count, one "
                   "line per error term (and per other solver, dashed), one column per scenario (dimension); "
                   "mean over seeds, error bars = std. Numbers: [ablation.md](ablation.md), "
                   "[ablation.csv](ablation.csv).", ""]

    vcells = [c for f in folders if feeds_validation(f) for c in f.cells if is_validation_cell(c)]
    if vcells:
        v = build_validation(vcells)
        md += ["## Validation", ""]
        if v["front"] or v["hydrostatic"]:
            write(os.path.join(out, "validation.md"), "# Validation\n\n" + validation_markdown(v))
            write(os.path.join(out, "validation.csv"), validation_csv(v))
            written += ["validation.md", "validation.csv"]
            md += ["Numbers: [validation.md](validation.md), [validation.csv](validation.csv) (full precision).", ""]
        if v["front"]:
            plot_validation_front(v, os.path.join(out, "validation_front.png"))
            written.append("validation_front.png")
            md += ["![validation_front](validation_front.png)", "",
                   "Surge front Z = x_front / a against T = t √(2g/a): the experiment's points (circles) and one "
                   f"line per solver (colour) and resolution (line style); left with T as is, right with the "
                   f"simulation shifted by +{v['shift']} in T.", ""]
        if v["hydrostatic"]:
            plot_validation_hydrostatic(v, os.path.join(out, "validation_hydrostatic.png"))
            written.append("validation_hydrostatic.png")
            md += ["![validation_hydrostatic](validation_hydrostatic.png)", "",
                   "Hydrostatic tank: each probe's pressure (mean over the last fifth of the run) against its height, "
                   "with the analytic line ρ0 g (H − y) (left), and its relative error (right); one marker per solver "
                   "(colour) and resolution (shape).", ""]
        md += [validation_markdown(v)]

    bad = [c for f in folders for c in f.cells if c.status != "ok"]
    md += ["## Cells that did not finish", ""]
    if not bad:
        md += ["None: every cell's status is `ok`.", ""]
    else:
        md += ["| cell | scenario | solver | parameters | status | reason |", "|---|---|---|---|---|---|"]
        for c in bad:
            params = ", ".join(f"{k}={json.dumps(v)}" for k, v in c.parameters.items() if k != "solver")
            failed_at = number((c.result or {}).get("failed_at"))
            reason = c.reason or ""
            if failed_at is not None and "at t =" not in reason:
                reason += f" (at t = {failed_at:g} s)"
            md.append(f"| `{md_escape(c.id)}` | {md_escape(c.scenario)} | {md_escape(variant_label(c))} | "
                      f"{md_escape(params)} | {c.status} | {md_escape(reason)} |")
        md.append("")
    if skipped:
        md += ["## Not produced", ""] + [f"- {md_escape(s)}" for s in skipped] + [""]
    write(os.path.join(out, "report.md"), "\n".join(md))
    written.append("report.md")
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(prog="report.py", description="Tables and figures from sphbench matrix results "
                                 "(reads results only; never runs a simulation).")
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="matrix result folder (out-dir of sphbench matrix)")
    ap.add_argument("--out", metavar="OUTDIR", help="where to write the report (default: DIR/report)")
    args = ap.parse_args(argv)
    out = args.out or os.path.join(args.dirs[0], "report")
    try:
        written = make_report(args.dirs, out)
    except InputError as e:
        print(f"report.py: {e}", file=sys.stderr)
        return 2
    except ImportError as e:
        print(f"report.py: {e}: the figures need numpy and matplotlib (Debian: python3-numpy, python3-matplotlib, "
              f"with /usr/bin/python3; this is {sys.executable})", file=sys.stderr)
        return 3
    print(f"report: {os.path.join(out, 'report.md')} ({len(written)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

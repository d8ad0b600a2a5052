#!/usr/bin/python3
"""Compares two sphbench matrix result folders: speed and accuracy, cell by cell.

    /usr/bin/python3 scripts/compare.py BASELINE NEW [--threshold 0.1] [--json]
                                        [--accuracy-tolerance 1e-9]

BASELINE and NEW are out-dirs of `sphbench matrix` (or folders of `sphbench run` results; see
scripts/report.py). Only cell ids present in both are compared, and of those only cells with a
result in both: a cell that one folder's index lists without a result (another shard's cell, a
matrix interrupted before it) is listed as not compared, so a shard of a matrix can be compared
with a whole baseline. A cell that failed (no result, status failed) is compared by status.

Speed: cells whose parameters differ only by the repeat form a group. Per group, the fps ratio
is median(NEW summary.fps) / median(BASELINE summary.fps) over the group's repeats (cells `ok`
in both). A slowdown is flagged when

    ratio < 1 - max(threshold, 2 * spread)

where spread is the relative spread of the baseline repeats' fps: their sample standard
deviation over their mean (0 with one repeat). Faster groups are reported, never flagged.

Accuracy: every non-timing number of a result is the same from run to run for a fixed build
(README, "Result files"), so any difference is a change of the build's numerics. Per cell,
the status and every number in `run`, `summary`, `samples`, `series` and `snapshots` are
compared, except the timing fields (`wall_s`, `fps`, `realtime_factor`, `phase_seconds`,
`step_wall_s`, and any key ending in `_s` or `_seconds`); a number differs when
|a - b| > tolerance * max(|a|, |b|) (default 1e-9, relative). Keys present in only one of the
two results (a newer writer) are not compared. The change of density_error_avg and
iterations_avg is shown per group beside the speed.

Exit status: 1 when a slowdown or an accuracy change is flagged, 0 otherwise, 2 on bad input
(missing folder, no results, another schema version, malformed JSON). `--accuracy`: the
accuracy alone (no speed section), exit 3 on a change or when the two folders do not hold
the same cells, all run, 0 otherwise (scripts/accuracy_gate.sh,
the CI's check against results/baselines/perf_regression; scripts/perf_compare.sh uses the same
code and exit status). `--json` prints one
JSON object (schema "sphbench.compare/1") instead of the tables.
"""
import argparse
import json
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report  # noqa: E402  scripts/report.py: the folder reader

TIMING_KEYS = {"wall_s", "fps", "realtime_factor", "phase_seconds", "step_wall_s"}
COMPARED_SECTIONS = ("run", "summary", "samples", "series", "snapshots")
CONTEXT_KEYS = ("git_commit", "cpu", "compiler", "flags", "build_type", "real", "threads", "hardware_threads", "host")
MAX_LISTED = 8  # differing numbers listed per cell


def is_timing(key):
    return key in TIMING_KEYS or key.endswith("_s") or key.endswith("_seconds")


def differ(a, b, tol):
    if a == b:
        return False
    return abs(a - b) > tol * max(abs(a), abs(b))


def diff_numbers(a, b, path, tol, out):
    """Appends (path, a, b) for every non-timing number (or array shape) that differs."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a:
            if k in b and not is_timing(k):
                diff_numbers(a[k], b[k], f"{path}.{k}" if path else k, tol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((path + ".length", len(a), len(b)))
        for i, (x, y) in enumerate(zip(a, b)):
            diff_numbers(x, y, f"{path}[{i}]", tol, out)
    elif isinstance(a, bool) or isinstance(b, bool):
        if a != b:
            out.append((path, a, b))
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if differ(float(a), float(b), tol):
            out.append((path, a, b))
    elif (a is None) != (b is None) and (isinstance(a, (int, float)) or isinstance(b, (int, float))):
        out.append((path, a, b))  # a number became null (non-finite) or the other way round


def accuracy_diff(base, new, tol):
    """Differences between two cells' non-timing results: [(path, baseline, new)]."""
    out = []
    if base.status != new.status:
        out.append(("status", base.status, new.status))
    if base.result is None or new.result is None:
        return out
    for section in COMPARED_SECTIONS:
        if section in base.result and section in new.result:
            diff_numbers(base.result[section], new.result[section], section, tol, out)
    return out


def repeat_key(cell):
    """Cells with the same key differ only by the repeat (and the seed it sets)."""
    params = {k: v for k, v in cell.parameters.items() if k not in report.REPEAT_PARAMETERS}
    if "threads" not in params and cell.threads is not None:
        params["threads"] = cell.threads
    return (cell.scenario, cell.solver, json.dumps(params, sort_keys=True), json.dumps(cell.solver_parameters.get("error_term")))


def group_label(cells):
    ids = sorted(c.id for c in cells)
    if len(ids) == 1:
        return ids[0]
    stripped = {re.sub(r"-r[0-9]+$", "-r*", i) for i in ids}
    if len(stripped) == 1:
        return stripped.pop()
    return ids[0] + f" (+{len(ids) - 1} repeats)"


def rel_change(a, b):
    if a is None or b is None:
        return None
    if a == b:
        return 0.0
    if a == 0:
        return math.inf if b > 0 else -math.inf
    return b / a - 1


def mean(values):
    values = [v for v in values if v is not None]
    return math.fsum(values) / len(values) if values else None


def accuracy_changes(compared, tol):
    """One entry per cell of `compared` ([(id, baseline cell, new cell)]) whose non-timing numbers
    differ, with the first differing numbers."""
    out = []
    for i, b, n in compared:
        d = accuracy_diff(b, n, tol)
        if d:
            out.append({
                "cell": i, "status": [b.status, n.status], "differences": len(d),
                "density_error_avg": [b.summary("density_error_avg"), n.summary("density_error_avg")],
                "iterations_avg": [b.summary("iterations_avg"), n.summary("iterations_avg")],
                "first": [{"path": p, "baseline": x, "new": y} for p, x, y in d[:MAX_LISTED]]})
    return out


def pair_cells(base_dir, new_dir):
    """Reads the two folders: (baseline folder, new folder, common ids, the cells to compare
    [(id, baseline cell, new cell)], the cells not compared [{cell, why}])."""
    base_folder, = report.load_folders([base_dir])
    new_folder, = report.load_folders([new_dir])
    base = {c.id: c for c in base_folder.cells}
    new = {c.id: c for c in new_folder.cells}
    common = [i for i in base if i in new]
    # The cells to compare: a result in at least one folder, and run in both. A cell listed in
    # an index but never run there (another shard's, or after an interruption: "missing") is
    # nothing to compare and not a change of the numerics.
    compared, not_compared = [], []
    for i in common:
        b, n = base[i], new[i]
        if b.result is None and n.result is None:
            not_compared.append({"cell": i, "why": f"no result in either ({b.status} / {n.status})"})
        elif "missing" in (b.status, n.status):
            where = "baseline" if b.status == "missing" else "new"
            not_compared.append({"cell": i, "why": f"no result in {where} (not run there: another shard, or interrupted)"})
        else:
            compared.append((i, b, n))
    return base_folder, new_folder, common, compared, not_compared


def compare(base_dir, new_dir, threshold, tol, speed=True):
    base_folder, new_folder, common, compared, not_compared = pair_cells(base_dir, new_dir)
    base = {c.id: c for c in base_folder.cells}
    new = {c.id: c for c in new_folder.cells}
    result = {
        "schema": "sphbench.compare/1",
        "baseline": {"dir": base_dir, "context": folder_context(base_folder)},
        "new": {"dir": new_dir, "context": folder_context(new_folder)},
        "threshold": threshold,
        "accuracy_tolerance": tol,
        "only_in_baseline": [i for i in base if i not in new],
        "only_in_new": [i for i in new if i not in base],
        "not_compared": not_compared,
        "speed": [],
        "accuracy": [],
        "compared_cells": len(compared),
        "speed_compared": speed,
    }
    # Speed, per group of repeats.
    groups = {}
    for _, b, n in (compared if speed else []):
        groups.setdefault(repeat_key(b), []).append((b, n))
    for key, pairs in groups.items():
        timed = [(b, n) for b, n in pairs if b.ok and n.ok and b.summary("fps") and n.summary("fps") is not None]
        bf = [b.summary("fps") for b, _ in timed]
        nf = [n.summary("fps") for _, n in timed]
        entry = {"group": group_label([b for b, _ in pairs]), "cells": [b.id for b, _ in pairs], "n": len(timed),
                 "baseline_fps": bf, "new_fps": nf}
        if timed:
            bm, nm = statistics.median(bf), statistics.median(nf)
            spread = statistics.stdev(bf) / statistics.fmean(bf) if len(bf) > 1 else 0.0
            limit = 1 - max(threshold, 2 * spread)
            ratio = nm / bm
            entry.update({"baseline_median": bm, "new_median": nm, "ratio": ratio, "baseline_spread": spread,
                          "limit": limit, "slowdown": ratio < limit, "faster": ratio > 1 + max(threshold, 2 * spread)})
        else:
            entry.update({"baseline_median": None, "new_median": None, "ratio": None, "baseline_spread": None,
                          "limit": None, "slowdown": False, "faster": False,
                          "why": "no repeat is ok in both: " + ", ".join(sorted({f"{b.status}/{n.status}" for b, n in pairs}))})
        for metric in ("density_error_avg", "iterations_avg"):
            a = mean([b.summary(metric) for b, n in pairs if b.result is not None and n.result is not None])
            c = mean([n.summary(metric) for b, n in pairs if b.result is not None and n.result is not None])
            entry[metric] = {"baseline": a, "new": c, "relative_change": rel_change(a, c)}
        result["speed"].append(entry)
    result["accuracy"] = accuracy_changes(compared, tol)
    result["slowdowns"] = sum(1 for e in result["speed"] if e["slowdown"])
    result["accuracy_changes"] = len(result["accuracy"])
    result["context_differences"] = {k: [result["baseline"]["context"].get(k), result["new"]["context"].get(k)]
                                     for k in CONTEXT_KEYS
                                     if result["baseline"]["context"].get(k) != result["new"]["context"].get(k)}
    if speed:
        result["exit_status"] = 1 if result["slowdowns"] or result["accuracy_changes"] else 0
    else:
        # Accuracy alone (a gate): a cell in one folder only, or not run in one, is a change too.
        result["cell_set_differs"] = bool(result["only_in_baseline"] or result["only_in_new"] or not_compared or not common)
        result["exit_status"] = 3 if result["accuracy_changes"] or result["cell_set_differs"] else 0
    if not common:
        result["note"] = "no cell id is in both folders: nothing compared"
    return result


def folder_context(folder):
    """The context shared by the folder's results (a key whose value varies reads 'mixed: ...')."""
    values = {}
    for c in folder.cells:
        ctx = (c.result or {}).get("context")
        if isinstance(ctx, dict):
            for k in CONTEXT_KEYS:
                if k in ctx:
                    values.setdefault(k, []).append(ctx[k])
    if not values:
        ctx = (folder.index or {}).get("context") or {}
        return {k: ctx[k] for k in CONTEXT_KEYS if k in ctx}
    out = {}
    for k, v in values.items():
        distinct = sorted({json.dumps(x) for x in v})
        out[k] = v[0] if len(distinct) == 1 else "mixed: " + ", ".join(str(json.loads(x)) for x in distinct)
    return out


def finite(x):
    """x with every non-finite float replaced by None (JSON has no Infinity)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x


def f(v, spec=".4g"):
    return "–" if v is None else format(v, spec)


def pct(v):
    if v is None:
        return "–"
    if v == 0:
        return "="
    if math.isinf(v):
        return "new≠0"
    return f"{v * 100:+.3g}%"


def table(rows, head):
    widths = [max(len(str(r[k])) for r in [head] + rows) for k in range(len(head))]
    line = lambda r: "  ".join(str(x).ljust(w) if k == 0 else str(x).rjust(w) for k, (x, w) in enumerate(zip(r, widths)))  # noqa: E731
    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])


def print_text(r):
    bc, nc = r["baseline"]["context"], r["new"]["context"]
    print(f"baseline: {r['baseline']['dir']}  (commit {bc.get('git_commit', '?')}, {bc.get('cpu', '?')}, "
          f"threads {bc.get('threads', '?')}, Real {bc.get('real', '?')})")
    print(f"new:      {r['new']['dir']}  (commit {nc.get('git_commit', '?')}, {nc.get('cpu', '?')}, "
          f"threads {nc.get('threads', '?')}, Real {nc.get('real', '?')})")
    diffs = {k: v for k, v in r["context_differences"].items() if k not in ("git_commit", "host")}
    if diffs:
        print("note: the two were built or run differently (" + "; ".join(f"{k}: {a} -> {b}" for k, (a, b) in diffs.items())
              + "): timings and even non-timing numbers may differ for that reason alone")
    print()
    if r["speed_compared"]:
        print_speed(r)
    print_accuracy(r["accuracy"], r)
    if r["speed_compared"]:
        print(f"result: {r['slowdowns']} slowdown(s), {r['accuracy_changes']} accuracy change(s) -> exit {r['exit_status']}")
    else:
        print(f"result: accuracy only, {r['accuracy_changes']} accuracy change(s) -> exit {r['exit_status']}")


def print_speed(r):
    print(f"Speed: fps NEW/BASELINE, median over repeats; flagged when ratio < limit = 1 - max({r['threshold']:g}, "
          "2 x spread of the baseline repeats)")
    rows = []
    for e in r["speed"]:
        flag = "SLOWER" if e["slowdown"] else ("faster" if e["faster"] else ("–" if e["ratio"] is None else "ok"))
        rows.append([e["group"], e["n"], f(e["baseline_median"]), f(e["new_median"]), f(e["ratio"], ".3f"),
                     f(e["limit"], ".3f"), pct(e["density_error_avg"]["relative_change"]),
                     pct(e["iterations_avg"]["relative_change"]), flag])
    if rows:
        print(table(rows, ["group", "n", "base fps", "new fps", "ratio", "limit", "Δ density_err", "Δ iterations", ""]))
    else:
        print("(no group to compare)")
    for e in r["speed"]:
        if e.get("why"):
            print(f"  {e['group']}: not timed: {e['why']}")
    print()


def print_accuracy(changes, r):
    """The accuracy section: `changes` as accuracy_changes returns them, `r` the rest of compare's
    result (accuracy_tolerance, compared_cells, only_in_*, not_compared; also perf_compare's)."""
    print(f"Accuracy: non-timing numbers, relative tolerance {r['accuracy_tolerance']:g}")
    if not changes:
        print(f"no change in {r['compared_cells']} cells")
    for a in changes:
        status = "" if a["status"][0] == a["status"][1] else f", status {a['status'][0]} -> {a['status'][1]}"
        de, it = a["density_error_avg"], a["iterations_avg"]
        print(f"CHANGED {a['cell']}: {a['differences']} numbers differ{status}; density_error_avg {f(de[0], '.10g')} -> "
              f"{f(de[1], '.10g')}, iterations_avg {f(it[0], '.10g')} -> {f(it[1], '.10g')}")
        for d in a["first"]:
            print(f"    {d['path']}: {d['baseline']!r} -> {d['new']!r}")
        if a["differences"] > len(a["first"]):
            print(f"    ... and {a['differences'] - len(a['first'])} more")
    for k, label in (("only_in_baseline", "only in BASELINE"), ("only_in_new", "only in NEW")):
        if r[k]:
            print(f"{label} (not compared): {len(r[k])} cells: " + ", ".join(r[k][:5]) + (" ..." if len(r[k]) > 5 else ""))
    for x in r["not_compared"]:
        print(f"not compared: {x['cell']}: {x['why']}")
    if r.get("note"):
        print("note: " + r["note"])
    print()


def main(argv=None):
    ap = argparse.ArgumentParser(prog="compare.py", description="Compare two sphbench matrix result folders "
                                 "(speed, noise-aware; accuracy, exact).")
    ap.add_argument("baseline", metavar="BASELINE")
    ap.add_argument("new", metavar="NEW")
    ap.add_argument("--threshold", type=float, default=0.1,
                    help="smallest relative slowdown that is flagged (default 0.1 = 10%%)")
    ap.add_argument("--accuracy-tolerance", type=float, default=1e-9,
                    help="relative tolerance of non-timing numbers (default 1e-9)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    ap.add_argument("--accuracy", action="store_true",
                    help="compare the non-timing numbers only (no speed); exit 3 on a change, 0 otherwise")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    if not (0 <= args.threshold < 1) or not (args.accuracy_tolerance >= 0):
        print("compare.py: --threshold must be in [0, 1) and --accuracy-tolerance >= 0", file=sys.stderr)
        return 2
    try:
        r = compare(args.baseline, args.new, args.threshold, args.accuracy_tolerance, speed=not args.accuracy)
    except report.InputError as e:
        print(f"compare.py: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(finite(r), indent=1))
    else:
        print_text(r)
    return r["exit_status"]


if __name__ == "__main__":
    sys.exit(main())

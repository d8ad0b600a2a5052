"""The stability study: ok / diverged per solver variant and CFL number, and the largest stable CFL."""
import csv
import io
import json

from .study import (add_section, divergence_time, ordered, scenes_of, variant_key, variant_text)
from .style import grid, pyplot, save
from .text import md_escape

# The axis the study runs along.
CFL_AXIS = "time.cfl"
# The map's colours: every seed ok, some diverged, every seed diverged, none ran (failed, missing).
COLOURS = {"ok": "#4daf4a", "mixed": "#ff9f1c", "diverged": "#d7301f", "none": "#bdbdbd"}


def cfl_of(cell):
    """The cell's CFL number: its matrix's time.cfl axis, else its result's time block."""
    v = cell.parameters.get(CFL_AXIS)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    t = (((cell.result or {}).get("run") or {}).get("time") or {}).get("cfl")
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else None


def ran_of(cells):
    """The runs that ran to an outcome (ok or diverged); a failed or missing run says nothing."""
    return [c for c in cells if c.status in ("ok", "diverged")]


def state_of(cells):
    """'ok', 'diverged', 'mixed' or 'none' of the seeds of one map cell (a run that failed or is
    missing says nothing about stability)."""
    ran = ran_of(cells)
    if not ran:
        return "none"
    ok = sum(c.status == "ok" for c in ran)
    return "ok" if ok == len(ran) else "diverged" if ok == 0 else "mixed"


def build_stability(cells):
    """Scenes [{key, label, cfls, rows: [{label, solver, cells: {cfl: [cells]}, states: {cfl:
    state}, largest_stable}]}], rows in the results' order (the registry's)."""
    out = []
    for key, label, cs in scenes_of([c for c in cells if cfl_of(c) is not None], drop=(CFL_AXIS,)):
        cfls = sorted({cfl_of(c) for c in cs})
        rows = {}
        for c in cs:
            rows.setdefault(variant_key(c), []).append(c)
        built = []
        for v in ordered(rows):
            by_cfl = {}
            for c in sorted(rows[v], key=lambda c: c.order):
                by_cfl.setdefault(cfl_of(c), []).append(c)
            states = {x: state_of(by_cfl.get(x, [])) for x in cfls}
            built.append({"label": variant_text(v), "solver": v[0], "cells": by_cfl, "states": states,
                          "largest_stable": largest_stable(cfls, states)})
        out.append({"key": key, "label": label, "cfls": cfls, "rows": built})
    return out


def not_run(cells):
    """How many of a map cell's runs did not run (failed or missing): they say nothing yet."""
    return len(cells) - len(ran_of(cells))


def largest_stable(cfls, states):
    """The largest CFL number at which every seed ran to the end, as did every seed at every
    smaller one; None when the smallest already failed. A CFL without runs (failed, missing)
    ends the run of stable numbers too: nothing is known there."""
    best = None
    for x in cfls:
        if states[x] != "ok":
            break
        best = x
    return best


def largest_stable_text(cfls, row):
    """The table's entry: the largest stable CFL number; '< smallest' when the smallest diverged;
    '–' when nothing ran at the smallest (nothing is known). Provisional (a matrix still running,
    or runs that failed) when a run is missing at a CFL number the answer rests on: every one up to
    it, and the next when nothing ran there (a seed that diverged at the next settles it)."""
    states, best = row["states"], row["largest_stable"]
    if not cfls or states[cfls[0]] == "none":
        return "–"
    text = f"< {cfls[0]:g}" if best is None else f"{best:g}" + (" (all)" if best == cfls[-1] else "")
    held = [] if best is None else cfls[:cfls.index(best) + 1]
    rest_on = held + [x for x in cfls[len(held):len(held) + 1] if states[x] == "none"]
    missing = sum(not_run(row["cells"].get(x, [])) for x in rest_on)
    if missing:
        text += f" (provisional: {missing} run{'s' if missing > 1 else ''} missing)"
    return text


def annotation(cells):
    """The map cell's text: the earliest time of divergence, and how many seeds diverged."""
    ts = sorted(t for t in (divergence_time(c) for c in cells) if t is not None)
    ran = ran_of(cells)
    missing = not_run(cells)
    if not ts:
        return ("" if not missing else f"{len(ran)}/{len(cells)} ran") if ran else "–"
    text = f"{ts[0]:.2g}s"
    if len(ts) < len(ran) or len(ran) > 1:
        text += f"\n{len(ts)}/{len(ran)}"
    if missing:
        text += f"\n{len(ran)}/{len(cells)} ran"
    return text


def plot_stability(scenes, path):
    plt = pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    order = ("ok", "mixed", "diverged", "none")
    cmap = ListedColormap([COLOURS[s] for s in order])
    rows, cols = grid(max(len(scenes), 1))
    height = max((len(sc["rows"]) for sc in scenes), default=1)
    fig, axes = plt.subplots(rows, cols, figsize=(5.6 * cols, (0.45 * height + 1.6) * rows + 0.6), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(scenes):
            ax.set_visible(False)
            continue
        sc = scenes[k]
        grid_values = [[order.index(r["states"][x]) for x in sc["cfls"]] for r in sc["rows"]]
        ax.imshow(grid_values, cmap=cmap, vmin=-0.5, vmax=len(order) - 0.5, aspect="auto")
        for i, r in enumerate(sc["rows"]):
            for j, x in enumerate(sc["cfls"]):
                text = annotation(r["cells"].get(x, []))
                if text:
                    ax.text(j, i, text, ha="center", va="center", fontsize=6.5)
        ax.set_xticks(range(len(sc["cfls"])))
        ax.set_xticklabels([f"{x:g}" for x in sc["cfls"]], fontsize=8)
        ax.set_yticks(range(len(sc["rows"])))
        ax.set_yticklabels([r["label"] for r in sc["rows"]], fontsize=8)
        ax.set_xlabel("CFL number", fontsize=8)
        ax.set_title(sc["label"], fontsize=9)
    if not scenes:
        axes[0][0].text(0.5, 0.5, "no results", ha="center", va="center")
    fig.suptitle("Stability: ok / diverged per solver and CFL number (text: earliest time of divergence, "
                 "seeds diverged / seeds)", fontsize=10)
    names = {"ok": "every seed ok", "mixed": "some seeds diverged", "diverged": "every seed diverged",
             "none": "no run (failed or missing)"}
    below_legend_patches(fig, [Patch(color=COLOURS[s]) for s in order], [names[s] for s in order])
    save(fig, path)


def below_legend_patches(fig, handles, labels):
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 0.94))


def stability_markdown(scenes):
    lines = ["# Stability", "",
             "Per scene: each solver over the CFL numbers of the `time.cfl` axis. Map cell: ok (every seed ran to "
             "the end), diverged (with the earliest time of divergence), or k/n seeds diverged; – no run (failed "
             "or missing). The largest stable CFL number is the largest at which every seed ran to the end, as "
             "did every seed at every smaller one (< the smallest: it diverged there already; – nothing ran at the "
             "smallest). \"provisional\": runs it rests on are missing (a matrix still running, or failed runs); "
             "\"k of n ran\": the map cell's seeds that have a result.", ""]
    if not scenes:
        return "\n".join(lines + ["No results with a CFL number.", ""])
    all_rows = []
    for sc in scenes:
        for r in sc["rows"]:
            if r["label"] not in all_rows:
                all_rows.append(r["label"])
    lines += ["## Largest stable CFL number", "",
              "| solver | " + " | ".join(md_escape(sc["label"]) for sc in scenes) + " |",
              "|---|" + "---:|" * len(scenes)]
    for label in all_rows:
        vals = []
        for sc in scenes:
            r = next((r for r in sc["rows"] if r["label"] == label), None)
            vals.append("–" if r is None else largest_stable_text(sc["cfls"], r))
        lines.append(f"| {md_escape(label)} | " + " | ".join(vals) + " |")
    lines.append("")
    for sc in scenes:
        lines += [f"## {md_escape(sc['label'])}", "",
                  "| solver | " + " | ".join(f"{x:g}" for x in sc["cfls"]) + " |",
                  "|---|" + "---|" * len(sc["cfls"])]
        reasons = []
        for r in sc["rows"]:
            vals = []
            for x in sc["cfls"]:
                cs = r["cells"].get(x, [])
                st = r["states"][x]
                text = {"ok": "ok", "none": "–"}.get(st) or annotation(cs).replace("\n", ", ")
                if st == "ok" and not_run(cs):
                    text += f" ({len(ran_of(cs))} of {len(cs)} ran)"
                vals.append(text)
                for c in cs:
                    if c.status != "ok":
                        t = divergence_time(c)
                        reasons.append(f"`{c.id}`: {c.status}" + ("" if t is None else f" at t = {t:.4g} s")
                                       + (f": {md_escape(c.reason)}" if c.reason else ""))
            lines.append(f"| {md_escape(r['label'])} | " + " | ".join(vals) + " |")
        lines.append("")
        if reasons:
            lines += ["Runs that did not reach the end:", ""] + [f"- {x}" for x in reasons] + [""]
    return "\n".join(lines)


def stability_csv(scenes):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["scenario", "scene", "solver", "row", "cfl", "state", "n", "diverged", "t_diverged", "largest_stable",
                "cells", "reasons", "not_run"])
    for sc in scenes:
        for r in sc["rows"]:
            for x in sc["cfls"]:
                cs = r["cells"].get(x, [])
                ts = [divergence_time(c) for c in cs if c.status == "diverged"]
                w.writerow([sc["key"][0], sc["label"], r["solver"], r["label"], x, r["states"][x], len(cs), len(ts),
                            " ".join(repr(t) for t in ts if t is not None),
                            "" if r["largest_stable"] is None else r["largest_stable"], " ".join(c.id for c in cs),
                            json.dumps([c.reason for c in cs if c.status != "ok"]), not_run(cs)])
    return out.getvalue()


def section(rep):
    """stability.png, .md and .csv, from the folders whose report block names stability."""
    folders = [f for f in rep.folders if f.report is not None and "stability" in f.report]
    if not folders:
        return
    scenes = build_stability([c for f in folders for c in f.cells])
    if not scenes:
        rep.skipped.append("stability: no cell with a CFL number")
        return
    add_section(rep, "stability", "Stability",
                "Which solver runs to the end at which CFL number (time.dt_max raised so that the CFL number binds), "
                "per scene, over the seeds; the largest stable CFL number per solver and scene. Numbers: "
                "[stability.md](stability.md), [stability.csv](stability.csv).",
                stability_markdown(scenes), stability_csv(scenes), lambda path: plot_stability(scenes, path))

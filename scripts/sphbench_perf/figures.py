"""The figures: the two samples per benchmark (perf_compare), fps per benchmark against commit (perf_history)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from sphbench_report.style import DPI, pyplot  # noqa: E402

VERDICT_COLOURS = {"slower": "tab:red", "faster": "tab:green", "same": "0.4"}


def compare_figure(result, path):
    """One row per benchmark: every sample of both builds as time / median(BASE), so a benchmark
    of 2 us and one of 2 s share the axis; the row's label carries the verdict."""
    plt = pyplot()
    rows = result["benchmarks"]
    fig, ax = plt.subplots(figsize=(9, 0.8 + 0.28 * max(len(rows), 1)))
    for y, e in enumerate(rows):
        bm = e["base_median"]
        for side, colour, dy in (("base", "tab:blue", -0.12), ("new", "tab:orange", 0.12)):
            xs = [v / bm for v in e["samples"][side]]
            ax.plot(xs, [y + dy] * len(xs), "o", ms=3, color=colour, alpha=0.7,
                    label={"base": "BASE", "new": "NEW"}[side] if y == 0 else None)
        ax.plot([e["ratio"]], [y + 0.12], "|", ms=9, color="k")
    ax.axvline(1.0, color="0.6", lw=0.8)
    thr = result["settings"]["threshold"]
    for x in (1 + thr, 1 / (1 + thr)):
        ax.axvline(x, color="0.8", lw=0.8, ls="--")
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([f"{e['name']}  [{e['verdict']}]" for e in rows], fontsize=6)
    for tick, e in zip(ax.get_yticklabels(), rows):
        tick.set_color(VERDICT_COLOURS[e["verdict"]])
    ax.invert_yaxis()
    ax.set_xlabel("time / median(BASE)   (| : median(NEW); dashed: the threshold)")
    b, n = result["base"], result["new"]
    ax.set_title(f"BASE {b['short']} vs NEW {n['short']}{' + changes' if n.get('dirty') else ''}: "
                 f"{result['settings']['samples']} samples a side, interleaved", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def history_figure(machine, points, steps, path):
    """fps (1 / time) per benchmark against commit, one panel per benchmark: the median and the
    quartiles of the samples, a red marker where the U test against the previous commit says
    slower. points: {benchmark: [(commit index, median, q25, q75)]} in fps; steps: {benchmark: [index]};
    machine: {id, commits: [short]}."""
    plt = pyplot()
    names = sorted(points)
    cols = 2 if len(names) > 1 else 1
    nrows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(5.2 * cols, 2.1 * nrows + 0.6), squeeze=False)
    labels = machine["commits"]
    for ax, name in zip(axes.ravel(), names):
        pts = points[name]
        xs = [p[0] for p in pts]
        ax.plot(xs, [p[1] for p in pts], "-o", ms=3, color="tab:blue")
        ax.fill_between(xs, [p[2] for p in pts], [p[3] for p in pts], color="tab:blue", alpha=0.2, lw=0)
        for k in steps.get(name, []):
            y = next(p[1] for p in pts if p[0] == k)
            ax.plot([k], [y], "v", ms=8, color="tab:red")
        ax.set_title(name, fontsize=7)
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=60, fontsize=6, ha="right")
        ax.tick_params(axis="y", labelsize=6)
        lo = min(p[2] for p in pts)
        ax.set_ylim(bottom=min(0.0, lo) if lo < 0 else lo * 0.8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(f"fps per benchmark against commit, machine {machine['id']} (median, quartiles; "
                 "red: slower than the commit before, U test)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)

"""Figures 3 and 4: line plots of tables 1 and 2 over the time windows."""
from .style import VARIANT_STYLES, below_legend, grid, pyplot, save

# Each figure: the table it plots, its title, y label and caption in report.md.
FIGURES = {
    "figure3": {"table": "table1", "title": "Figure 3: frame rate per window", "ylabel": "fps (steps / wall s)",
                "caption": "Line plot of Table 1 (like the paper's figure 3): fps per window, classic vs improved, "
                           "error bars = std over repeats."},
    "figure4": {"table": "table2", "title": "Figure 4: density error per window",
                "ylabel": "density error (mean compression)",
                "caption": "Line plot of Table 2 (like the paper's figure 4): density error per window, classic vs "
                           "improved, error bars = std over repeats."},
}


def plot_table(figure, groups, path):
    """One panel per table group: the classic and improved means per window, std as error bars."""
    plt = pyplot()
    info = FIGURES[figure]
    rows, cols = grid(max(len(groups), 1))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(groups):
            ax.set_visible(False)
            continue
        g = groups[k]
        for v, (label, colour, marker) in VARIANT_STYLES.items():
            pts = [(r["window"], r[v][0], r[v][1] or 0.0) for r in g["windows"] if r[v][0] is not None]
            if not pts:
                continue
            x, y, e = zip(*pts)
            ax.errorbar(x, y, yerr=e, label=label, color=colour, marker=marker, capsize=3, linewidth=1.5)
        ax.set_title(g["label"], fontsize=9)
        ax.set_xlabel("time window")
        ax.set_ylabel(info["ylabel"])
        ws = [r["window"] for r in g["windows"]]
        if ws:
            ax.set_xticks(ws)
        ax.grid(alpha=0.3)
    if not groups:
        axes[0][0].text(0.5, 0.5, "no classic / improved cells", ha="center", va="center")
    fig.suptitle(info["title"] + " (error bars: std over repeats)", fontsize=11)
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
    save(fig, path)

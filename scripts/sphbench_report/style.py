"""The report's plotting style, shared by every figure: backend, colours, line styles, legend, dpi."""

DPI = 110  # the line plots
SNAPSHOT_DPI = 100  # the snapshot figures (their dot size is computed at this resolution)

# Classic and improved PCISPH in the plots of tables 1 and 2: (legend label, colour, marker).
VARIANT_STYLES = {"classic": ("classic (pcisph)", "tab:blue", "o"),
                  "improved": ("improved (pcisph_splash, max)", "tab:red", "s")}
# A colour per solver label, a line style per resolution, a marker per resolution (validation).
SOLVER_COLOURS = ["tab:green", "tab:blue", "tab:red", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:gray"]
LINE_STYLES = ["-", "--", ":", "-."]
MARKERS = ["o", "s", "^", "D"]
SNAPSHOT_COLOURMAP = "viridis"


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (imported here, only when a figure is made)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def grid(n):
    """(rows, columns) of a grid of n panels, at most 3 columns."""
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def cycle_colours(labels):
    """{label: colour} from matplotlib's default cycle, in the order given."""
    return {l: f"C{k % 10}" for k, l in enumerate(labels)}


def solver_styles(rows):
    """A colour per solver label and a line style per resolution (finest solid)."""
    labels = []
    for r in rows:
        if r["label"] not in labels:
            labels.append(r["label"])
    res = sorted({round(r["resolution"], 6) for r in rows}, reverse=True)
    return ({l: SOLVER_COLOURS[k % len(SOLVER_COLOURS)] for k, l in enumerate(labels)},
            {x: LINE_STYLES[k % len(LINE_STYLES)] for k, x in enumerate(res)})


def below_legend(fig, handles, labels):
    """One legend for the whole figure, below the panels (the curves fill the panels)."""
    ncol = min(len(labels), 4)
    rows = (len(labels) + ncol - 1) // ncol
    height = fig.get_size_inches()[1]
    bottom = min(0.4, (0.25 + 0.2 * rows) / height)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 0.95))


def save(fig, path, dpi=DPI):
    """Writes the figure as PNG and frees it."""
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)

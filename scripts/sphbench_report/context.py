"""Context: the folders read, the build and machine the runs report, the cells that did not finish."""
import json

from .load import number, variant_label
from .text import md_escape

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



def summary_section(rep):
    """report.md's head: what made it, one row per folder read (cell counts by status), the context."""
    md = rep.md
    md += ["# sphbench report", ""]
    md.append("Made by `scripts/report.py` from the results below; it reads results only and runs no "
              "simulation.")
    md.append("")
    md += ["| folder | matrix | cells | ok | diverged | failed | missing | complete | interrupted |",
           "|---|---|---:|---:|---:|---:|---:|---|---|"]
    for f in rep.folders:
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
    md += [f"| {label} | {text} |" for label, text in context_rows(rep.folders)]
    md.append("")


def failures_section(rep):
    """Every cell whose status is not ok, with its parameters and the reason; then every cell that
    finished with a warning (the run's own checks, e.g. a rise of mechanical energy)."""
    md = rep.md
    cells = [c for f in rep.folders for c in f.cells]
    bad = [c for c in cells if c.status != "ok"]
    warned = [c for c in cells if c.status == "ok" and c.warnings]
    md += ["## Cells that did not finish", ""]
    if not bad:
        md += ["None: every cell's status is `ok`.", ""]
    else:
        _failure_table(md, bad)
    md += ["## Cells that finished with a warning", ""]
    if not warned:
        md += ["None.", ""]
        return
    md += [f"{len(warned)} of {len(cells)} cells.", "",
           "| cell | scenario | solver | warning |", "|---|---|---|---|"]
    for c in warned:
        text = "; ".join(f"{w.get('kind', '?')}: {w.get('message', '')}" for w in c.warnings)
        md.append(f"| `{md_escape(c.id)}` | {md_escape(c.scenario)} | {md_escape(variant_label(c))} | {md_escape(text)} |")
    md.append("")


def _failure_table(md, bad):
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

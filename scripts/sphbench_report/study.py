"""What the study sections share: solver variants from the swept solver axes, scenes, seeds, costs."""
import json

from .load import REPEAT_PARAMETERS, config_label, number, varying_keys
from .text import mean_std


def swept_solver_parameters(cell):
    """{parameter: value} of the solver axes of the cell's matrix that apply to its solver
    (`solver.<name>.<p>` and `solver.*.<p>`; the matrix leaves out the axes a solver lacks)."""
    out = {}
    for k, v in cell.parameters.items():
        if not k.startswith("solver.") or k.count(".") < 2:
            continue
        target, p = k[len("solver."):].split(".", 1)
        if target in ("*", cell.solver):
            out[p] = v
    return out


def variant_key(cell, exclude=()):
    """(solver, ((parameter, value), ...)): the cell's solver and its swept solver parameters
    other than `exclude`, what tells one curve or row of a study from another."""
    params = swept_solver_parameters(cell)
    return (cell.solver, tuple(sorted((p, str(v)) for p, v in params.items() if p not in exclude)))


def variant_text(key):
    solver, params = key
    return solver + ("" if not params else " " + ", ".join(f"{p}={v}" for p, v in params))


def scene_key(cell, drop=()):
    """(scenario, ((axis, value), ...)): the cell's scenario and its non-solver axis values other
    than the repeat, the seed and `drop` (what the cells of one panel or table share)."""
    items = []
    for k, v in cell.parameters.items():
        if k == "solver" or k.startswith("solver.") or k in REPEAT_PARAMETERS or k in drop:
            continue
        items.append((k, json.dumps(v, sort_keys=True)))
    return (cell.scenario, tuple(sorted(items)))


def scene_labels(keys):
    """{scene key: label}: the scenario, with the axis values that differ between its scenes."""
    varying = varying_keys(keys)
    return {key: config_label(key, varying) for key in keys}


def ordered(groups):
    """The keys of {key: [cells]} in the order of their first cell (the matrix's order, so that
    solvers come in the registry's order)."""
    return sorted(groups, key=lambda k: min(c.order for c in groups[k]))


def scenes_of(cells, drop=()):
    """[(scene key, label, [cells])] in the matrix's order: the cells grouped by scene_key."""
    scenes = {}
    for c in cells:
        scenes.setdefault(scene_key(c, drop), []).append(c)
    labels = scene_labels(list(scenes))
    return [(key, labels[key], scenes[key]) for key in ordered(scenes)]


def divergence_time(cell):
    """The simulated time at which a diverged cell stopped (failed_at, else its summary's
    sim_time); None for any other cell."""
    if cell.status != "diverged" or cell.result is None:
        return None
    t = number(cell.result.get("failed_at"))
    return t if t is not None else cell.summary("sim_time")


def wall_per_sim_second(cell):
    """Wall seconds per simulated second of the run (up to its end or its divergence)."""
    wall, sim = cell.summary("wall_s"), cell.summary("sim_time")
    return wall / sim if wall is not None and sim else None


def evaluations_per_sim_second(cell):
    """Pressure evaluations per simulated second, machine-independent: (iterations_avg +
    divergence_iterations_avg + rejected_iterations / steps) / dt_avg (the iterations of solves
    that step rejection threw away are work too), where a step without pressure iterations (an
    explicit solver: iterations_avg 0) counts as one evaluation (one pressure computation per
    step)."""
    dt = cell.summary("dt_avg")
    if dt is None:
        steps, sim = cell.summary("steps"), cell.summary("sim_time")
        dt = sim / steps if steps and sim else None
    it = cell.summary("iterations_avg")
    if not dt or it is None:
        return None
    it += cell.summary("divergence_iterations_avg") or 0.0
    steps = cell.summary("steps")
    if steps:
        it += (cell.summary("rejected_iterations") or 0.0) / steps
    return max(it, 1.0) / dt


def stats(values):
    """mean_std of the values that are numbers."""
    return mean_std([v for v in values if v is not None])


def status_text(cells):
    """'ok' when every cell is, else e.g. '1/3 diverged (t = 0.41 s)'."""
    n = len(cells)
    bad = [c for c in cells if c.status != "ok"]
    if not bad:
        return "ok" if n == 1 else f"ok ({n}/{n})"
    parts = []
    for status in sorted({c.status for c in bad}):
        group = [c for c in bad if c.status == status]
        text = f"{len(group)}/{n} {status}"
        ts = sorted(t for t in (divergence_time(c) for c in group) if t is not None)
        if ts:
            text += " (t = " + ", ".join(f"{t:.3g}" for t in ts) + " s)"
        parts.append(text)
    return "; ".join(parts)


def add_section(rep, name, title, caption, text, csv, plot=None):
    """Writes a study section: NAME.md (text) and NAME.csv, NAME.png when plot(path) draws it,
    and report.md's part: the title, the figure, the caption and the text's tables (their
    headings one level down)."""
    head = ["## " + title, ""]
    if plot is not None:
        plot(rep.path(name + ".png"))
        rep.written.append(name + ".png")
        head += [f"![{name}]({name}.png)", ""]
    rep.write(name + ".md", text + "\n")
    rep.write(name + ".csv", csv)
    rep.md += head + [caption, ""]
    body = text.split("\n")
    rep.md += ["#" + l if l.startswith("#") else l for l in body[2:]]
    rep.md.append("")

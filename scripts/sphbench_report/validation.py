"""Validation: the Martin & Moyce (1952) dam break and the hydrostatic tank, via validate_front.py."""
import csv
import io
import os
import sys

from .load import variant_label
from .style import MARKERS, below_legend, pyplot, save, solver_styles
from .text import csv_number, md_escape

VALIDATION_PREFIXES = ("dam_break_mm", "hydrostatic")


def validate_front_module():
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # scripts/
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
    # Solvers in the order the matrices list them (the registry's, for "solver": "all").
    rank = {}
    for c in sorted(cells, key=lambda c: c.order):
        rank.setdefault(c.solver, len(rank))
    for kind in ("front", "hydrostatic"):
        out[kind].sort(key=lambda r: (r["cell"].scenario, rank[r["cell"].solver], r["label"],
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


def plot_validation_front(v, path):
    plt = pyplot()
    rows = v["front"]
    scenarios = sorted({r["cell"].scenario for r in rows})
    shift = v["shift"]
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(11, 4.2 * len(scenarios)), squeeze=False)
    colour, style = solver_styles(rows)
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
    save(fig, path)


def plot_validation_hydrostatic(v, path):
    plt = pyplot()
    rows = v["hydrostatic"]
    scenarios = sorted({r["cell"].scenario for r in rows})
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(11, 4.2 * len(scenarios)), squeeze=False)
    colour, style = solver_styles(rows)
    res = sorted({round(r["resolution"], 6) for r in rows}, reverse=True)
    for i, sc in enumerate(scenarios):
        rs = [r for r in rows if r["cell"].scenario == sc]
        H = max(r["comparison"]["H"] for r in rs)
        pH = max(r["comparison"]["rho0_g_H"] for r in rs)
        ax, ax2 = axes[i]
        ax.plot([pH / 1000, 0], [0, H], "k-", linewidth=1, label="ρ0 g (H − y)")
        for r in rs:
            probes = [q for q in r["comparison"]["probes"] if q["rel_error"] is not None]
            m = MARKERS[res.index(round(r["resolution"], 6)) % len(MARKERS)]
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
    save(fig, path)


def section(rep):
    """The validation numbers and figures, from the validation cells of the folders that feed it."""
    vcells = [c for f in rep.folders if feeds_validation(f) for c in f.cells if is_validation_cell(c)]
    if not vcells:
        return
    v = build_validation(vcells)
    md = rep.md
    md += ["## Validation", ""]
    if v["front"] or v["hydrostatic"]:
        rep.write("validation.md", "# Validation\n\n" + validation_markdown(v))
        rep.write("validation.csv", validation_csv(v))
        md += ["Numbers: [validation.md](validation.md), [validation.csv](validation.csv) (full precision).", ""]
    if v["front"]:
        plot_validation_front(v, rep.path("validation_front.png"))
        rep.written.append("validation_front.png")
        md += ["![validation_front](validation_front.png)", "",
               "Surge front Z = x_front / a against T = t √(2g/a): the experiment's points (circles) and one "
               f"line per solver (colour) and resolution (line style); left with T as is, right with the "
               f"simulation shifted by +{v['shift']} in T.", ""]
    if v["hydrostatic"]:
        plot_validation_hydrostatic(v, rep.path("validation_hydrostatic.png"))
        rep.written.append("validation_hydrostatic.png")
        md += ["![validation_hydrostatic](validation_hydrostatic.png)", "",
               "Hydrostatic tank: each probe's pressure (mean over the last fifth of the run) against its height, "
               "with the analytic line ρ0 g (H − y) (left), and its relative error (right); one marker per solver "
               "(colour) and resolution (shape).", ""]
    md += [validation_markdown(v)]

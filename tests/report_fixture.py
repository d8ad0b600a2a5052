"""Shared fixture of the report tests (tests/test_report*.py, tests/test_compare.py): result folders
made with the built program, and expectations computed from the result files independently of
the report package. Not a test file itself (CTest registers tests/test_*.py).

The tests run as `/usr/bin/python3 tests/test_report_tables.py` (and so on) with the environment
    SPHBENCH             path of the sphbench binary
    SPHBENCH_SOURCE_DIR  the repository root
By hand:
    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_report.py
KEEP_TMP=1 keeps the fixture's folder.

The folders are made on first use (folder(name)), once per test process, in a temporary folder:
`sphbench run` on tiny scenarios (0.02 s of simulated time, one thread) into matrix folders whose
`matrix.json` index is written here in the format of `sphbench matrix`:
    hydro/   hydrostatic_2d, particles 300 and 600, pcisph and pcisph_splash with each
             error_term (density, divergence, max), 2 repeats with jitter (seeds 1, 2); one
             classic cell that diverges (dt_max 2 ms), one missing cell, one failed cell
    splash/  splash_2d and splash_3d, pcisph and pcisph_splash, one repeat, 2 snapshots each
    valid/   the validation section: dam_break_mm_2d at 10 particles across a (the whole
             0.19 s) and hydrostatic_2d at 10 rows (0.3 s), every solver, and one dam break cut
             short (not compared); its index has the validation matrices' empty report block
    five/, studies/, ablation2/   `sphbench matrix` on tiny splash_2d matrices (STUDY_MATRICES):
             every solver side by side; the work-precision and stability axes; error_term x
             pressure_update
Static fixtures of other schema versions are in tests/data/report/.
"""
import csv
import glob
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

SOURCE_DIR = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..")))
SPHBENCH = os.path.abspath(os.environ.get("SPHBENCH") or os.path.join(SOURCE_DIR, "build", "release", "benchmarks", "sphbench"))
PYTHON = "/usr/bin/python3"
SCRIPTS = os.path.join(SOURCE_DIR, "scripts")
REPORT = os.path.join(SCRIPTS, "report.py")
COMPARE = os.path.join(SCRIPTS, "compare.py")
DATA = os.path.join(SOURCE_DIR, "tests", "data", "report")
SCENARIOS = os.path.join(SOURCE_DIR, "scenarios")
TIMEOUT = 120

_tmp = None  # the fixture's root folder, made on first use
CELLS = {}  # folder name -> list of index entries, as written

# The package, for the tests that call it directly.
if SCRIPTS not in sys.path:
    sys.path.insert(0, SCRIPTS)


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT, **kw)


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def save(path, doc):
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)



def run_cell(folder, cid, scenario, solver, sets):
    out = os.path.join(folder, cid + ".json")
    args = [SPHBENCH, "run", os.path.join(SCENARIOS, scenario + ".json"), "--solver", solver, "--threads", "1",
            "--quiet", "--out", out]
    for k, v in sets.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    p = run(args)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(args)}: exit {p.returncode}: {p.stderr}")
    return load(out)


def write_index(folder, name, axes, report, entries, context):
    doc = {"schema": "sphbench.matrix_index/1", "name": name, "matrix_file": "(written by tests/report_fixture.py)",
           "context": context, "axes": axes, "complete": all(e["status"] in ("ok", "diverged") for e in entries),
           "interrupted": False, "cells": entries}
    if report is not None:
        doc["report"] = report
    save(os.path.join(folder, "matrix.json"), doc)


def entry(index, cid, scenario, solver, dim, repeat, seed, params, status, reason=None):
    e = {"id": cid, "index": index, "scenario": scenario, "scenario_file": f"scenarios/{scenario}.json",
         "solver": solver, "dimension": dim, "repeat": repeat, "seed": seed, "threads": 1,
         "parameters": dict(params, solver=solver), "file": cid + ".json", "status": status}
    if reason:
        e["reason"] = reason
    return e


def make_hydro(folder):
    os.makedirs(folder)
    entries = []
    # The ablation matrices' operating point: the paper's 1% and its e_div at every particle.
    common = {"time.end": 0.02, "measure.every": 1, "jitter": 0.05, "solver.pcisph.max_density_error": 0.01,
              "solver.pcisph_splash.max_density_error": 0.01, "solver.pcisph_splash.divergence_where": "all"}
    context = None
    for particles in (300, 600):
        for solver, term in (("pcisph", None), ("pcisph_splash", "density"), ("pcisph_splash", "divergence"),
                             ("pcisph_splash", "max")):
            for rep in (0, 1):
                params = dict(common, particles=particles)
                if term:
                    params["solver.pcisph_splash.error_term"] = term
                cid = f"hydrostatic_2d-{solver}" + (f"-error_term={term}" if term else "") + f"-particles={particles}-t1-r{rep}"
                r = run_cell(folder, cid, "hydrostatic_2d", solver, dict(params, seed=rep + 1))
                context = context or r["context"]
                entries.append(entry(len(entries), cid, "hydrostatic_2d", solver, 2, rep, rep + 1, params, r["status"]))
    # A classic cell that diverges: hydrostatic_2d at its 5 ms dt_max without iteration adaptation
    # or step rejection (from p = 0 at 5 ms the first solves stop at 100 iterations and the fluid
    # falls through the floor within 0.02 s).
    params = {"time.end": 0.04, "time.adapt": "none", "time.max_rejections": 0, "measure.every": 1}
    cid = "hydrostatic_2d-pcisph-adapt=none-max_rejections=0-t1-r0"
    r = run_cell(folder, cid, "hydrostatic_2d", "pcisph", params)
    assert r["status"] == "diverged", r["status"]
    entries.append(entry(len(entries), cid, "hydrostatic_2d", "pcisph", 2, 0, 0, params, "diverged", r["reason"]))
    entries.append(entry(len(entries), "hydrostatic_2d-pcisph-particles=1200-t1-r0", "hydrostatic_2d", "pcisph", 2,
                         0, 0, dict(common, particles=1200), "missing"))
    entries.append(entry(len(entries), "hydrostatic_2d-wcsph-t1-r0", "hydrostatic_2d", "wcsph", 2, 0, 0, common,
                         "failed", "sphbench exited with status 3"))
    axes = {"solver": ["pcisph", "pcisph_splash"], "solver.pcisph_splash.error_term": ["density", "divergence", "max"],
            "particles": [300, 600], "time.end": [0.02], "measure.every": [1], "jitter": [0.05], "repeats": 2}
    write_index(folder, "hydro", axes, {"tables": ["table1", "table2"], "plots": ["figure3", "figure4", "ablation"]},
                entries, context)
    CELLS["hydro"] = entries


def make_splash(folder):
    os.makedirs(folder)
    entries = []
    context = None
    for scenario, dim, particles in (("splash_2d", 2, 400), ("splash_3d", 3, 500)):
        for solver in ("pcisph", "pcisph_splash"):
            params = {"particles": particles, "time.end": 0.02, "measure.snapshots": [0.01, 0.02]}
            cid = f"{scenario}-{solver}-particles={particles}-t1-r0"
            r = run_cell(folder, cid, scenario, solver, params)
            context = context or r["context"]
            entries.append(entry(len(entries), cid, scenario, solver, dim, 0, 0, params, r["status"]))
    axes = {"solver": ["pcisph", "pcisph_splash"], "time.end": [0.02], "measure.snapshots": [[0.01, 0.02]]}
    write_index(folder, "splash", axes, {"tables": ["table1", "table2"], "plots": ["figure3", "figure4", "snapshots"]},
                entries, context)
    CELLS["splash"] = entries


VALID_SOLVERS = ("wcsph", "pcisph", "pcisph_splash")


def make_valid(folder):
    os.makedirs(folder)
    entries = []
    context = None
    cells = [("dam_break_mm_2d", s, {"particles": 200}) for s in VALID_SOLVERS]
    cells += [("hydrostatic_2d", s, {"spacing": 0.05, "time.end": 0.3}) for s in VALID_SOLVERS]
    cells.append(("dam_break_mm_2d", "pcisph", {"particles": 200, "time.end": 0.1}))  # too short: not compared
    for scenario, solver, params in cells:
        cid = f"{scenario}-{solver}-" + "-".join(f"{k}={v}" for k, v in params.items()) + "-t1-r0"
        r = run_cell(folder, cid, scenario, solver, params)
        context = context or r["context"]
        entries.append(entry(len(entries), cid, scenario, solver, 2, 0, 0, params, r["status"]))
    write_index(folder, "valid", {"solver": list(VALID_SOLVERS)}, {"tables": [], "plots": []}, entries, context)
    CELLS["valid"] = entries


# The study folders: real `sphbench matrix` runs of tiny matrices on splash_2d (300 particles,
# 0.5 s, one thread), each with the report block of its bundled counterpart.
TINY = {"particles": [300], "time.end": [0.5], "measure.snapshots": [[]], "threads": [1]}
STUDY_MATRICES = {
    # Every solver at CFL 1.0 with dt_max 50 ms: the two PCISPH solvers diverge (at 0.35-0.4 s).
    "five": {"axes": dict(TINY, **{"solver": "all", "time.cfl": [1.0], "time.dt_max": [0.05]}),
             "report": {"tables": ["solvers"]}},
    # Two tolerances (two sound speeds for wcsph) at two CFL numbers, 2 seeds of a 1% jitter.
    "studies": {"axes": dict(TINY, **{"solver": "all", "solver.*.max_density_error": [0.01, 0.001],
                                      "solver.wcsph.c": [20, 40], "time.cfl": [0.2, 1.0],
                                      "time.dt_max": [0.05], "jitter": [0.01], "repeats": 2}),
                "report": {"tables": ["work_precision", "stability"], "plots": ["work_precision", "stability"]}},
    # pcisph_splash's error_term x pressure_update at CFL 0.5, 2 seeds.
    "ablation2": {"axes": dict(TINY, **{"solver": ["pcisph_splash"],
                                        "solver.pcisph_splash.error_term": ["density", "divergence", "max"],
                                        "solver.pcisph_splash.pressure_update": ["accumulate", "assign"],
                                        "time.cfl": [0.5], "time.dt_max": [0.05], "jitter": [0.01],
                                        "repeats": 2}),
                  "report": {"plots": ["ablation"]}},
}


def make_study(name, path):
    """Runs the tiny matrix STUDY_MATRICES[name] with `sphbench matrix` into `path`."""
    spec = STUDY_MATRICES[name]
    doc = {"schema": "sphbench.matrix/1", "name": name, "description": "tests/report_fixture.py",
           "scenarios": [os.path.join(SCENARIOS, "splash_2d.json")], "axes": spec["axes"], "report": spec["report"]}
    mpath = os.path.join(tmp(), name + ".matrix.json")
    save(mpath, doc)
    p = subprocess.run([SPHBENCH, "matrix", mpath, "--out-dir", path, "--quiet"], capture_output=True, text=True,
                       timeout=600)
    if p.returncode not in (0, 1):  # 1: some cell diverged (still a complete matrix)
        raise RuntimeError(f"sphbench matrix {mpath}: exit {p.returncode}: {p.stderr[-2000:]}")
    CELLS[name] = load(os.path.join(path, "matrix.json"))["cells"]


MAKERS = {"hydro": make_hydro, "splash": make_splash, "valid": make_valid}
MAKERS.update({name: (lambda n: lambda path: make_study(n, path))(name) for name in STUDY_MATRICES})


def require_program():
    """Raises unless the sphbench program is there (the fixture runs it)."""
    if not os.access(SPHBENCH, os.X_OK):
        raise RuntimeError(f"no sphbench program at {SPHBENCH} (set SPHBENCH)")


def tmp():
    """The fixture's root folder (made on first use)."""
    global _tmp
    if _tmp is None:
        _tmp = tempfile.mkdtemp(prefix="sphbench_test_report_")
    return _tmp


def folder(name):
    """The path of the fixture folder `name` (hydro, splash, valid), made on first use."""
    path = os.path.join(tmp(), name)
    if name not in CELLS:
        require_program()
        shutil.rmtree(path, ignore_errors=True)
        MAKERS[name](path)
    return path


def cleanup():
    """Removes the fixture's folder (unless KEEP_TMP is set): call it from tearDownModule."""
    if _tmp and not os.environ.get("KEEP_TMP"):
        shutil.rmtree(_tmp, ignore_errors=True)


_reports = {}


def report_of(*names):
    """(process, out folder) of report.py on the fixture folders `names`, made once."""
    if names not in _reports:
        out = os.path.join(tmp(), "report_" + "_".join(names))
        _reports[names] = (report(*[folder(n) for n in names], "--out", out), out)
    return _reports[names]


def copy_folder(name, new_name):
    dst = os.path.join(tmp(), new_name)
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(folder(name), dst)
    return dst


def result_files(folder):
    return [p for p in glob.glob(os.path.join(folder, "*.json")) if os.path.basename(p) != "matrix.json"]


def report(*args):
    return run([PYTHON, REPORT] + list(args))


def compare(*args):
    return run([PYTHON, COMPARE] + list(args))


def matrix_available():
    if not os.path.isfile(os.path.join(SCENARIOS, "matrices", "smoke.json")):
        return False
    try:
        return run([SPHBENCH, "matrix", "--help"]).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


# Expected tables, computed here from the result files and the index (independently of the report).

def expected_groups(folder):
    """{frozenset of classic ids | improved ids: (classic ids, improved ids)} of the table rows:
    classic = pcisph, improved = pcisph_splash with error_term max; a group is every cell with
    the same scenario and parameters apart from solver, error_term and repeat; only ok cells."""
    index = load(os.path.join(folder, "matrix.json"))
    groups = {}
    for e in index["cells"]:
        path = os.path.join(folder, e["file"])
        if not os.path.isfile(path):
            continue
        r = load(path)
        if r["status"] != "ok":
            continue
        params = {k: v for k, v in e["parameters"].items() if k != "solver" and not k.endswith(".error_term")}
        if e["solver"] == "pcisph":
            kind = "classic"
        elif e["solver"] == "pcisph_splash" and r["run"]["parameters"]["error_term"] == "max":
            kind = "improved"
        else:
            continue
        key = (e["scenario"], e["threads"], json.dumps(params, sort_keys=True))
        groups.setdefault(key, {"classic": set(), "improved": set()})[kind].add(e["id"])
    return list(groups.values())


def window_values(folder, ids, metric, window):
    """The window's value of each cell, for the cells that took steps in that window (the
    others write 0 there, which is no measurement)."""
    out = []
    for cid in sorted(ids):
        s = [x for x in load(os.path.join(folder, cid + ".json"))["samples"] if x["window"] == window][0]
        if s["steps"] > 0:
            out.append(s[metric])
    return out


def mean_std(values):
    if len(values) == 1:
        return values[0], None
    return statistics.fmean(values), statistics.stdev(values)


def read_csv(path):
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def md_table_rows(path):
    """{(group heading, window): [cells]} of a table*.md."""
    rows, heading = {}, None
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("## "):
                heading = line[3:].strip()
            elif line.startswith("| ") and heading:
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                if cells[0].isdigit():
                    rows[(heading, int(cells[0]))] = cells
    return rows

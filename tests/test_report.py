#!/usr/bin/python3
"""Tests of scripts/report.py and scripts/compare.py on real results of the built program.

CTest runs it as `/usr/bin/python3 tests/test_report.py` with the environment
    SPHBENCH             path of the sphbench binary
    SPHBENCH_SOURCE_DIR  the repository root
By hand:
    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_report.py

The fixture is made once, in a temporary folder: `sphbench run` on tiny scenarios (0.02 s of
simulated time, one thread) into two matrix folders whose `matrix.json` index is written here
in the format of `sphbench matrix`:
    hydro/   hydrostatic_2d, particles 300 and 600, pcisph and pcisph_splash with each
             error_term (density, divergence, max), 2 repeats with jitter (seeds 1, 2); one
             classic cell that diverges (dt_max 2 ms), one missing cell, one failed cell
    splash/  splash_2d and splash_3d, pcisph and pcisph_splash, one repeat, 2 snapshots each
    valid/   the validation section: dam_break_mm_2d at 10 particles across a (the whole
             0.19 s) and hydrostatic_2d at 10 rows (0.3 s), every solver, and one dam break cut
             short (not compared); its index has the validation matrices' empty report block
When the program has `sphbench matrix` and scenarios/matrices/smoke.json exists, the smoke
matrix is run as well and its report is checked the same way.
Static fixtures of other schema versions are in tests/data/report/.
"""
import csv
import glob
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import unittest

SOURCE_DIR = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..")))
SPHBENCH = os.path.abspath(os.environ.get("SPHBENCH") or os.path.join(SOURCE_DIR, "build", "release", "benchmarks", "sphbench"))
PYTHON = "/usr/bin/python3"
REPORT = os.path.join(SOURCE_DIR, "scripts", "report.py")
COMPARE = os.path.join(SOURCE_DIR, "scripts", "compare.py")
DATA = os.path.join(SOURCE_DIR, "tests", "data", "report")
SCENARIOS = os.path.join(SOURCE_DIR, "scenarios")
TIMEOUT = 120

TMP = None  # the fixture's root folder
CELLS = {}  # folder name -> list of index entries, as written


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
    doc = {"schema": "sphbench.matrix_index/1", "name": name, "matrix_file": "(written by tests/test_report.py)",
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
    common = {"time.end": 0.02, "measure.every": 1, "jitter": 0.05}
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
    # A classic cell that diverges: the README's hydrostatic_2d at dt_max 2 ms.
    params = {"time.end": 0.04, "time.dt_max": 0.002, "measure.every": 1}
    cid = "hydrostatic_2d-pcisph-dt_max=0.002-t1-r0"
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


def setUpModule():
    global TMP
    if not os.access(SPHBENCH, os.X_OK):
        raise RuntimeError(f"no sphbench program at {SPHBENCH} (set SPHBENCH)")
    TMP = tempfile.mkdtemp(prefix="sphbench_test_report_")
    make_hydro(os.path.join(TMP, "hydro"))
    make_splash(os.path.join(TMP, "splash"))
    make_valid(os.path.join(TMP, "valid"))


def tearDownModule():
    if TMP and not os.environ.get("KEEP_TMP"):
        shutil.rmtree(TMP, ignore_errors=True)


def copy_folder(name, new_name):
    dst = os.path.join(TMP, new_name)
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(os.path.join(TMP, name), dst)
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


# ----------------------------------------------------------------------------------------------
# Expected tables, computed here from the result files and the index (independently of report.py)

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


class ReportTest(unittest.TestCase):
    maxDiff = None

    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(TMP, "report")
        cls.proc = report(os.path.join(TMP, "hydro"), os.path.join(TMP, "splash"), "--out", cls.out)

    def test_runs_and_writes_every_kind(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        for name in ("report.md", "table1.md", "table1.csv", "table2.md", "table2.csv", "figure3.png",
                     "figure4.png", "ablation.png", "ablation.csv", "ablation.md"):
            path = os.path.join(self.out, name)
            self.assertTrue(os.path.isfile(path) and os.path.getsize(path) > 0, name)
        snaps = sorted(os.path.basename(p) for p in glob.glob(os.path.join(self.out, "snapshots_*.png")))
        self.assertEqual(len(snaps), 2, snaps)  # splash_2d and splash_3d
        with open(os.path.join(self.out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        for link in ["table1.md", "table1.csv", "table2.csv", "figure3.png", "figure4.png", "ablation.png"] + snaps:
            self.assertIn(f"({link})", md)
        for png in glob.glob(os.path.join(self.out, "*.png")):
            with open(png, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", png)

    def test_table_numbers_equal_results(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        for name, metric in (("table1", "fps"), ("table2", "density_error_avg")):
            rows = read_csv(os.path.join(self.out, name + ".csv"))
            md = md_table_rows(os.path.join(self.out, name + ".md"))
            expected = expected_groups(os.path.join(TMP, "hydro")) + expected_groups(os.path.join(TMP, "splash"))
            seen = []
            for row in rows:
                classic, improved = set(row["classic_cells"].split()), set(row["improved_cells"].split())
                self.assertIn({"classic": classic, "improved": improved}, expected, row)
                seen.append((frozenset(classic), frozenset(improved)))
                w = int(row["window"])
                for kind, ids in (("classic", classic), ("improved", improved)):
                    folder = os.path.join(TMP, "hydro" if ids and next(iter(ids)).startswith("hydro") else "splash")
                    values = window_values(folder, ids, metric, w)
                    self.assertEqual(int(row[kind + "_n"]), len(values))
                    if not values:
                        self.assertEqual(row[kind + "_mean"], "")
                        continue
                    m, s = mean_std(values)
                    got_m = float(row[kind + "_mean"])
                    if len(values) == 1:
                        self.assertEqual(got_m, m, (name, row))  # the very number of the result file
                        self.assertEqual(row[kind + "_std"], "")
                    else:
                        self.assertTrue(math.isclose(got_m, m, rel_tol=1e-12, abs_tol=0), (name, row, m))
                        self.assertTrue(math.isclose(float(row[kind + "_std"]), s, rel_tol=1e-9, abs_tol=1e-300),
                                        (name, row, s))
                    # The Markdown shows the same number to 4 significant digits.
                    mdrow = [v for (h, win), v in md.items() if win == w and h.startswith(row["group"])]
                    self.assertTrue(mdrow, (row["group"], w, list(md)[:5]))
                    text = mdrow[0][2 if kind == "classic" else 3]
                    shown = re.match(r"^(\S+)", text).group(1)
                    if m == 0:
                        self.assertEqual(shown, "0")
                    else:
                        self.assertEqual(float(shown), float(format(m, ".4g")), (name, row["group"], w, kind, text))
            # Every expected group has all its windows, 9 per group.
            for g in expected:
                key = (frozenset(g["classic"]), frozenset(g["improved"]))
                self.assertEqual(seen.count(key), 9, (name, key))

    def test_paper_values_and_failures_in_markdown(self):
        with open(os.path.join(self.out, "table1.md"), encoding="utf-8") as f:
            t1 = f.read()
        with open(os.path.join(self.out, "table2.md"), encoding="utf-8") as f:
            t2 = f.read()
        self.assertIn("45.5–59.2", t1)
        self.assertIn("45.2–52.2", t1)
        self.assertIn("Taichi", t1)
        self.assertIn("GPU", t1)
        self.assertIn("0.0038–0.0158", t2)
        self.assertIn("0.0034–0.0068", t2)
        with open(os.path.join(self.out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        section = md[md.index("## Cells that did not finish"):]
        for cid, status in (("hydrostatic_2d-pcisph-dt_max=0.002-t1-r0", "diverged"),
                            ("hydrostatic_2d-pcisph-particles=1200-t1-r0", "missing"),
                            ("hydrostatic_2d-wcsph-t1-r0", "failed")):
            line = [l for l in section.splitlines() if cid in l]
            self.assertTrue(line and status in line[0], (cid, status))
        ctx = load(glob.glob(os.path.join(TMP, "hydro", "*r0.json"))[0])["context"]
        for v in (ctx["git_commit"], ctx["cpu"], ctx["real"]):
            self.assertIn(v, md)
        self.assertIn("| threads | `1` |", md)

    def test_ablation_numbers(self):
        rows = read_csv(os.path.join(self.out, "ablation.csv"))
        terms = {(r["error_term"], r["particles"]) for r in rows if r["solver"] == "pcisph_splash"}
        self.assertEqual(terms, {(t, p) for t in ("density", "divergence", "max") for p in ("300", "600")})
        for r in rows:
            ids = r["cells"].split()
            self.assertEqual(int(r["n"]), len(ids))
            for metric in ("density_error_avg", "density_error_max", "fps"):
                values = [load(os.path.join(TMP, "hydro", i + ".json"))["summary"][metric] for i in ids]
                m, s = mean_std(values)
                self.assertTrue(math.isclose(float(r[metric + "_mean"]), m, rel_tol=1e-12), (r, metric))
                if s is not None:
                    self.assertTrue(math.isclose(float(r[metric + "_std"]), s, rel_tol=1e-9, abs_tol=1e-300))

    def test_report_block_limits_items(self):
        out = os.path.join(TMP, "report_splash_only")
        src = copy_folder("splash", "splash_snapshots_only")
        index = load(os.path.join(src, "matrix.json"))
        index["report"] = {"plots": ["snapshots"]}
        index["future_key"] = {"ignored": True}  # keys the reader does not know are ignored
        save(os.path.join(src, "matrix.json"), index)
        p = report(src, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "table1.csv")))
        self.assertEqual(len(glob.glob(os.path.join(out, "snapshots_*.png"))), 2)


class RefusalTest(unittest.TestCase):
    def check_refused(self, folder, pattern):
        for tool in (report, lambda d: compare(d, d)):
            p = tool(folder)
            self.assertEqual(p.returncode, 2, (folder, p.stdout, p.stderr))
            lines = p.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, p.stderr)
            self.assertRegex(lines[0], pattern)

    def test_empty_folder(self):
        d = tempfile.mkdtemp(dir=TMP)
        self.check_refused(d, "no results in " + re.escape(d))

    def test_index_without_results(self):
        d = tempfile.mkdtemp(dir=TMP)
        shutil.copy(os.path.join(TMP, "hydro", "matrix.json"), d)
        self.check_refused(d, "no results in " + re.escape(d))

    def test_missing_folder(self):
        self.check_refused(os.path.join(TMP, "does_not_exist"), "no such folder")

    def test_other_result_version(self):
        d = os.path.join(DATA, "other_result_version")
        self.check_refused(d, re.escape(f"{d} has results of schema sphbench.result/2, this report reads sphbench.result/1"))

    def test_other_index_version(self):
        d = os.path.join(DATA, "other_index_version")
        self.check_refused(d, re.escape(f"{d} has a matrix index of schema sphbench.matrix_index/2, this report reads "
                                        "sphbench.matrix_index/1"))

    def test_result_of_other_version_among_good_ones(self):
        d = copy_folder("splash", "splash_one_v2")
        path = result_files(d)[0]
        doc = load(path)
        doc["schema"] = "sphbench.result/2"
        save(path, doc)
        self.check_refused(d, re.escape(f"{d} has results of schema sphbench.result/2"))

    def test_malformed_result(self):
        d = copy_folder("splash", "splash_malformed")
        path = result_files(d)[0]
        with open(path, "w") as f:
            f.write("{not json")
        self.check_refused(d, re.escape(path) + ": not valid JSON")


def scale_fps(folder, factor):
    for path in result_files(folder):
        doc = load(path)
        doc["summary"]["fps"] *= factor
        for s in doc["samples"]:
            s["fps"] *= factor
        save(path, doc)


def set_fps(folder, by_repeat):
    for path in result_files(folder):
        doc = load(path)
        rep = int(re.search(r"-r([0-9]+)\.json$", path).group(1))
        doc["summary"]["fps"] = by_repeat[rep]
        save(path, doc)


def compare_json(base, new, *extra):
    p = compare(base, new, "--json", *extra)
    return p.returncode, (json.loads(p.stdout) if p.stdout.strip() else None), p


class CompareTest(unittest.TestCase):
    def test_identical_pair_passes(self):
        hydro = os.path.join(TMP, "hydro")
        p = compare(hydro, hydro)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("no change", p.stdout)
        twin = copy_folder("hydro", "hydro_copy")
        rc, r, p = compare_json(hydro, twin)
        self.assertEqual(rc, 0, p.stdout)
        self.assertEqual((r["slowdowns"], r["accuracy_changes"]), (0, 0))
        timed = [e for e in r["speed"] if e["ratio"] is not None]
        self.assertEqual(len(timed), 8)  # 2 particle counts x 4 solver variants; the diverged cell is not timed
        self.assertTrue(all(e["ratio"] == 1.0 and e["n"] == 2 for e in timed))

    def test_planted_slowdown_is_flagged(self):
        # Single repeats: the threshold alone decides, a halving is always flagged.
        base = os.path.join(TMP, "splash")
        slow = copy_folder("splash", "splash_slow")
        scale_fps(slow, 0.5)
        rc, r, p = compare_json(base, slow)
        self.assertEqual(rc, 1, p.stdout)
        self.assertEqual(r["slowdowns"], 4)
        self.assertEqual(r["accuracy_changes"], 0, r["accuracy"])
        p = compare(base, slow)
        self.assertEqual(p.returncode, 1)
        self.assertIn("SLOWER", p.stdout)
        # Two repeats: flagged unless the baseline repeats' own spread is so large (> 25 %) that a
        # halving is within the noise (tiny runs on a busy machine can be that noisy).
        base = os.path.join(TMP, "hydro")
        slow = copy_folder("hydro", "hydro_slow")
        scale_fps(slow, 0.5)
        rc, r, p = compare_json(base, slow)
        expected = 0
        for e in r["speed"]:
            if e["ratio"] is None:
                continue
            self.assertTrue(math.isclose(e["ratio"], 0.5, rel_tol=1e-12), e)
            bf = e["baseline_fps"]
            spread = statistics.stdev(bf) / statistics.fmean(bf)
            self.assertTrue(math.isclose(e["baseline_spread"], spread, rel_tol=1e-9), e)
            self.assertEqual(e["slowdown"], 0.5 < 1 - max(0.1, 2 * spread), e)
            expected += e["slowdown"]
        self.assertEqual(r["slowdowns"], expected)
        self.assertEqual(r["accuracy_changes"], 0, r["accuracy"])
        self.assertEqual(rc, 1 if expected else 0, p.stdout)

    def test_shard_against_whole_baseline(self):
        # A folder whose index lists cells it has no result for (another shard's) compares the
        # cells it has and lists the rest as not compared: neither a slowdown nor a change.
        base = os.path.join(TMP, "splash")
        shard = copy_folder("splash", "splash_shard")
        files = result_files(shard)
        self.assertGreater(len(files), 1)
        os.remove(files[0])
        dropped = os.path.basename(files[0])[:-len(".json")]
        for a, b in ((base, shard), (shard, base)):
            rc, r, p = compare_json(a, b)
            self.assertEqual(rc, 0, p.stdout)
            self.assertEqual((r["slowdowns"], r["accuracy_changes"]), (0, 0), r["accuracy"])
            self.assertIn(dropped, [e["cell"] for e in r["not_compared"]])
            self.assertNotIn(dropped, [c for e in r["speed"] for c in e["cells"]])
        # A planted change in a cell both have is still found.
        doc = load(files[1])
        doc["summary"]["density_error_avg"] = 2 * (doc["summary"]["density_error_avg"] or 1.0) + 1.0
        save(files[1], doc)
        rc, r, p = compare_json(base, shard)
        self.assertEqual((rc, r["accuracy_changes"]), (1, 1), p.stdout)

    def test_noise_aware(self):
        quiet = copy_folder("hydro", "hydro_quiet")
        noisy = copy_folder("hydro", "hydro_noisy")
        new = copy_folder("hydro", "hydro_new")
        set_fps(quiet, {0: 100.0, 1: 104.0})   # spread 2.8 %: limit 0.9
        set_fps(noisy, {0: 100.0, 1: 150.0})   # spread 28 %: limit 0.43
        set_fps(new, {0: 80.0, 1: 82.0})       # ratio 81 / 102 = 0.79 or 81 / 125 = 0.65
        rc, r, _ = compare_json(quiet, new)
        self.assertEqual(rc, 1)
        self.assertTrue(all(e["slowdown"] for e in r["speed"] if e["ratio"] is not None))
        rc, r, p = compare_json(noisy, new)
        self.assertEqual(rc, 0, p.stdout)
        self.assertFalse(any(e["slowdown"] for e in r["speed"]))
        # Without repeats the threshold alone decides: 0.85 passes at 0.1, fails at 0.2... the other way.
        single_base = copy_folder("splash", "splash_base")
        single_new = copy_folder("splash", "splash_85")
        set_fps(single_base, {0: 100.0})
        set_fps(single_new, {0: 85.0})
        self.assertEqual(compare(single_base, single_new).returncode, 1)
        self.assertEqual(compare(single_base, single_new, "--threshold", "0.2").returncode, 0)
        # Faster is reported, never flagged.
        self.assertEqual(compare(single_new, single_base).returncode, 0)

    def test_planted_accuracy_change_is_flagged(self):
        base = os.path.join(TMP, "hydro")
        changed = copy_folder("hydro", "hydro_accuracy")
        cid = "hydrostatic_2d-pcisph_splash-error_term=max-particles=300-t1-r1"
        path = os.path.join(changed, cid + ".json")
        doc = load(path)
        doc["summary"]["density_error_avg"] *= 1 + 1e-6
        doc["samples"][3]["iterations_avg"] += 1
        save(path, doc)
        rc, r, p = compare_json(base, changed)
        self.assertEqual(rc, 1, p.stdout)
        self.assertEqual(r["slowdowns"], 0)
        self.assertEqual([a["cell"] for a in r["accuracy"]], [cid])
        self.assertEqual(r["accuracy"][0]["differences"], 2)
        self.assertEqual({d["path"] for d in r["accuracy"][0]["first"]},
                         {"summary.density_error_avg", "samples[3].iterations_avg"})
        text = compare(base, changed).stdout
        self.assertIn("CHANGED " + cid, text)
        self.assertIn("Accuracy", text)

    def test_tiny_and_timing_changes_pass(self):
        base = os.path.join(TMP, "hydro")
        changed = copy_folder("hydro", "hydro_tiny")
        for path in result_files(changed):
            doc = load(path)
            doc["summary"]["density_error_avg"] *= 1 + 1e-12  # below the 1e-9 tolerance
            doc["summary"]["wall_s"] *= 3                     # timing fields are not accuracy
            doc["summary"]["phase_seconds"]["pressure_solve"] *= 3
            doc["series"]["step_wall_s"] = [x * 3 for x in doc["series"]["step_wall_s"]]
            doc["context"]["start_time"] = "2000-01-01T00:00:00Z"
            doc["future_key"] = 1  # unknown keys are ignored
            save(path, doc)
        rc, r, p = compare_json(base, changed)
        self.assertEqual(rc, 0, p.stdout)

    def test_status_change_is_an_accuracy_change(self):
        base = os.path.join(TMP, "hydro")
        changed = copy_folder("hydro", "hydro_diverged")
        cid = "hydrostatic_2d-pcisph-particles=600-t1-r0"
        path = os.path.join(changed, cid + ".json")
        doc = load(path)
        doc["status"], doc["reason"], doc["failed_at"] = "diverged", "planted", 0.01
        save(path, doc)
        rc, r, _ = compare_json(base, changed)
        self.assertEqual(rc, 1)
        self.assertEqual([a["cell"] for a in r["accuracy"]], [cid])
        self.assertEqual(r["accuracy"][0]["status"], ["ok", "diverged"])


class WindowTest(unittest.TestCase):
    """A window without a measured step (measure.every > 1) has no density error, although the
    result file writes 0 there; its fps stays."""

    def test_unmeasured_window_is_no_value(self):
        sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
        from sphbench_report import load as rp_load, tables as rp_tables
        samples = [{"window": w + 1, "t_start": w / 3, "t_end": (w + 1) / 3, "steps": 2, "fps": 10.0 + w,
                    "density_error_avg": d} for w, d in enumerate([0.5, 0.0, 0.7])]
        result = {"schema": "sphbench.result/1", "status": "ok", "run": {"solver": "pcisph", "time": {"end": 1.0}},
                  "summary": {"measured_steps": 2}, "samples": samples,
                  "series": {"t": [0.1, 0.8], "stride": 1}}
        cell = rp_load.Cell("x", {"id": "c", "parameters": {}}, result, "x/c.json")
        self.assertEqual(sorted(rp_tables.window_values(cell, "density_error_avg")), [1, 3])
        self.assertEqual(sorted(rp_tables.window_values(cell, "fps")), [1, 2, 3])
        result["series"]["stride"] = 2  # decimated series: it cannot tell, every window counts
        self.assertEqual(sorted(rp_tables.window_values(cell, "density_error_avg")), [1, 2, 3])
        for s in samples:  # a writer that gives the count per window is believed
            s["measured_steps"] = 0 if s["window"] == 3 else 1
        self.assertEqual(sorted(rp_tables.window_values(cell, "density_error_avg")), [1, 2])


# Independent of scripts/validate_front.py: the experiment's table and the comparisons, from the
# result files.

def experiment_table():
    rows = []
    with open(os.path.join(SOURCE_DIR, "data", "martin_moyce_1952_front.csv"), encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#") or line.startswith("T"):
                continue
            t, z = line.split(",")
            rows.append((float(t), float(z)))
    return rows


def lerp(xs, ys, x):
    if x <= xs[0]:
        return ys[0]
    k = next(i for i in range(1, len(xs)) if xs[i] >= x)
    if xs[k] == xs[k - 1]:
        return ys[k]
    return ys[k - 1] + (ys[k] - ys[k - 1]) * (x - xs[k - 1]) / (xs[k] - xs[k - 1])


def expected_front(result, shift):
    """(RMS, signed largest, its T) of (Z_sim - Z_exp) / Z_exp over the table, Z_sim read at T - shift."""
    run, series = result["run"], result["series"]
    fluid = run["fluid"][0]
    a = fluid["max"][0] - fluid["min"][0]
    g = math.hypot(*run["physics"]["gravity"])
    T = [t * math.sqrt(2 * g / a) for t in series["t"]]
    Z = [(x + run["spacing"] / 2) / a for x in series["front_x"]]
    rel = [(lerp(T, Z, te - shift) - ze) / ze for te, ze in experiment_table()]
    k = max(range(len(rel)), key=lambda i: abs(rel[i]))
    return math.sqrt(sum(r * r for r in rel) / len(rel)), rel[k], experiment_table()[k][0]


def expected_tank(result):
    """(RMS over the probes, bottom error) of the probe pressures averaged over t >= 0.8 sim_time."""
    run, series = result["run"], result["series"]
    g, rho0, H = -run["physics"]["gravity"][1], run["physics"]["rest_density"], run["fluid"][0]["max"][1]
    rows = [k for k, t in enumerate(series["t"]) if t >= 0.8 * result["summary"]["sim_time"]]
    errs = []
    for j, p in enumerate(run["measure"]["probes"]):
        mean = sum(series["probe_pressure"][k][j] for k in rows) / len(rows)
        errs.append(((mean - rho0 * g * (H - p[1])) / (rho0 * g * (H - p[1])), p[1]))
    bottom = min(errs, key=lambda e: e[1])[0]  # the bundled tank's probes are at distinct heights
    return math.sqrt(sum(e * e for e, _ in errs) / len(errs)), bottom


class ValidationReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = os.path.join(TMP, "report_valid")
        cls.proc = report(os.path.join(TMP, "valid"), "--out", cls.out)

    def test_section_files_and_numbers(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        for name in ("validation.md", "validation.csv", "validation_front.png", "validation_hydrostatic.png"):
            self.assertTrue(os.path.isfile(os.path.join(self.out, name)), name)
        self.assertFalse(os.path.exists(os.path.join(self.out, "table1.csv")))  # the empty report block
        rows = read_csv(os.path.join(self.out, "validation.csv"))
        with open(os.path.join(self.out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        section = md[md.index("## Validation"):md.index("## Cells that did not finish")]
        self.assertIn("(validation_front.png)", section)
        self.assertIn("(validation_hydrostatic.png)", section)
        front = [r for r in rows if r["kind"] == "front"]
        tank = [r for r in rows if r["kind"] == "hydrostatic"]
        self.assertEqual([r["solver"] for r in front], list(VALID_SOLVERS))
        self.assertEqual([r["solver"] for r in tank], list(VALID_SOLVERS))
        close = lambda got, want: math.isclose(float(got), want, rel_tol=1e-9, abs_tol=1e-15)  # noqa: E731
        for r in front:
            result = load(os.path.join(TMP, "valid", r["cell"] + ".json"))
            self.assertAlmostEqual(float(r["resolution"]), 10.0, places=6)
            for shift, suffix in ((0.0, ""), (0.175, "_shifted")):
                rms, big, at = expected_front(result, shift)
                self.assertTrue(close(r["rms" + suffix], rms), (r, shift, rms))
                self.assertTrue(close(r["max_signed" + suffix], big), (r, shift, big))
                self.assertEqual(float(r["max_at" + suffix]), at)
                # The Markdown row shows the same numbers in percent, 2 decimals.
                line = [l for l in section.splitlines() if f"`{r['cell']}`" in l][0]
                self.assertIn(f"{100 * rms:.2f}%", line)
                self.assertIn(f"{100 * big:+.2f}% ({at:g})", line)
        for r in tank:
            result = load(os.path.join(TMP, "valid", r["cell"] + ".json"))
            self.assertAlmostEqual(float(r["resolution"]), 10.0, places=6)
            rms, bottom = expected_tank(result)
            self.assertTrue(close(r["rms"], rms), (r, rms))
            self.assertTrue(close(r["bottom_rel_error"], bottom), (r, bottom))
            line = [l for l in section.splitlines() if f"`{r['cell']}`" in l][0]
            self.assertIn(f"{100 * rms:.2f}%", line)
            self.assertIn(f"{100 * bottom:+.2f}%", line)
        # The run that stops before the table's end is listed, not compared.
        short = [e["id"] for e in CELLS["valid"] if "time.end=0.1" in e["id"]][0]
        self.assertNotIn(short, {r["cell"] for r in rows})
        self.assertIn(f"Not compared: `{short}`", section)

    def test_no_section_for_folders_that_limit_the_report(self):
        # hydro/ has hydrostatic_2d cells, but its report block asks for tables and plots only.
        if not os.path.isfile(os.path.join(TMP, "report", "report.md")):
            report(os.path.join(TMP, "hydro"), os.path.join(TMP, "splash"), "--out", os.path.join(TMP, "report"))
        with open(os.path.join(TMP, "report", "report.md"), encoding="utf-8") as f:
            self.assertNotIn("## Validation", f.read())
        self.assertFalse(os.path.exists(os.path.join(TMP, "report", "validation.csv")))


@unittest.skipUnless(matrix_available(), "sphbench matrix or scenarios/matrices/smoke.json not available yet")
class SmokeMatrixTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = os.path.join(TMP, "smoke")
        p = run([SPHBENCH, "matrix", os.path.join(SCENARIOS, "matrices", "smoke.json"), "--out-dir", cls.dir,
                 "--threads", "1"], cwd=TMP)
        if p.returncode != 0:
            raise RuntimeError(f"sphbench matrix smoke.json: exit {p.returncode}: {p.stderr}")
        cls.out = os.path.join(TMP, "smoke_report")
        cls.proc = report(cls.dir, "--out", cls.out)

    def test_report_numbers_equal_results(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        expected = expected_groups(self.dir)
        self.assertTrue(expected)
        rows = read_csv(os.path.join(self.out, "table1.csv")) + read_csv(os.path.join(self.out, "table2.csv"))
        n_fps = len(read_csv(os.path.join(self.out, "table1.csv")))
        for k, row in enumerate(rows):
            metric = "fps" if k < n_fps else "density_error_avg"
            classic, improved = set(row["classic_cells"].split()), set(row["improved_cells"].split())
            self.assertIn({"classic": classic, "improved": improved}, expected)
            for kind, ids in (("classic", classic), ("improved", improved)):
                values = window_values(self.dir, ids, metric, int(row["window"]))
                self.assertEqual(int(row[kind + "_n"]), len(values))
                if not values:
                    continue
                m, _ = mean_std(values)
                got = float(row[kind + "_mean"])
                self.assertTrue(got == m if len(values) == 1 else math.isclose(got, m, rel_tol=1e-12), (row, m))

    def test_compare_identical(self):
        p = compare(self.dir, self.dir)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)

#!/usr/bin/python3
"""Tests of scripts/report.py as a whole (the command line, the files it writes, the matrix's report
block, refusals of bad input, the smoke matrix) and of the package's layout. The sections have
their own files: tests/test_report_tables.py, _ablation, _snapshots, _validation; compare.py is
tests/test_compare.py. The fixture (tests/report_fixture.py) runs the built program: see there
for the environment (SPHBENCH, SPHBENCH_SOURCE_DIR). When the program has `sphbench matrix` and
scenarios/matrices/smoke.json exists, the smoke matrix is run as well and its report is checked.
Static fixtures of other schema versions are in tests/data/report/.
"""
import ast
import glob
import math
import os
import re
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import (DATA, SCENARIOS, SPHBENCH, compare, copy_folder, expected_groups, load,  # noqa: E402
                            matrix_available, mean_std, read_csv, report, result_files, run, save, window_values)


def tearDownModule():
    fx.cleanup()


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.proc, cls.out = fx.report_of("hydro", "splash")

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


    def test_warned_cells_are_listed(self):
        # A cell that finished ok with a warning (the run's energy check) is listed with it; the
        # others are not. The fixture's runs may carry warnings of their own: count them first.
        src = copy_folder("splash", "splash_warned")
        files = sorted(result_files(src))
        before = sum(1 for f in files if load(f).get("warnings"))
        target = next(f for f in files if load(f)["status"] == "ok" and not load(f).get("warnings"))
        r = load(target)
        r["warnings"] = [{"kind": "energy_rise", "message": "mechanical energy rose by 7.5% (planted)"}]
        save(target, r)
        out = os.path.join(fx.tmp(), "report_warned")
        p = report(src, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        section = md.split("## Cells that finished with a warning", 1)[1]
        m = re.search(r"(\d+) of (\d+) cells\.", section)
        self.assertIsNotNone(m, section[:300])
        self.assertEqual(int(m.group(1)), before + 1)
        self.assertIn("energy_rise: mechanical energy rose by 7.5% (planted)", section)
        self.assertIn(r["run"]["scenario"]["name"], section)

    def test_report_block_limits_items(self):
        out = os.path.join(fx.tmp(), "report_splash_only")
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
        d = tempfile.mkdtemp(dir=fx.tmp())
        self.check_refused(d, "no results in " + re.escape(d))

    def test_index_without_results(self):
        d = tempfile.mkdtemp(dir=fx.tmp())
        shutil.copy(os.path.join(fx.folder("hydro"), "matrix.json"), d)
        self.check_refused(d, "no results in " + re.escape(d))

    def test_missing_folder(self):
        self.check_refused(os.path.join(fx.tmp(), "does_not_exist"), "no such folder")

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


@unittest.skipUnless(matrix_available(), "sphbench matrix or scenarios/matrices/smoke.json not available yet")
class SmokeMatrixTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fx.require_program()
        cls.dir = os.path.join(fx.tmp(), "smoke")
        p = run([SPHBENCH, "matrix", os.path.join(SCENARIOS, "matrices", "smoke.json"), "--out-dir", cls.dir,
                 "--threads", "1"], cwd=fx.tmp())
        if p.returncode != 0:
            raise RuntimeError(f"sphbench matrix smoke.json: exit {p.returncode}: {p.stderr}")
        cls.out = os.path.join(fx.tmp(), "smoke_report")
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


class PackageTest(unittest.TestCase):
    """scripts/report.py is a thin entry; each module of the package opens with a one-line docstring
    of its job; scripts/compare.py's names are still there."""

    def test_layout(self):
        modules = sorted(glob.glob(os.path.join(fx.SCRIPTS, "sphbench_report", "*.py")))
        self.assertGreater(len(modules), 8)
        for path in modules:
            with open(path, encoding="utf-8") as f:
                tree = ast.parse(f.read())
            doc = ast.get_docstring(tree, clean=False)
            self.assertTrue(doc and "\n" not in doc.strip(), (path, doc))
        import report as entry
        for name in ("main", "make_report", "InputError", "load_folders", "REPEAT_PARAMETERS"):
            self.assertTrue(hasattr(entry, name), name)
        with open(fx.REPORT, encoding="utf-8") as f:
            tree = ast.parse(f.read())
        self.assertFalse([n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))])


if __name__ == "__main__":
    unittest.main(verbosity=2)

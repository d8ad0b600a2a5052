#!/usr/bin/python3
"""Tests of the report's solver comparison (scripts/sphbench_report/solvers.py): every registered
solver side by side, in the registry's order, with the result files' window values and the
diverged runs' times and reasons. The fixture (tests/report_fixture.py) runs the built program."""
import math
import os
import re
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
import report_study_fixture as sfx  # noqa: E402
from report_fixture import load, read_csv  # noqa: E402


def tearDownModule():
    fx.cleanup()


def registry_order():
    """The solver names in the order `sphbench list` gives them."""
    out = fx.run([fx.SPHBENCH, "list"]).stdout
    block = out.split("bundled scenarios")[0]
    return re.findall(r"^  ([a-z_0-9]+): ", block, flags=re.M)


class SolversTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fx.folder("five")
        cls.folder, cls.synthetic = sfx.diverged_copy("five")
        cls.proc, cls.out = sfx.report_of_copy("five")
        cls.index = load(os.path.join(cls.folder, "matrix.json"))
        cls.results = {e["solver"]: load(os.path.join(cls.folder, e["file"])) for e in cls.index["cells"]}

    def test_report_ran(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)

    def test_every_solver_in_registry_order(self):
        order = registry_order()
        self.assertGreaterEqual(len(order), 5)
        with open(os.path.join(self.out, "solvers.md"), encoding="utf-8") as f:
            text = f.read()
        head = next(l for l in text.splitlines() if l.startswith("| window |"))
        columns = [c.strip().rstrip(" †") for c in head.strip("|").split("|")[2:]]
        self.assertEqual(columns, order)

    def test_window_values_are_the_results(self):
        rows = read_csv(os.path.join(self.out, "solvers.csv"))
        checked = 0
        for solver, r in self.results.items():
            for s in r["samples"]:
                for metric in ("density_error_avg", "density_error_max", "iterations_avg"):
                    row = [x for x in rows if x["solver"] == solver and x["window"] == str(s["window"])
                           and x["metric"] == metric]
                    self.assertEqual(len(row), 1, (solver, s["window"], metric))
                    if s["steps"] > 0 and s["measured_steps"] > 0:
                        self.assertTrue(math.isclose(float(row[0]["mean"]), s[metric], rel_tol=1e-12),
                                        (solver, s["window"], metric, row[0]["mean"], s[metric]))
                        checked += 1
                    else:  # a window without steps (after a divergence) has no value
                        self.assertEqual(row[0]["mean"], "", (solver, s["window"], metric))
        self.assertGreater(checked, 20)
        for solver, r in self.results.items():
            for metric in ("dt_avg", "fps"):
                row = [x for x in rows if x["solver"] == solver and x["window"] == "run" and x["metric"] == metric][0]
                self.assertTrue(math.isclose(float(row["mean"]), r["summary"][metric], rel_tol=1e-12))

    def test_diverged_runs_with_time_and_reason(self):
        diverged = {s: r for s, r in self.results.items() if r["status"] == "diverged"}
        self.assertTrue(diverged)  # at least the synthetic one (report_study_fixture.py)
        with open(os.path.join(self.out, "solvers.md"), encoding="utf-8") as f:
            lines = f.read().splitlines()
        run_rows = {l.split("|")[1].strip(): l for l in lines if re.match(r"\| [a-z_0-9]+( †)? \| (ok|diverged)", l)}
        for solver, r in self.results.items():
            key = solver + (" †" if r["status"] != "ok" else "")
            self.assertIn(key, run_rows)
            if r["status"] == "diverged":
                self.assertIn(f"diverged at t = {r['failed_at']:.4g} s", run_rows[key])
                self.assertIn(r["reason"].replace("|", "\\|")[:40], run_rows[key])
            else:
                self.assertIn("| ok |", run_rows[key])


if __name__ == "__main__":
    unittest.main(verbosity=2)

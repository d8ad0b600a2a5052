#!/usr/bin/python3
"""Tests of the report's work-precision study (scripts/sphbench_report/work_precision.py): its
points against the result files, grouped here from the matrix index on its own. The fixture
(tests/report_fixture.py) runs the built program on a tiny matrix of the study's axes."""
import math
import os
import statistics
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import load, read_csv  # noqa: E402


def tearDownModule():
    fx.cleanup()


def expected_points(folder):
    """{(cfl, solver, swept parameter, value): [results]} from the index: the swept parameter is
    the tolerance, or wcsph's speed of sound."""
    index = load(os.path.join(folder, "matrix.json"))
    points = {}
    for e in index["cells"]:
        p = e["parameters"]
        if "solver.*.max_density_error" in p:
            key = ("max_density_error", p["solver.*.max_density_error"])
        else:
            key = ("c", p["solver.wcsph.c"])
        r = load(os.path.join(folder, e["file"]))
        points.setdefault((p["time.cfl"], e["solver"]) + key, []).append(r)
    return points


class WorkPrecisionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = fx.folder("studies")
        cls.proc, cls.out = fx.report_of("studies")
        cls.rows = read_csv(os.path.join(cls.out, "work_precision.csv"))

    def test_report_ran(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertGreater(os.path.getsize(os.path.join(self.out, "work_precision.png")), 10000)

    def row(self, cfl, solver, parameter, value):
        got = [r for r in self.rows if r["solver"] == solver and r["parameter"] == parameter
               and float(r["value"]) == value and r["scene"].endswith(f"time.cfl={cfl}")]
        self.assertEqual(len(got), 1, (cfl, solver, parameter, value))
        return got[0]

    def test_points_are_the_results(self):
        points = expected_points(self.folder)
        self.assertEqual(len(points), len(self.rows))
        for (cfl, solver, parameter, value), results in points.items():
            r = self.row(cfl, solver, parameter, value)
            self.assertEqual(int(r["n"]), len(results))
            diverged = sum(x["status"] == "diverged" for x in results)
            self.assertEqual(r["status"].startswith("ok"), diverged == 0, r["status"])
            for metric in ("density_error_avg", "density_error_max"):
                m = statistics.fmean(x["summary"][metric] for x in results)
                self.assertTrue(math.isclose(float(r[metric + "_mean"]), m, rel_tol=1e-12), (r, metric))
            wall = statistics.fmean(x["summary"]["wall_s"] / x["summary"]["sim_time"] for x in results)
            self.assertTrue(math.isclose(float(r["wall_mean"]), wall, rel_tol=1e-12))
            # One pressure evaluation per step for wcsph; the iterations (and DFSPH's divergence
            # iterations, and the rejected solves' iterations) per step otherwise; per simulated
            # second.
            ev = []
            for x in results:
                s = x["summary"]
                it = s["iterations_avg"] + s.get("divergence_iterations_avg", 0.0) + s["rejected_iterations"] / s["steps"]
                ev.append((1.0 if solver == "wcsph" else it) / s["dt_avg"])
            self.assertTrue(math.isclose(float(r["evaluations_mean"]), statistics.fmean(ev), rel_tol=1e-12),
                            (r["evaluations_mean"], ev))

    def test_one_curve_per_solver_and_scene(self):
        index = load(os.path.join(self.folder, "matrix.json"))
        solvers = {e["solver"] for e in index["cells"]}
        for scene in {r["scene"] for r in self.rows}:
            curves = {r["variant"] for r in self.rows if r["scene"] == scene}
            self.assertEqual(curves, solvers)  # the tolerance (c) is along the curve, not a variant

    def test_best_for_cost_points_are_not_beaten(self):
        with open(os.path.join(self.out, "work_precision.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("Best error for its cost", text)
        for scene in {r["scene"] for r in self.rows}:
            ok = [(float(r["wall_mean"]), float(r["density_error_avg_mean"]), r["variant"], r["value"])
                  for r in self.rows if r["scene"] == scene and r["status"].startswith("ok")]
            front = [p for p in ok if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in ok)]
            section = text.split(f"## {scene}\n")[1].split("\n## ")[0]
            line = next(l for l in section.splitlines() if l.startswith("Best error for its cost (wall"))
            items = line.split("cheapest first): ", 1)[1]
            self.assertEqual(items.count(";") + 1, len(front), (line, front))
            for p in front:
                self.assertIn(p[2], line)


if __name__ == "__main__":
    unittest.main(verbosity=2)

#!/usr/bin/python3
"""Tests of the ablation's survival table (scripts/sphbench_report/ablation.py, build_survival): per
error_term x pressure_update variant, the runs that reached the end, the mean time of divergence,
and the errors and splash fraction up to it, against the result files. The fixture
(tests/report_fixture.py) runs the built program on a tiny matrix of the two axes."""
import math
import os
import statistics
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
import report_study_fixture as sfx  # noqa: E402
from report_fixture import load, read_csv  # noqa: E402


def tearDownModule():
    fx.cleanup()


class AblationVariantsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fx.folder("ablation2")
        cls.folder, _ = sfx.diverged_copy("ablation2")
        cls.proc, cls.out = sfx.report_of_copy("ablation2")
        cls.rows = read_csv(os.path.join(cls.out, "ablation_variants.csv"))
        cls.variants = {}
        for e in load(os.path.join(cls.folder, "matrix.json"))["cells"]:
            p = e["parameters"]
            key = (p["solver.pcisph_splash.error_term"], p["solver.pcisph_splash.pressure_update"])
            cls.variants.setdefault(key, []).append(load(os.path.join(cls.folder, e["file"])))

    def test_report_ran(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)

    def test_every_variant(self):
        got = {(r["error_term"], r["pressure_update"]) for r in self.rows}
        self.assertEqual(got, {(t, u) for t in ("density", "divergence", "max") for u in ("accumulate", "assign")})

    def test_survival_and_errors(self):
        some_diverged = False
        for (term, update), results in self.variants.items():
            row = [r for r in self.rows if r["error_term"] == term and r["pressure_update"] == update]
            self.assertEqual(len(row), 1)
            row = row[0]
            ended = sum(r["status"] == "ok" for r in results)
            self.assertEqual((int(row["n"]), int(row["ended"])), (len(results), ended))
            times = [r["failed_at"] for r in results if r["status"] == "diverged"]
            some_diverged |= bool(times)
            if times:
                self.assertTrue(math.isclose(float(row["t_diverged_mean"]), statistics.fmean(times), rel_tol=1e-12))
            else:
                self.assertEqual(row["t_diverged_mean"], "")
            for metric in ("density_error_avg", "density_error_max", "splash_fraction_max"):
                m = statistics.fmean(r["summary"][metric] for r in results)
                self.assertTrue(math.isclose(float(row[metric + "_mean"]), m, rel_tol=1e-12, abs_tol=1e-300),
                                (term, update, metric))
        self.assertTrue(some_diverged, "the fixture has a variant that diverges (at least the synthetic one)")

    def test_in_report(self):
        with open(os.path.join(self.out, "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("## Ablation: which variants run to the end", text)
        self.assertIn("pcisph_splash divergence, assign", text)


if __name__ == "__main__":
    unittest.main(verbosity=2)

#!/usr/bin/python3
"""Tests of the report's ablation section (scripts/sphbench_report/ablation.py): its numbers against
the result files. The fixture (tests/report_fixture.py) runs the built program; see there."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import load, mean_std, read_csv  # noqa: E402


def tearDownModule():
    fx.cleanup()


class AblationTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.proc, cls.out = fx.report_of("hydro", "splash")

    def test_ablation_numbers(self):
        rows = read_csv(os.path.join(self.out, "ablation.csv"))
        terms = {(r["error_term"], r["particles"]) for r in rows if r["solver"] == "pcisph_splash"}
        self.assertEqual(terms, {(t, p) for t in ("density", "divergence", "max") for p in ("300", "600")})
        for r in rows:
            ids = r["cells"].split()
            self.assertEqual(int(r["n"]), len(ids))
            for metric in ("density_error_avg", "density_error_max", "fps"):
                values = [load(os.path.join(fx.folder("hydro"), i + ".json"))["summary"][metric] for i in ids]
                m, s = mean_std(values)
                self.assertTrue(math.isclose(float(r[metric + "_mean"]), m, rel_tol=1e-12), (r, metric))
                if s is not None:
                    self.assertTrue(math.isclose(float(r[metric + "_std"]), s, rel_tol=1e-9, abs_tol=1e-300))



if __name__ == "__main__":
    unittest.main(verbosity=2)

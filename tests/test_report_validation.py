#!/usr/bin/python3
"""Tests of the report's validation section (scripts/sphbench_report/validation.py): the dam break
against Martin & Moyce (1952) and the hydrostatic tank, recomputed here from the result files.
The fixture (tests/report_fixture.py) runs the built program; see there."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import VALID_SOLVERS, load, read_csv  # noqa: E402


def tearDownModule():
    fx.cleanup()


# Independent of scripts/validate_front.py: the experiment's table and the comparisons, from the
# result files.

def experiment_table():
    rows = []
    with open(os.path.join(fx.SOURCE_DIR, "data", "martin_moyce_1952_front.csv"), encoding="utf-8") as f:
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
        cls.proc, cls.out = fx.report_of("valid")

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
            result = load(os.path.join(fx.folder("valid"), r["cell"] + ".json"))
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
            result = load(os.path.join(fx.folder("valid"), r["cell"] + ".json"))
            self.assertAlmostEqual(float(r["resolution"]), 10.0, places=6)
            rms, bottom = expected_tank(result)
            self.assertTrue(close(r["rms"], rms), (r, rms))
            self.assertTrue(close(r["bottom_rel_error"], bottom), (r, bottom))
            line = [l for l in section.splitlines() if f"`{r['cell']}`" in l][0]
            self.assertIn(f"{100 * rms:.2f}%", line)
            self.assertIn(f"{100 * bottom:+.2f}%", line)
        # The run that stops before the table's end is listed, not compared.
        short = [e["id"] for e in fx.CELLS["valid"] if "time.end=0.1" in e["id"]][0]
        self.assertNotIn(short, {r["cell"] for r in rows})
        self.assertIn(f"Not compared: `{short}`", section)

    def test_no_section_for_folders_that_limit_the_report(self):
        # hydro/ has hydrostatic_2d cells, but its report block asks for tables and plots only.
        proc, out = fx.report_of("hydro")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            self.assertNotIn("## Validation", f.read())
        self.assertFalse(os.path.exists(os.path.join(out, "validation.csv")))



if __name__ == "__main__":
    unittest.main(verbosity=2)

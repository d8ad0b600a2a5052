#!/usr/bin/python3
"""Tests of the report's tables 1 and 2 (scripts/sphbench_report/tables.py, text.py): the numbers
against the result files, the paper's values, windows without a measurement, rounding-level spreads.
The fixture (tests/report_fixture.py) runs the built program; see there for the environment."""
import glob
import math
import os
import re
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import expected_groups, load, md_table_rows, mean_std, read_csv, window_values  # noqa: E402
from sphbench_report import tables  # noqa: E402
from sphbench_report.load import Cell  # noqa: E402
from sphbench_report.text import ROUNDING_SPREAD, fmt_ms, mean_std as report_mean_std  # noqa: E402


def tearDownModule():
    fx.cleanup()


class TableTest(unittest.TestCase):
    maxDiff = None

    @classmethod
    def setUpClass(cls):
        cls.proc, cls.out = fx.report_of("hydro", "splash")

    def test_table_numbers_equal_results(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        for name, metric in (("table1", "fps"), ("table2", "density_error_avg")):
            rows = read_csv(os.path.join(self.out, name + ".csv"))
            md = md_table_rows(os.path.join(self.out, name + ".md"))
            expected = expected_groups(fx.folder("hydro")) + expected_groups(fx.folder("splash"))
            seen = []
            for row in rows:
                classic, improved = set(row["classic_cells"].split()), set(row["improved_cells"].split())
                self.assertIn({"classic": classic, "improved": improved}, expected, row)
                seen.append((frozenset(classic), frozenset(improved)))
                w = int(row["window"])
                for kind, ids in (("classic", classic), ("improved", improved)):
                    folder = fx.folder("hydro" if ids and next(iter(ids)).startswith("hydro") else "splash")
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
        for cid, status in (("hydrostatic_2d-pcisph-adapt=none-max_rejections=0-t1-r0", "diverged"),
                            ("hydrostatic_2d-pcisph-particles=1200-t1-r0", "missing"),
                            ("hydrostatic_2d-wcsph-t1-r0", "failed")):
            line = [l for l in section.splitlines() if cid in l]
            self.assertTrue(line and status in line[0], (cid, status))
        ctx = load(glob.glob(os.path.join(fx.folder("hydro"), "*r0.json"))[0])["context"]
        for v in (ctx["git_commit"], ctx["cpu"], ctx["real"]):
            self.assertIn(v, md)
        self.assertIn("| threads | `1` |", md)


class WindowTest(unittest.TestCase):
    """A window without a measured step (measure.every > 1) has no density error, although the
    result file writes 0 there; its fps stays."""

    def test_unmeasured_window_is_no_value(self):
        samples = [{"window": w + 1, "t_start": w / 3, "t_end": (w + 1) / 3, "steps": 2, "fps": 10.0 + w,
                    "density_error_avg": d} for w, d in enumerate([0.5, 0.0, 0.7])]
        result = {"schema": "sphbench.result/1", "status": "ok", "run": {"solver": "pcisph", "time": {"end": 1.0}},
                  "summary": {"measured_steps": 2}, "samples": samples,
                  "series": {"t": [0.1, 0.8], "stride": 1}}
        cell = Cell("x", {"id": "c", "parameters": {}}, result, "x/c.json")
        self.assertEqual(sorted(tables.window_values(cell, "density_error_avg")), [1, 3])
        self.assertEqual(sorted(tables.window_values(cell, "fps")), [1, 2, 3])
        result["series"]["stride"] = 2  # decimated series: it cannot tell, every window counts
        self.assertEqual(sorted(tables.window_values(cell, "density_error_avg")), [1, 2, 3])
        for s in samples:  # a writer that gives the count per window is believed
            s["measured_steps"] = 0 if s["window"] == 3 else 1
        self.assertEqual(sorted(tables.window_values(cell, "density_error_avg")), [1, 2])


class SpreadTest(unittest.TestCase):
    """Repeats that agree have no spread: the ± of their mean is 0, not the mean's rounding."""

    def test_equal_values_have_zero_spread(self):
        # Values whose mean, fsum / n, is not the value itself: the plain formula leaves a
        # standard deviation of about one ulp (a table showed 0.0009403 ± 1.3e-19).
        found = 0
        for k in range(1, 400):
            v = k * 0.0009402696220699341 / 7
            vals = [v, v, v]
            m = math.fsum(vals) / 3
            if m == v:
                continue
            found += 1
            raw = math.sqrt(math.fsum((x - m) ** 2 for x in vals) / 2)
            self.assertGreater(raw, 0)  # the case the threshold is for
            got_m, got_s, n = report_mean_std(vals)
            self.assertEqual((got_s, n), (0.0, 3), v)
            self.assertEqual(fmt_ms(got_m, got_s), fmt_ms(got_m, None) + " ± 0")
        self.assertGreater(found, 10)

    def test_real_spreads_are_kept(self):
        # Just above rounding (1e-14 relative, 45 eps) and a percent: both are spreads.
        for rel in (1e-14, 1e-2):
            vals = [0.0035, 0.0035 * (1 + rel), 0.0035 * (1 - rel)]
            m, s, n = report_mean_std(vals)
            self.assertTrue(math.isclose(s, 0.0035 * rel, rel_tol=0.05), (rel, s))
            self.assertGreater(s, ROUNDING_SPREAD * m)
        self.assertEqual(fmt_ms(*report_mean_std([0.0035, 0.00354, 0.00346])[:2]), "0.003500 ± 4e-05")
        # The threshold is relative: a spread of 1e-19 about a mean of 1e-17 is a spread.
        m, s, _ = report_mean_std([1e-17, 1e-17 + 1e-19, 1e-17 - 1e-19])
        self.assertGreater(s, 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)

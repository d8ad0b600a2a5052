#!/usr/bin/python3
"""Tests of the report's stability study (scripts/sphbench_report/stability.py): the map's states
and the largest stable CFL number against the result files. The fixture (tests/report_fixture.py)
runs the built program on a tiny matrix of the study's axes; the rule is also checked alone."""
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
import report_study_fixture as sfx  # noqa: E402
from report_fixture import load, read_csv  # noqa: E402
from sphbench_report.stability import largest_stable, largest_stable_text, state_of  # noqa: E402


def tearDownModule():
    fx.cleanup()


def variant(e):
    p = e["parameters"]
    return e["solver"], p.get("solver.*.max_density_error", p.get("solver.wcsph.c"))


class StabilityRuleTest(unittest.TestCase):
    def test_every_smaller_cfl_must_hold(self):
        cfls = [0.1, 0.2, 0.4, 0.8]
        self.assertEqual(largest_stable(cfls, dict(zip(cfls, ["ok", "ok", "diverged", "ok"]))), 0.2)
        self.assertEqual(largest_stable(cfls, dict(zip(cfls, ["ok", "mixed", "ok", "ok"]))), 0.1)
        self.assertIsNone(largest_stable(cfls, dict(zip(cfls, ["diverged", "ok", "ok", "ok"]))))
        self.assertEqual(largest_stable(cfls, dict(zip(cfls, ["ok"] * 4))), 0.8)
        self.assertEqual(largest_stable(cfls, dict(zip(cfls, ["ok", "none", "ok", "ok"]))), 0.1)

    def test_partial_results_are_not_read_as_a_divergence(self):
        """A matrix still running (or with failed runs): nothing run at the smallest CFL number is
        unknown, not '< smallest'; an answer that rests on missing runs says it is provisional."""
        class Cell:
            def __init__(self, status):
                self.status = status

        def row(*per_cfl):
            cells = {x: [Cell(st) for st in sts] for x, sts in zip(cfls, per_cfl)}
            states = {x: state_of(cs) for x, cs in cells.items()}
            return {"cells": cells, "states": states, "largest_stable": largest_stable(cfls, states)}

        cfls = [0.1, 0.2, 0.4]
        done, gone = ("ok",) * 3, ("missing",) * 3
        self.assertEqual(largest_stable_text(cfls, row(gone, gone, gone)), "–")
        self.assertEqual(largest_stable_text(cfls, row(("diverged", "missing", "missing"), gone, gone)), "< 0.1")
        self.assertEqual(largest_stable_text(cfls, row(done, done, done)), "0.4 (all)")
        self.assertEqual(largest_stable_text(cfls, row(done, ("ok", "diverged", "ok"), done)), "0.1")
        # 0.2 is settled by its diverged seed, whatever its missing one does
        self.assertEqual(largest_stable_text(cfls, row(done, ("diverged", "missing", "missing"), gone)), "0.1")
        self.assertEqual(largest_stable_text(cfls, row(done, gone, gone)), "0.1 (provisional: 3 runs missing)")
        self.assertEqual(largest_stable_text(cfls, row(("ok", "ok", "failed"), done, ("diverged",) * 3)),
                         "0.2 (provisional: 1 run missing)")


class StabilityTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fx.folder("studies")
        cls.folder, _ = sfx.diverged_copy("studies")
        cls.proc, cls.out = sfx.report_of_copy("studies")
        cls.rows = read_csv(os.path.join(cls.out, "stability.csv"))
        index = load(os.path.join(cls.folder, "matrix.json"))
        cls.cells = {}
        for e in index["cells"]:
            r = load(os.path.join(cls.folder, e["file"]))
            cls.cells.setdefault(variant(e), {}).setdefault(e["parameters"]["time.cfl"], []).append(r)

    def test_report_ran(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertGreater(os.path.getsize(os.path.join(self.out, "stability.png")), 5000)

    def test_states_and_largest_stable(self):
        self.assertEqual(len(self.rows), sum(len(v) for v in self.cells.values()))
        seen_diverged = seen_ok = False
        for (solver, value), by_cfl in self.cells.items():
            cfls = sorted(by_cfl)
            best = None
            for x in cfls:
                if any(r["status"] != "ok" for r in by_cfl[x]):
                    break
                best = x
            for x in cfls:
                row = [r for r in self.rows if r["solver"] == solver and float(r["cfl"]) == x
                       and r["row"].endswith(f"={value}")]
                self.assertEqual(len(row), 1, (solver, value, x))
                row = row[0]
                ok = sum(r["status"] == "ok" for r in by_cfl[x])
                n = len(by_cfl[x])
                self.assertEqual(row["state"], "ok" if ok == n else "diverged" if ok == 0 else "mixed")
                seen_ok |= ok > 0
                seen_diverged |= ok < n
                self.assertEqual(int(row["diverged"]), n - ok)
                times = sorted(r["failed_at"] for r in by_cfl[x] if r["status"] == "diverged")
                self.assertEqual(sorted(float(t) for t in row["t_diverged"].split()), times)
                self.assertEqual(row["largest_stable"], "" if best is None else str(best))
        self.assertTrue(seen_ok and seen_diverged, "the fixture has both ok and diverged cells (one synthetic)")

    def test_reasons_listed(self):
        with open(os.path.join(self.out, "stability.md"), encoding="utf-8") as f:
            text = f.read()
        for by_cfl in self.cells.values():
            for results in by_cfl.values():
                for r in results:
                    if r["status"] == "diverged":
                        self.assertIn(f"at t = {r['failed_at']:.4g} s: {r['reason']}", text)


if __name__ == "__main__":
    unittest.main(verbosity=2)

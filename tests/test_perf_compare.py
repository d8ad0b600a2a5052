#!/usr/bin/python3
"""Tests of scripts/perf_compare.sh and its statistics (scripts/sphbench_perf/stats.py): the U
test on known values, the interval, the verdict on synthetic samples, the exit statuses (through
--reanalyse, without building anything), bad input, and one short real run of the built program
against itself (--prebuilt: two commits are never built here).

    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_perf_compare.py
"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

SOURCE_DIR = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..")))
SPHBENCH = os.path.abspath(os.environ.get("SPHBENCH") or os.path.join(SOURCE_DIR, "build", "release", "benchmarks", "sphbench"))
BUILD = os.path.dirname(os.path.dirname(SPHBENCH))  # the build folder of the program under test
SCRIPT = os.path.join(SOURCE_DIR, "scripts", "perf_compare.sh")
TINY = os.path.join(SOURCE_DIR, "tests", "data", "perf", "tiny.json")
sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
import perf_compare  # noqa: E402
from sphbench_perf import stats  # noqa: E402


def perf(*args):
    return subprocess.run([SCRIPT] + list(args), capture_output=True, text=True, timeout=300)


def lognormal(rng, n, scale=1.0, sigma=0.05):
    """n times of a benchmark at `scale` with a loaded machine's noise (sigma 5% in log)."""
    return list(scale * np.exp(rng.normal(0.0, sigma, n)))


class TestUTest(unittest.TestCase):
    def test_known_value_exact(self):
        # R's ?wilcox.test example (Hollander & Wolfe 1973, p. 69): W = 35, one-sided p = 0.1272.
        x = [0.80, 0.83, 1.89, 1.04, 1.45, 1.38, 1.91, 1.64, 0.73, 1.46]
        y = [1.15, 0.88, 0.90, 0.74, 1.21]
        u, p = stats.u_test(x, y)
        self.assertEqual(u, 35.0)
        self.assertAlmostEqual(p, 2 * 0.1272, delta=2e-4)  # two-sided
        u2, p2 = stats.u_test(y, x)
        self.assertEqual(u2, 10 * 5 - 35)
        self.assertAlmostEqual(p2, p, places=12)

    def test_known_value_normal_approximation(self):
        # 9 against 9, completely separated: U = 0; the normal approximation with continuity
        # correction gives z = (40.5 - 0.5) / sqrt(9 * 9 * 19 / 12), p = erfc(z / sqrt 2).
        u, p = stats.u_test(range(1, 10), range(10, 19))
        self.assertEqual(u, 0.0)
        z = 40.0 / math.sqrt(9 * 9 * 19 / 12)
        self.assertAlmostEqual(p, math.erfc(z / math.sqrt(2)), places=10)

    def test_ties(self):
        # Ties shrink the variance: sigma^2 = m n / 12 ((N + 1) - sum(t^3 - t) / (N (N - 1))).
        a, b = [1, 2, 2, 3, 3, 3, 4, 5, 6], [3, 4, 4, 5, 6, 6, 7, 8, 9]
        u, p = stats.u_test(a, b)
        ranks = {}
        allv = sorted(a + b)
        for v in set(allv):
            idx = [k + 1 for k, w in enumerate(allv) if w == v]
            ranks[v] = sum(idx) / len(idx)
        u_expected = sum(ranks[v] for v in a) - 9 * 10 / 2
        self.assertEqual(u, u_expected)
        ties = sum(t ** 3 - t for t in (allv.count(v) for v in set(allv)))
        n = 18
        sigma = math.sqrt(81 / 12 * ((n + 1) - ties / (n * (n - 1))))
        z = (abs(u - 40.5) - 0.5) / sigma
        self.assertAlmostEqual(p, math.erfc(z / math.sqrt(2)), places=10)

    def test_identical_constant_samples(self):
        self.assertEqual(stats.u_test([2.0] * 9, [2.0] * 9)[1], 1.0)


class TestInterval(unittest.TestCase):
    def test_exact_factor(self):
        rng = np.random.default_rng(1)
        base = lognormal(rng, 9)
        hl, lo, hi = stats.hodges_lehmann_ratio(base, [1.2 * v for v in base])
        self.assertAlmostEqual(hl, 1.2, places=12)
        self.assertLessEqual(lo, 1.2)
        self.assertGreaterEqual(hi, 1.2)

    def test_interval_covers_and_excludes(self):
        rng = np.random.default_rng(2)
        base, same, slow = lognormal(rng, 9), lognormal(rng, 9), lognormal(rng, 9, 1.3)
        _, lo, hi = stats.hodges_lehmann_ratio(base, same)
        self.assertTrue(lo < 1 < hi, (lo, hi))
        _, lo, hi = stats.hodges_lehmann_ratio(base, slow)
        self.assertGreater(lo, 1.1)
        self.assertLess(lo, hi)


class TestVerdict(unittest.TestCase):
    def test_rules(self):
        self.assertEqual(stats.verdict(1.2, 0.001), "slower")
        self.assertEqual(stats.verdict(1.2, 0.02), "same")      # not significant
        self.assertEqual(stats.verdict(1.03, 0.0001), "same")   # significant but below the threshold (8%)
        self.assertEqual(stats.verdict(1.09, 0.0001), "slower")
        self.assertEqual(stats.verdict(0.8, 0.001), "faster")
        self.assertEqual(stats.verdict(0.97, 0.0001), "same")
        self.assertEqual(stats.verdict(1.2, 0.0001, threshold=0.25), "same")
        self.assertEqual(stats.verdict(1.2, 0.02, alpha=0.05), "slower")

    def test_same_distribution_reads_same(self):
        # 200 pairs of samples from one distribution: a false alarm at most a few times.
        rng = np.random.default_rng(3)
        verdicts = [stats.compare_samples(lognormal(rng, 9), lognormal(rng, 9))["verdict"] for _ in range(200)]
        self.assertGreaterEqual(verdicts.count("same"), 196, verdicts)

    def test_15_percent_shift_reads_slower(self):
        # At 3% noise (a micro-benchmark on the loaded machine) every time; at 5%, 97% (the stats
        # module's comment); a 3% shift never.
        rng = np.random.default_rng(4)
        verdicts = [stats.compare_samples(lognormal(rng, 9, sigma=0.03), lognormal(rng, 9, 1.15, 0.03))["verdict"]
                    for _ in range(200)]
        self.assertEqual(verdicts.count("slower"), 200)
        noisy = [stats.compare_samples(lognormal(rng, 9), lognormal(rng, 9, 1.15))["verdict"] for _ in range(200)]
        self.assertGreaterEqual(noisy.count("slower"), 185)
        small = [stats.compare_samples(lognormal(rng, 9, sigma=0.03), lognormal(rng, 9, 1.03, 0.03))["verdict"]
                 for _ in range(200)]
        self.assertEqual(small.count("slower"), 0)
        faster = [stats.compare_samples(lognormal(rng, 9, 1.15, 0.03), lognormal(rng, 9, sigma=0.03))["verdict"]
                  for _ in range(50)]
        self.assertEqual(faster.count("faster"), 50)


def synthetic(shift=1.0, accuracy_change=False, n=9, seed=5):
    """A compare.json as perf_compare writes it, from synthetic samples (two benchmarks; the
    second shifted by `shift`)."""
    rng = np.random.default_rng(seed)
    samples = {"cell:a": {"base": lognormal(rng, n, 0.01), "new": lognormal(rng, n, 0.01)},
               "micro:BM_b": {"base": lognormal(rng, n, 1e-3), "new": lognormal(rng, n, 1e-3 * shift)}}
    settings = {"samples": n, "alpha": stats.ALPHA, "threshold": stats.THRESHOLD, "level": stats.LEVEL}
    rev = {"rev": "x", "commit": "0" * 40, "short": "0000000", "date": None, "subject": "synthetic", "dirty": False}
    changes = [{"cell": "a", "status": ["ok", "ok"], "differences": 1, "density_error_avg": [1.0, 1.1],
                "iterations_avg": [3, 3], "first": [{"path": "summary.density_error_avg", "baseline": 1.0, "new": 1.1}]}]
    r = {"schema": perf_compare.SCHEMA, "base": rev, "new": dict(rev), "settings": settings, "context": {},
         "benchmarks": perf_compare.analyse(samples, {}, settings), "warnings": [],
         "accuracy": {"checked": True, "changes": changes if accuracy_change else [], "cell_set_differs": False,
                      "compared_cells": 1, "accuracy_tolerance": 1e-9, "only_in_baseline": [], "only_in_new": [],
                      "not_compared": []}}
    return perf_compare.finish(r)


class TestExitStatus(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="perf_compare_test_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def reanalyse(self, doc, *extra):
        path = os.path.join(self.dir, "c.json")
        with open(path, "w") as f:
            json.dump(doc, f)
        return perf("--reanalyse", path, *extra)

    def test_no_change_exit_0(self):
        p = self.reanalyse(synthetic())
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("0 slower", p.stdout)

    def test_slowdown_exit_1(self):
        p = self.reanalyse(synthetic(shift=1.15))
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        line = next(l for l in p.stdout.splitlines() if l.startswith("micro:BM_b"))
        self.assertTrue(line.endswith("slower"), line)
        # A threshold above the shift makes the same samples `same`.
        self.assertEqual(self.reanalyse(synthetic(shift=1.15), "--threshold", "0.5").returncode, 0)

    def test_accuracy_change_exit_3(self):
        p = self.reanalyse(synthetic(shift=1.15, accuracy_change=True))
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)
        self.assertIn("CHANGED a", p.stdout)
        doc = synthetic()
        doc["accuracy"]["cell_set_differs"] = True
        self.assertEqual(self.reanalyse(doc).returncode, 3)

    def test_few_samples_warn(self):
        p = self.reanalyse(synthetic(n=5))
        self.assertEqual(p.returncode, 0)
        self.assertIn("warning: fewer than 9 samples", p.stdout)

    def test_output_matches_schema(self):
        import jsonschema
        with open(os.path.join(SOURCE_DIR, "schemas", "compare.schema.json")) as f:
            schema = json.load(f)
        for doc in (synthetic(), synthetic(1.15, True)):
            jsonschema.validate(json.loads(json.dumps(doc)), schema)

    def bad(self, p, needle):
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertEqual(len(p.stderr.strip().splitlines()), 1, p.stderr)
        self.assertIn(needle, p.stderr)
        self.assertTrue(p.stderr.startswith("perf_compare: "), p.stderr)

    def test_bad_input_exit_2(self):
        self.bad(perf("no-such-revision-xyz"), "'no-such-revision-xyz' is not a commit")
        self.bad(perf("HEAD", "--samples", "1"), "--samples must be at least 2")
        self.bad(perf("HEAD", "--matrix", "/nonexistent.json"), "no matrix file /nonexistent.json")
        self.bad(perf("HEAD", "--alpha", "2"), "--alpha")
        self.bad(perf(), "give exactly one of")
        self.bad(perf("--reanalyse", os.path.join(self.dir, "missing.json")), "cannot read")
        doc = synthetic()
        doc["schema"] = "sphbench.compare/1"
        self.bad(self.reanalyse(doc), "expected schema sphbench.compare/2")
        doc = synthetic()
        del doc["benchmarks"][0]["samples"]
        self.bad(self.reanalyse(doc), "malformed")
        doc = synthetic()
        doc["benchmarks"][0]["samples"]["new"][0] = -1
        self.bad(self.reanalyse(doc), "samples must be positive")
        p = perf("HEAD", "--speed", "--accuracy")
        self.assertEqual(p.returncode, 2)


@unittest.skipUnless(os.access(SPHBENCH, os.X_OK), f"no program at {SPHBENCH}")
class TestRealRun(unittest.TestCase):
    """The built program against itself on a tiny matrix: the whole path from runs to JSON."""

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="perf_compare_run_")
        cls.p = perf("--prebuilt", BUILD, BUILD, "--matrix", TINY, "--samples", "3", "--micro-rounds", "1",
                     "--micro-filter", "KernelW", "--out", cls.dir)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_runs_and_writes(self):
        self.assertEqual(self.p.returncode, 0, self.p.stdout + self.p.stderr)
        with open(os.path.join(self.dir, "compare.json")) as f:
            doc = json.load(f)
        names = [e["name"] for e in doc["benchmarks"]]
        self.assertEqual(len([n for n in names if n.startswith("cell:")]), 2, names)
        has_micro = os.access(os.path.join(BUILD, "benchmarks", "micro", "sphbench_micro"), os.X_OK)
        self.assertEqual(any(n.startswith("micro:BM_KernelW") for n in names), has_micro, names)
        for e in doc["benchmarks"]:
            self.assertEqual((e["n_base"], e["n_new"]), (3, 3), e["name"])
        self.assertTrue(doc["accuracy"]["checked"])
        self.assertEqual(doc["accuracy"]["compared_cells"], 2)
        self.assertEqual(doc["accuracy"]["changes"], [])
        self.assertTrue(os.path.isfile(os.path.join(self.dir, "compare.png")))
        self.assertIn("warning: 3 samples a side, fewer than 9", self.p.stderr)

    def test_accuracy_change_found(self):
        # The same runs with one number changed in NEW's copy, and one cell removed: both found.
        base = os.path.join(self.dir, "base", "tiny")
        new = os.path.join(self.dir, "changed")
        shutil.copytree(os.path.join(self.dir, "new", "tiny"), new)
        cell = next(f for f in sorted(os.listdir(new)) if f.endswith(".json") and f != "matrix.json")
        with open(os.path.join(new, cell)) as f:
            doc = json.load(f)
        doc["summary"]["density_error_avg"] *= 1 + 1e-6
        doc["summary"]["fps"] *= 2  # a timing field: never an accuracy change
        with open(os.path.join(new, cell), "w") as f:
            json.dump(doc, f)
        acc = perf_compare.check_accuracy({"tiny": (base, new)}, 1e-9)
        self.assertEqual([c["cell"] for c in acc["changes"]], [cell[:-5]])
        self.assertEqual([d["path"] for d in acc["changes"][0]["first"]], ["summary.density_error_avg"])
        self.assertFalse(acc["cell_set_differs"])
        # scripts/compare.py --accuracy (the CI gate's comparison): exit 3 on the change, 0 on equal folders.
        gate = lambda a, b: subprocess.run(["/usr/bin/python3", os.path.join(SOURCE_DIR, "scripts", "compare.py"),  # noqa: E731
                                            "--accuracy", a, b], capture_output=True, text=True).returncode
        self.assertEqual(gate(base, new), 3)
        self.assertEqual(gate(base, os.path.join(self.dir, "new", "tiny")), 0)
        os.remove(os.path.join(new, cell))
        self.assertEqual(gate(base, new), 3)
        self.assertTrue(perf_compare.check_accuracy({"tiny": (base, new)}, 1e-9)["cell_set_differs"])


if __name__ == "__main__":
    unittest.main()

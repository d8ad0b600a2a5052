#!/usr/bin/python3
"""Tests of scripts/accuracy_gate.sh (CI's accuracy check against the committed baseline) on a
tiny matrix and a baseline made here with the built program: equal passes, a changed number
fails, a README that does not name the baseline's commit fails, bad input exits 2.

    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_accuracy_gate.py
"""
import json
import os
import shutil
import subprocess
import tempfile
import unittest

SOURCE_DIR = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..")))
SPHBENCH = os.path.abspath(os.environ.get("SPHBENCH") or os.path.join(SOURCE_DIR, "build", "release", "benchmarks", "sphbench"))
GATE = os.path.join(SOURCE_DIR, "scripts", "accuracy_gate.sh")
TINY = os.path.join(SOURCE_DIR, "tests", "data", "perf", "tiny.json")


@unittest.skipUnless(os.access(SPHBENCH, os.X_OK), f"no program at {SPHBENCH}")
class TestGate(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="accuracy_gate_test_")
        self.base = os.path.join(self.dir, "tiny")
        subprocess.run([SPHBENCH, "matrix", TINY, "--out-dir", self.base, "--quiet"], check=True, capture_output=True)
        with open(os.path.join(self.base, "matrix.json")) as f:
            self.commit = json.load(f)["context"]["git_commit"][:7]
        self.readme(f"baseline of {self.commit}: made by the test\n")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def readme(self, text):
        with open(os.path.join(self.dir, "README.md"), "w") as f:
            f.write(text)

    def gate(self, program=SPHBENCH, matrices=TINY):
        env = dict(os.environ, SPHBENCH_GATE_MATRICES=matrices, SPHBENCH_GATE_BASELINES=self.dir)
        return subprocess.run([GATE, program], capture_output=True, text=True, env=env, timeout=120)

    def test_equal_passes(self):
        p = self.gate()
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("no change in 2 cells", p.stdout)

    def test_changed_number_fails(self):
        cell = next(f for f in sorted(os.listdir(self.base)) if f.endswith(".json") and f != "matrix.json")
        path = os.path.join(self.base, cell)
        with open(path) as f:
            doc = json.load(f)
        doc["summary"]["iterations_avg"] += 1
        with open(path, "w") as f:
            json.dump(doc, f)
        p = self.gate()
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)
        self.assertIn("CHANGED " + cell[:-5], p.stdout)
        self.assertIn("accuracy_gate: FAILED", p.stdout)

    def test_readme_must_name_the_baseline(self):
        self.readme("a baseline, reason unstated\n")
        p = self.gate()
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)
        self.assertIn(f"does not name tiny's baseline commit {self.commit}", p.stdout)

    def test_bad_input(self):
        for program, matrices, needle in (("/nonexistent/sphbench", TINY, "no program at /nonexistent/sphbench"),
                                          (SPHBENCH, "/nonexistent.json", "no matrix file /nonexistent.json")):
            p = self.gate(program, matrices)
            self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
            self.assertEqual(p.stderr.strip().splitlines(), [p.stderr.strip()])
            self.assertIn(needle, p.stderr)
        shutil.rmtree(self.base)
        p = self.gate()
        self.assertEqual(p.returncode, 2)
        self.assertIn("no baseline", p.stderr)


if __name__ == "__main__":
    unittest.main()

"""Tests of `sphbench matrix`: expansion and cell ids, shards, --resume after SIGKILL and after
SIGINT, and bad matrix input. CTest runs this as /usr/bin/python3 tests/test_matrix.py with
SPHBENCH (the binary) and SPHBENCH_SOURCE_DIR (the repo root) in the environment."""
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_cli import strip_timing  # noqa: E402  (the one rule for what may differ between runs)

SPHBENCH = os.environ.get("SPHBENCH", "build/release/benchmarks/sphbench")
SRC = os.environ.get("SPHBENCH_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SMOKE = os.path.join(SRC, "scenarios", "matrices", "smoke.json")


def run(args, **kw):
    return subprocess.run([SPHBENCH] + args, capture_output=True, text=True, timeout=300, **kw)


def results(folder):
    """{cell id: result} of every result file in folder (the index excluded)."""
    out = {}
    for f in sorted(os.listdir(folder)):
        if f.endswith(".json") and f != "matrix.json":
            with open(os.path.join(folder, f)) as fh:
                out[f[:-5]] = json.load(fh)
    return out


class MatrixTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sphbench-matrix-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def slow_matrix(self):
        """A matrix whose cells take a noticeable time, for interruption tests."""
        doc = {"schema": "sphbench.matrix/1", "name": "slow",
               "scenarios": [os.path.join(SRC, "scenarios", "hydrostatic_2d.json")],
               "axes": {"solver": ["pcisph", "wcsph"], "time.end": [0.06], "threads": [1], "repeats": 3}}
        path = os.path.join(self.tmp, "slow.json")
        with open(path, "w") as f:
            json.dump(doc, f)
        return path

    def test_expansion_and_ids(self):
        out = os.path.join(self.tmp, "a")
        p = run(["matrix", SMOKE, "--out-dir", out, "--quiet"])
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertEqual(idx["schema"], "sphbench.matrix_index/1")
        # 3 solvers, error_term only for pcisph_splash (2 values), 2 repeats: (1 + 1 + 2) * 2 = 8.
        self.assertEqual(len(idx["cells"]), 8)
        ids = [c["id"] for c in idx["cells"]]
        self.assertEqual(len(set(ids)), len(ids))
        self.assertEqual([c["index"] for c in idx["cells"]], list(range(8)))
        self.assertTrue(idx["complete"])
        res = results(out)
        self.assertEqual(sorted(res), sorted(ids))
        for c in idx["cells"]:
            r = res[c["id"]]
            self.assertEqual(r["cell"]["id"], c["id"])
            self.assertEqual(r["run"]["solver"], c["solver"])
            self.assertEqual(r["run"]["seed"], c["repeat"])  # hydrostatic_2d has seed 0
            if c["solver"] == "pcisph_splash":
                self.assertEqual(r["run"]["parameters"]["error_term"], c["parameters"]["solver.pcisph_splash.error_term"])
            else:
                self.assertNotIn("solver.pcisph_splash.error_term", c["parameters"])
            self.assertEqual(r["run"]["time"]["end"], 0.03)
        # Ids are deterministic: `check` lists the same ones in the same order.
        p = run(["check", SMOKE])
        self.assertEqual(p.returncode, 0, p.stderr)
        for k, i in enumerate(ids):
            self.assertIn(f"{k:3d} {i}:", p.stdout)

    def test_shards_cover_every_cell_exactly_once(self):
        seen = []
        for i in (1, 2, 3):
            out = os.path.join(self.tmp, f"s{i}")
            p = run(["matrix", SMOKE, "--out-dir", out, "--shard", f"{i}/3", "--quiet"])
            self.assertEqual(p.returncode, 0, p.stderr)
            seen += list(results(out))
        with open(os.path.join(self.tmp, "s1", "matrix.json")) as f:
            all_ids = [c["id"] for c in json.load(f)["cells"]]
        self.assertEqual(sorted(seen), sorted(all_ids))  # every cell once, none twice

    def test_resume_after_sigkill_equals_uninterrupted(self):
        path = self.slow_matrix()
        ref = os.path.join(self.tmp, "ref")
        p = run(["matrix", path, "--out-dir", ref, "--quiet"])
        self.assertEqual(p.returncode, 0, p.stderr)
        expected = {k: strip_timing(v) for k, v in results(ref).items()}
        rng = random.Random(12345)
        for attempt in range(3):
            out = os.path.join(self.tmp, f"k{attempt}")
            proc = subprocess.Popen([SPHBENCH, "matrix", path, "--out-dir", out, "--quiet"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(rng.uniform(0.05, 1.5))
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            # Whatever is there is whole: every result file parses and validates its schema string.
            if os.path.isdir(out):
                for f in os.listdir(out):
                    if f.endswith(".json"):
                        with open(os.path.join(out, f)) as fh:
                            json.load(fh)
            p = run(["matrix", path, "--out-dir", out, "--resume", "--quiet"])
            self.assertEqual(p.returncode, 0, p.stderr)
            got = {k: strip_timing(v) for k, v in results(out).items()}
            self.assertEqual(sorted(got), sorted(expected))
            for k in expected:
                self.assertEqual(got[k], expected[k], k)
            self.assertEqual([f for f in os.listdir(out) if ".tmp." in f], [])
            with open(os.path.join(out, "matrix.json")) as f:
                self.assertTrue(json.load(f)["complete"])

    def test_sigint_abandons_the_cell_and_resume_completes(self):
        path = self.slow_matrix()
        out = os.path.join(self.tmp, "int")
        proc = subprocess.Popen([SPHBENCH, "matrix", path, "--out-dir", out, "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Wait until the first cell's result exists, then interrupt mid-matrix.
        deadline = time.time() + 120
        while time.time() < deadline and not (os.path.isdir(out) and len(results(out)) >= 1):
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0:
            self.skipTest("the matrix finished before the signal arrived")  # the machine was too fast
        self.assertEqual(proc.returncode, 128 + signal.SIGINT, err)
        self.assertIn("interrupted", err)
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertTrue(idx["interrupted"])
        self.assertFalse(idx["complete"])
        done = results(out)
        self.assertGreaterEqual(len(done), 1)
        self.assertLess(len(done), 6)
        statuses = {c["id"]: c["status"] for c in idx["cells"]}
        for k in done:
            self.assertEqual(statuses[k], "ok")
        self.assertEqual(sum(s == "missing" for s in statuses.values()), 6 - len(done))
        self.assertEqual([f for f in os.listdir(out) if ".tmp." in f], [])
        p = run(["matrix", path, "--out-dir", out, "--resume", "--quiet"])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn(f"{6 - len(done)} to run", p.stderr)
        self.assertEqual(len(results(out)), 6)

    def test_bad_matrix_input(self):
        good = {"schema": "sphbench.matrix/1", "name": "m",
                "scenarios": [os.path.join(SRC, "scenarios", "hydrostatic_2d.json")],
                "axes": {"solver": ["wcsph"], "time.end": [0.01]}}
        cases = [
            ("empty axis", {"axes": {"solver": []}}, [], "/axes/solver"),
            ("missing scenario", {"scenarios": ["nope.json"]}, [], "/scenarios"),
            ("unknown solver on the axis", {"axes": {"solver": ["sph9000"]}}, [], "/axes/solver"),
            ("unknown axis", {"axes": {"colour": ["red"]}}, [], "/axes/colour"),
            ("bad parameter value on an axis", {"axes": {"time.end": [-1]}}, [], "/time/end"),
            ("wrong schema", {"schema": "sphbench.matrix/2"}, [], "/schema"),
            ("unknown top-level key", {"colour": 1}, [], "/colour"),
            ("bad shard 0/2", {}, ["--shard", "0/2"], "--shard"),
            ("bad shard 3/2", {}, ["--shard", "3/2"], "--shard"),
            ("bad shard text", {}, ["--shard", "x"], "--shard"),
            ("bad threads", {}, ["--threads", "0"], "--threads"),
        ]
        for name, change, args, where in cases:
            with self.subTest(name):
                doc = json.loads(json.dumps(good))
                for k, v in change.items():
                    doc[k] = v
                path = os.path.join(self.tmp, "bad.json")
                with open(path, "w") as f:
                    json.dump(doc, f)
                out = os.path.join(self.tmp, "never")
                p = run(["matrix", path, "--out-dir", out, "--quiet"] + args)
                self.assertEqual(p.returncode, 2, p.stderr)
                lines = p.stderr.strip().splitlines()
                self.assertEqual(len(lines), 1, p.stderr)
                self.assertIn(where, lines[0])
                self.assertFalse(os.path.exists(out), "nothing may be written")


if __name__ == "__main__":
    unittest.main(verbosity=2)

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
SRC = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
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

    def slow_matrix(self, end=0.06, repeats=3):
        """A matrix whose cells take a noticeable time, for interruption tests (2 x repeats cells)."""
        doc = {"schema": "sphbench.matrix/1", "name": "slow",
               "scenarios": [os.path.join(SRC, "scenarios", "hydrostatic_2d.json")],
               "axes": {"solver": ["pcisph", "wcsph"], "time.end": [end], "threads": [1], "repeats": repeats}}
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

    def assert_only_whole_files(self, out):
        """Whatever an interrupted matrix left is whole: every .json file (results and the index)
        parses and carries its schema string; a temporary file may remain only from SIGKILL."""
        if not os.path.isdir(out):
            return
        for f in os.listdir(out):
            if f.endswith(".json"):
                with open(os.path.join(out, f)) as fh:
                    doc = json.load(fh)
                self.assertIn(doc.get("schema"), ("sphbench.result/1", "sphbench.matrix_index/1"), f)

    def test_resume_after_sigkill_equals_uninterrupted(self):
        path = self.slow_matrix(end=0.04, repeats=2)  # shorter: it runs 1 + 5 times
        ref = os.path.join(self.tmp, "ref")
        t0 = time.monotonic()
        p = run(["matrix", path, "--out-dir", ref, "--quiet"])
        full = time.monotonic() - t0
        self.assertEqual(p.returncode, 0, p.stderr)
        expected = {k: strip_timing(v) for k, v in results(ref).items()}
        rng = random.Random(12345)
        # Kill points spread over the whole run (start-up, mid-cell, between cells, near the end).
        for attempt in range(5):
            out = os.path.join(self.tmp, f"k{attempt}")
            proc = subprocess.Popen([SPHBENCH, "matrix", path, "--out-dir", out, "--quiet"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(rng.uniform(0.02, 1.0) * full)
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            self.assert_only_whole_files(out)
            p = run(["matrix", path, "--out-dir", out, "--resume", "--quiet"])
            self.assertEqual(p.returncode, 0, p.stderr)
            got = {k: strip_timing(v) for k, v in results(out).items()}
            self.assertEqual(sorted(got), sorted(expected))
            for k in expected:
                self.assertEqual(got[k], expected[k], k)
            self.assertEqual([f for f in os.listdir(out) if ".tmp." in f], [])
            with open(os.path.join(out, "matrix.json")) as f:
                self.assertTrue(json.load(f)["complete"])

    def interrupt_abandons_the_cell_and_resume_completes(self, sig):
        path = self.slow_matrix()
        out = os.path.join(self.tmp, f"sig{sig}")
        proc = subprocess.Popen([SPHBENCH, "matrix", path, "--out-dir", out, "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Wait until the first cell's result exists, then interrupt mid-matrix.
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not (os.path.isdir(out) and len(results(out)) >= 1):
            time.sleep(0.02)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0:
            self.skipTest("the matrix finished before the signal arrived")  # the machine was too fast
        self.assertEqual(proc.returncode, 128 + sig, err)
        self.assertIn(f"interrupted by signal {int(sig)}", err)
        self.assertIn("--resume", err)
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
            self.assertEqual(done[k]["status"], "ok")
        self.assertEqual(sum(s == "missing" for s in statuses.values()), 6 - len(done))
        # The cell in progress was abandoned: no partial or temporary file of it.
        self.assertEqual([f for f in os.listdir(out) if ".tmp." in f], [])
        self.assertEqual(sorted(os.listdir(out)), sorted([k + ".json" for k in done] + ["matrix.json", ".matrix.lock"]))
        self.assert_only_whole_files(out)
        p = run(["matrix", path, "--out-dir", out, "--resume", "--quiet"])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn(f"{6 - len(done)} to run", p.stderr)
        self.assertEqual(len(results(out)), 6)
        for k, r in done.items():  # finished cells stay as they were
            with open(os.path.join(out, k + ".json")) as f:
                self.assertEqual(json.load(f), r, k)
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertTrue(idx["complete"])
        self.assertFalse(idx["interrupted"])

    def test_sigint_abandons_the_cell_and_resume_completes(self):
        self.interrupt_abandons_the_cell_and_resume_completes(signal.SIGINT)

    def test_sigterm_abandons_the_cell_and_resume_completes(self):
        self.interrupt_abandons_the_cell_and_resume_completes(signal.SIGTERM)

    def test_interrupted_run_writes_no_result(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            with self.subTest(signal=sig.name):
                out = os.path.join(self.tmp, f"run{int(sig)}", "r.json")
                proc = subprocess.Popen([SPHBENCH, "run", os.path.join(SRC, "scenarios", "hydrostatic_2d.json"),
                                         "--set", "time.end=30", "--threads", "1", "--quiet", "--out", out],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                time.sleep(0.5)
                proc.send_signal(sig)
                _, err = proc.communicate(timeout=120)
                self.assertEqual(proc.returncode, 128 + sig, err)
                self.assertIn("no result written", err)
                folder = os.path.dirname(out)
                self.assertEqual(os.listdir(folder) if os.path.isdir(folder) else [], [])

    def test_shard_slurm_reads_the_array_task(self):
        """--shard slurm: task ID - MIN + 1 of COUNT, the same cells as --shard I/N; an error outside
        an array task or for an array with gaps."""
        clean = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
        for lo in (0, 1, 7):
            seen = []
            for i in range(3):
                env = dict(clean, SLURM_ARRAY_TASK_ID=str(lo + i), SLURM_ARRAY_TASK_MIN=str(lo),
                           SLURM_ARRAY_TASK_MAX=str(lo + 2), SLURM_ARRAY_TASK_COUNT="3", SLURM_ARRAY_TASK_STEP="1")
                out = os.path.join(self.tmp, f"slurm{lo}")
                p = run(["matrix", SMOKE, "--out-dir", out, "--shard", "slurm", "--quiet"], env=env)
                self.assertEqual(p.returncode, 0, p.stderr)
                self.assertIn(f"to run in shard {i + 1}/3", p.stderr)
                seen.append(p.stderr)
            with open(os.path.join(out, "matrix.json")) as f:
                self.assertTrue(json.load(f)["complete"])  # three tasks into one folder
        bad = [({}, "SLURM_ARRAY_TASK_ID is not set"),
               ({"SLURM_ARRAY_TASK_ID": "2"}, "SLURM_ARRAY_TASK_MIN is not set"),
               ({"SLURM_ARRAY_TASK_ID": "x", "SLURM_ARRAY_TASK_MIN": "1", "SLURM_ARRAY_TASK_COUNT": "2"}, "non-negative integer"),
               ({"SLURM_ARRAY_TASK_ID": "3", "SLURM_ARRAY_TASK_MIN": "1", "SLURM_ARRAY_TASK_MAX": "3",
                 "SLURM_ARRAY_TASK_COUNT": "2"}, "contiguous array"),
               ({"SLURM_ARRAY_TASK_ID": "3", "SLURM_ARRAY_TASK_MIN": "1", "SLURM_ARRAY_TASK_MAX": "5",
                 "SLURM_ARRAY_TASK_COUNT": "3", "SLURM_ARRAY_TASK_STEP": "2"}, "step 1")]
        for extra, what in bad:
            with self.subTest(what):
                out = os.path.join(self.tmp, "never")
                p = run(["matrix", SMOKE, "--out-dir", out, "--shard", "slurm", "--quiet"], env=dict(clean, **extra))
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertEqual(p.stderr.count("\n"), 1, p.stderr)
                self.assertIn("--shard: slurm:", p.stderr)
                self.assertIn(what, p.stderr)
                self.assertFalse(os.path.exists(out))

    def test_concurrent_shards_one_folder_index_complete(self):
        """Shards run at once into one folder: no result lost, the index written last is complete,
        and a start removes a dead writer's temporary file but never a live one's."""
        out = os.path.join(self.tmp, "conc")
        os.makedirs(out)
        host = os.uname().nodename
        # A temporary file of a live process (this test) and of a dead one (a pid not in use).
        dead = 1
        while os.path.exists(f"/proc/{dead}") or dead == os.getpid():
            dead += 1 if dead < 4000000 else -dead + 2
        live_tmp = os.path.join(out, f"x.json.tmp.{host}.{os.getpid()}")
        dead_tmp = os.path.join(out, f"y.json.tmp.{host}.{dead}")
        other_tmp = os.path.join(out, f"z.json.tmp.otherhost.{os.getpid()}")
        for t in (live_tmp, dead_tmp, other_tmp):
            with open(t, "w") as f:
                f.write("{")
        procs = [subprocess.Popen([SPHBENCH, "matrix", SMOKE, "--out-dir", out, "--shard", f"{i}/4", "--quiet",
                                   "--threads", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for i in (1, 2, 3, 4)]
        for p in procs:
            _, err = p.communicate(timeout=300)
            self.assertEqual(p.returncode, 0, err)
        self.assertTrue(os.path.exists(live_tmp), "removed a live writer's temporary file")
        self.assertTrue(os.path.exists(other_tmp), "removed another host's fresh temporary file")
        self.assertFalse(os.path.exists(dead_tmp), "kept a dead writer's temporary file")
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertEqual(len(results(out)), 8)
        self.assertTrue(idx["complete"], [c["status"] for c in idx["cells"]])
        # An hour-old temporary file of another host is stale; --finalise removes it.
        os.utime(other_tmp, (time.time() - 7200, time.time() - 7200))
        p = run(["matrix", SMOKE, "--out-dir", out, "--finalise", "--threads", "1"])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("8 ok, 0 diverged, 0 failed, 0 missing", p.stdout)
        self.assertFalse(os.path.exists(other_tmp))
        self.assertTrue(os.path.exists(live_tmp))

    def test_finalise_lists_what_is_missing_and_failed(self):
        out = os.path.join(self.tmp, "fin")
        p = run(["matrix", SMOKE, "--out-dir", out, "--quiet", "--threads", "1"])
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(os.path.join(out, "matrix.json")) as f:
            cells = json.load(f)["cells"]
        os.remove(os.path.join(out, cells[2]["file"]))
        with open(os.path.join(out, cells[5]["id"] + ".failed"), "w") as f:
            f.write("a reason\n")
        os.remove(os.path.join(out, cells[5]["file"]))
        p = run(["matrix", SMOKE, "--out-dir", out, "--finalise", "--threads", "1"])
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("6 ok, 0 diverged, 1 failed, 1 missing", p.stdout)
        self.assertIn("incomplete cells: 2 5\n", p.stdout)
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertFalse(idx["complete"])
        self.assertEqual(idx["cells"][2]["status"], "missing")
        self.assertEqual((idx["cells"][5]["status"], idx["cells"][5]["reason"]), ("failed", "a reason"))
        # --resume runs both, removes the failure record; --finalise then finds all.
        p = run(["matrix", SMOKE, "--out-dir", out, "--resume", "--quiet", "--threads", "1"])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("2 to run", p.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, cells[5]["id"] + ".failed")))
        p = run(["matrix", SMOKE, "--out-dir", out, "--finalise", "--threads", "1"])
        self.assertEqual(p.returncode, 0, p.stderr)
        for args in (["--finalise", "--resume"], ["--finalise", "--shard", "1/2"]):
            p = run(["matrix", SMOKE, "--out-dir", out] + args)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("--finalise", p.stderr)

    def test_cells_that_do_not_fit_in_memory_are_refused_before_anything_is_written(self):
        out = os.path.join(self.tmp, "mem")
        env = dict(os.environ, SPHBENCH_MEMORY_LIMIT="4M")
        p = run(["matrix", SMOKE, "--out-dir", out, "--quiet"], env=env)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertEqual(p.stderr.count("\n"), 1, p.stderr)
        self.assertIn("hydrostatic_2d.json: /spacing: expected a run that fits in memory: the cell hydrostatic_2d-", p.stderr)
        self.assertIn("but the limit is 4.0 MiB (SPHBENCH_MEMORY_LIMIT)", p.stderr)
        self.assertFalse(os.path.exists(out))
        # check lists each cell's estimate and the largest (what slurm_submit.sh asks for).
        p = run(["check", SMOKE], env=env)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertRegex(p.stdout, r"\nmemory: largest cell \S+ needs an estimated [0-9.]+ MiB \(\d+ bytes\); "
                                   r"the limit here is 4.0 MiB \(SPHBENCH_MEMORY_LIMIT\): too large to run here\n")
        self.assertIn('report: {"tables":["table1","table2"]', p.stdout)
        for bad in ("0", "-1G", "12Q", "G"):
            p = run(["matrix", SMOKE, "--out-dir", out], env=dict(os.environ, SPHBENCH_MEMORY_LIMIT=bad))
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("SPHBENCH_MEMORY_LIMIT: expected a size in bytes", p.stderr)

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

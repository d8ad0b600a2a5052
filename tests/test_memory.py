"""Tests of memory known before it is spent (benchmarks/memory.hpp): `sphbench check` and `run`
refuse an oversized scene (10^8 particles) within seconds and a few MB, with one line naming the
estimate and the limit; the limit's sources (SPHBENCH_MEMORY_LIMIT, Slurm's job memory); `check`
prints exact counts without building large scenes; and the estimate stays above the measured
peak RSS of real runs, by less than a factor of two. CTest runs this as /usr/bin/python3
tests/test_memory.py with SPHBENCH and SPHBENCH_SOURCE_DIR in the environment."""
import json
import os
import shutil
import subprocess
import tempfile
import time
import unittest

SPHBENCH = os.environ.get("SPHBENCH", "build/release/benchmarks/sphbench")
SRC = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SCENARIOS = os.path.join(SRC, "scenarios")


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_") and k != "SPHBENCH_MEMORY_LIMIT"}
    env.setdefault("OMP_WAIT_POLICY", "passive")
    env.update(extra)
    return env


def measured(args, env=None, timeout=300):
    """Runs sphbench; returns (exit status, stdout, stderr, seconds)."""
    t0 = time.monotonic()
    p = subprocess.Popen([SPHBENCH] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=env or clean_env())
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err, time.monotonic() - t0


def peak_rss(args, env=None, timeout=600):
    """Exit status, stderr and peak resident memory (bytes, wait4's ru_maxrss) of one run."""
    p = subprocess.Popen([SPHBENCH] + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env or clean_env())
    deadline = time.monotonic() + timeout
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            p.kill()
            raise AssertionError(f"sphbench {' '.join(args)} took over {timeout} s")
        time.sleep(0.05)
    err = p.stderr.read().decode()
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    return p.returncode, err, usage.ru_maxrss * 1024


def resolved(stdout):
    return json.loads(next(l for l in stdout.splitlines() if l.startswith("resolved: "))[len("resolved: "):])


class MemoryTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sphbench-memory-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_oversized_scenes_refused_within_seconds(self):
        # A cap below the estimate whatever the machine (a CI machine may have the 64 GB that
        # 10^8 3D particles need): the run would otherwise start.
        env = clean_env(SPHBENCH_MEMORY_LIMIT="8G")
        cases = [("splash_3d.json", ["--set", "particles=100000000"]),
                 ("splash_2d.json", ["--set", "particles=100000000"]),
                 ("dam_break_3d.json", ["--set", "particles=60000000"]),
                 ("hydrostatic_3d.json", ["--set", "particles=100000000", "--set", "jitter=0.2"])]
        for name, sets in cases:
            for cmd in ("check", "run"):
                with self.subTest(scenario=name, command=cmd):
                    out = os.path.join(self.tmp, "never.json")
                    args = [cmd, os.path.join(SCENARIOS, name)] + sets + (["--out", out] if cmd == "run" else [])
                    t0 = time.monotonic()
                    code, err, rss = peak_rss(args, env)
                    seconds = time.monotonic() - t0
                    self.assertEqual(code, 2, err)
                    self.assertEqual(err.count("\n"), 1, err)
                    self.assertIn(f"{name}: /particles: expected a run that fits in memory: it needs an estimated", err)
                    self.assertIn("but the limit is 8.0 GiB (SPHBENCH_MEMORY_LIMIT)", err)
                    self.assertLess(seconds, 10, err)
                    self.assertLess(rss, 300 * 2**20, f"{rss / 2**20:.0f} MB to refuse")
                    self.assertFalse(os.path.exists(out))

    def test_limit_from_slurm_job_memory(self):
        scenario = os.path.join(SCENARIOS, "hydrostatic_2d.json")
        for extra, text in [({"SLURM_MEM_PER_NODE": "3"}, "the limit is 3.0 MiB (the Slurm job's memory, SLURM_MEM_PER_NODE=3 MB)"),
                            ({"SLURM_MEM_PER_CPU": "2", "SLURM_CPUS_ON_NODE": "3"},
                             "the limit is 6.0 MiB (the Slurm job's memory, SLURM_MEM_PER_CPU=2 MB x 3 CPUs)"),
                            ({"SLURM_MEM_PER_CPU": "4", "SLURM_CPUS_PER_TASK": "2"},
                             "the limit is 8.0 MiB (the Slurm job's memory, SLURM_MEM_PER_CPU=4 MB x 2 CPUs)")]:
            with self.subTest(extra):
                code, out, err, _ = measured(["run", scenario, "--out", os.path.join(self.tmp, "x.json")], clean_env(**extra))
                self.assertEqual(code, 2, err)
                self.assertIn(text, err)
        code, out, err, _ = measured(["check", scenario], clean_env(SLURM_MEM_PER_NODE="100000"))
        self.assertEqual(code, 0, err)

    def test_check_counts_exactly_and_builds_only_small_scenes(self):
        # Counts printed by check equal the built ones in a run's result (2D, 3D, jitter, an obstacle).
        obstacle2 = '[{"min": [0.45, 0.0], "max": [0.55, 0.23]}]'
        cases = [("hydrostatic_2d.json", ["--set", "particles=3000"]),
                 ("splash_3d.json", ["--set", "particles=5000", "--set", "jitter=0.3"]),
                 ("dam_break_2d.json", ["--set", "particles=2500", "--set", "obstacles=" + obstacle2])]
        for name, sets in cases:
            with self.subTest(name):
                path = os.path.join(SCENARIOS, name)
                code, out, err, _ = measured(["check", path, "--solver", "wcsph"] + sets)
                self.assertEqual(code, 0, err)
                r = resolved(out)
                result = os.path.join(self.tmp, "r.json")
                code, _, err, _ = measured(["run", path, "--solver", "wcsph", "--set", "time.end=0.0005", "--set", "time.dt_max=0.0001", "--set", "measure.snapshots=[]", "--threads", "1",
                                            "--quiet", "--out", result] + sets)
                self.assertEqual(code, 0, err)
                with open(result) as f:
                    run = json.load(f)["run"]
                self.assertEqual((r["fluid_particles"], r["boundary_particles"]),
                                 (run["fluid_particles"], run["boundary_particles"]))
                self.assertIn("initial_dt", r["solvers"]["wcsph"])  # built: small
        # Above the build limit: counted and estimated, not built (no initial dt), in a second.
        code, out, err, seconds = measured(["check", os.path.join(SCENARIOS, "splash_3d.json"), "--set", "particles=2000000"])
        if code == 2:
            self.skipTest(f"this machine has less memory than a 2-million-particle run: {err}")
        self.assertEqual(code, 0, err)
        r = resolved(out)
        self.assertNotIn("initial_dt", r["solvers"]["wcsph"])
        self.assertIn("not built above", out)
        self.assertGreater(r["fluid_particles"], 1900000)
        self.assertLess(seconds, 5)

    def test_estimate_is_above_measured_peak_and_within_twice(self):
        # The model must not promise less than a run takes (a refused run is better than an
        # OOM kill), nor ask a cluster for more than twice what it uses.
        cases = [("splash_3d.json", "pcisph_splash", 60000), ("splash_2d.json", "pcisph_splash", 60000),
                 ("dam_break_3d.json", "wcsph", 40000)]
        for name, solver, n in cases:
            with self.subTest(scenario=name, solver=solver):
                path = os.path.join(SCENARIOS, name)
                sets = ["--solver", solver, "--set", f"particles={n}"]
                code, out, err, _ = measured(["check", path] + sets)
                self.assertEqual(code, 0, err)
                estimate = resolved(out)["memory"]["estimated_peak_bytes"]
                code, err, rss = peak_rss(["run", path] + sets + ["--set", "time.dt=0.0002", "--set", "time.dt_max=0.0002", "--set", "time.end=0.001",
                                                                   "--set", "measure.snapshots=[]", "--threads", "2",
                                                                   "--quiet", "--out", os.path.join(self.tmp, "r.json")])
                self.assertEqual(code, 0, err)
                self.assertGreater(estimate, rss, f"estimate {estimate / 2**20:.1f} MB, measured {rss / 2**20:.1f} MB")
                self.assertLess(estimate, 2 * rss, f"estimate {estimate / 2**20:.1f} MB, measured {rss / 2**20:.1f} MB")

    def test_bad_memory_limit(self):
        for bad in ("0", "abc", "5X", "-3M"):
            with self.subTest(bad):
                code, _, err, _ = measured(["check", os.path.join(SCENARIOS, "hydrostatic_2d.json")],
                                           clean_env(SPHBENCH_MEMORY_LIMIT=bad))
                self.assertEqual(code, 2, err)
                self.assertEqual(err.count("\n"), 1, err)
                self.assertIn(f"SPHBENCH_MEMORY_LIMIT: expected a size in bytes such as 4G, 512M or 1000000, got '{bad}'", err)


if __name__ == "__main__":
    unittest.main(verbosity=2)

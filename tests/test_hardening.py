#!/usr/bin/python3
"""Hardening tests of the sphbench program (issue 6): divergence and run-to-run determinism.

CTest runs it as `/usr/bin/python3 tests/test_hardening.py` with the environment
    SPHBENCH             path of the sphbench binary
    SPHBENCH_SOURCE_DIR  the repository root
By hand:
    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_hardening.py

- Divergence (DESIGN section 5): a deliberately unstable scenario (tests/data/hardening/) is not a
  crash but a result with status `diverged`, the reason and the time (`failed_at`), written like any
  other result (schemas/result.schema.json), with exit status 0, and within a bounded wall time.
- Determinism: two identical runs of every registered solver give bitwise identical results but
  for the timing fields (the stripping rule of tests/test_cli.py), and identical snapshots.
  test_cli.py compares --threads 1 with --threads 2; this compares one run with the next.
- The fuzz corpus (fuzz/corpus) through the program: each input is valid or clean bad input.
"""
import glob
import json
import math
import os
import re
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_cli import (SCENARIOS, SOURCE_DIR, SPHBENCH, SphbenchTestCase, first_difference,  # noqa: E402
                      load_schema, sphbench, strip_timing)

import validate  # noqa: E402  scripts/validate.py (test_cli put scripts/ on the path)

DATA = os.path.join(SOURCE_DIR, "tests", "data", "hardening")
WALL_LIMIT_S = 60  # a diverging run must end well within this (it takes well under a second)

# What position_divergence and density_divergence (common/metrics.cpp) report.
REASONS = re.compile(r"^(non-finite position or velocity|a particle left the container by more than h"
                     r"|non-finite density|density error \S+ above 1)")


def registered_solvers(cwd):
    listing = sphbench(["list"], cwd).stdout
    return [s for s in ("wcsph", "pcisph", "pcisph_splash") if re.search(rf"^  {s}: ", listing, re.M)]


class HardeningCase(SphbenchTestCase):
    @classmethod
    def setUpClass(cls):
        cls.result_schema = load_schema("result")

    def run_result(self, args, out):
        """Runs `sphbench run ARGS --out OUT --quiet`; returns (result, wall seconds)."""
        t0 = time.monotonic()
        proc = sphbench(["run"] + args + ["--out", out, "--quiet"], self.tmp)
        wall = time.monotonic() - t0
        self.assertEqual(proc.returncode, 0, f"sphbench run {' '.join(args)}\nstderr: {proc.stderr}")
        self.assertEqual(proc.stderr, "", "--quiet run wrote to stderr")
        self.assertIn(f"result: {out}", proc.stdout)
        with open(out, encoding="utf-8") as f:
            result = json.load(f, parse_constant=validate._reject_constant)
        errors = [f"{validate.pointer(e.absolute_path)}: {e.message}" for e in self.result_schema.iter_errors(result)]
        self.assertFalse(errors, f"result does not match schemas/result.schema.json: {errors[:5]}")
        return result, proc.stdout, wall


class TestDivergence(HardeningCase):
    CASES = [
        # (scenario file in tests/data/hardening, solver)
        ("unstable_wcsph_low_c.json", "wcsph"),
        ("unstable_fixed_dt.json", "wcsph"),
        ("unstable_fixed_dt.json", "pcisph"),
        ("unstable_fixed_dt.json", "pcisph_splash"),
    ]

    def test_unstable_scenarios_end_diverged_with_time_and_reason(self):
        solvers = registered_solvers(self.tmp)
        for name, solver in self.CASES:
            with self.subTest(scenario=name, solver=solver):
                if solver not in solvers:
                    self.skipTest(f"solver {solver} is not registered")
                path = os.path.join(DATA, name)
                with open(path, encoding="utf-8") as f:
                    t_end = json.load(f)["time"]["end"]
                out = os.path.join(self.tmp, f"{name[:-5]}-{solver}.json")
                result, stdout, wall = self.run_result([path, "--solver", solver, "--threads", "2"], out)
                shown = f"{name} with {solver}: status {result['status']!r}, reason {result.get('reason')!r}"

                self.assertLess(wall, WALL_LIMIT_S, f"{shown}: took {wall:.1f} s of wall time")
                self.assertLess(result["summary"]["wall_s"], WALL_LIMIT_S, shown)
                self.assertEqual(result["status"], "diverged", shown)
                self.assertRegex(result["reason"], REASONS, shown)
                # failed_at: the start of the step that found the state diverged, before the end.
                failed_at = result["failed_at"]
                self.assertTrue(math.isfinite(failed_at) and 0 <= failed_at < t_end, shown)
                self.assertAlmostEqual(result["summary"]["sim_time"], failed_at, delta=1e-9, msg=shown)
                self.assertLess(result["summary"]["sim_time"], 0.5 * t_end, f"{shown}: diverged late or not at all")
                self.assertEqual(result["run"]["solver"], solver)
                # The summary line says so too, with the reason.
                self.assertIn("status diverged", stdout)
                self.assertIn(result["reason"], stdout)
        # Nothing but the results (atomic writes leave no temporary file).
        self.assertEqual(sorted(p for p in os.listdir(self.tmp) if not p.endswith(".json")), [])


class TestDeterminism(HardeningCase):
    # Short runs with jitter (the seeded random offsets) and a snapshot, in 2D and 3D: a few hundred
    # WCSPH steps, a few PCISPH steps (dt_max bounds them). More jitter makes pcisph_splash diverge
    # in its first step on these coarse lattices (a result, but not what this test compares).
    CASES = [
        ("dam_break_2d", [os.path.join(SCENARIOS, "dam_break_2d.json"), "--set", "particles=800",
                          "--set", "time.end=0.02", "--set", "measure.every=1", "--set", "measure.snapshots=[0.01]",
                          "--set", "jitter=0.05", "--set", "seed=11"]),
        ("splash_3d", [os.path.join(SCENARIOS, "splash_3d.json"), "--set", "particles=1000",
                       "--set", "time.end=0.015", "--set", "measure.every=1", "--set", "measure.snapshots=[0.01]",
                       "--set", "jitter=0.05", "--set", "seed=5"]),
    ]

    def test_two_identical_runs_give_identical_results(self):
        # The second run on one thread: the same numbers for any thread count (DESIGN section 5).
        for solver in registered_solvers(self.tmp):
            for name, args in self.CASES:
                with self.subTest(scenario=name, solver=solver):
                    runs = []
                    # The paper's improved term (divergence_where = all, the default) diverges in the
                    # first step of this 5%-jittered start at its 1e-4 tolerance (docs/physics_notes.md:
                    # its loop has no fixed point there); determinism is tested on its variant that runs.
                    extra = ["--set", "solver.pcisph_splash.divergence_where=compressed"] if solver == "pcisph_splash" else []
                    for k in (2, 1):
                        out = os.path.join(self.fresh(f"{name}-{solver}-{k}"), "result.json")
                        result, _, _ = self.run_result(args + extra + ["--solver", solver, "--threads", str(k)], out)
                        runs.append((out, result))
                    (out1, r1), (out2, r2) = runs
                    self.assertEqual(r1["status"], "ok", f"{name} with {solver}: {r1.get('reason')}")
                    self.assertGreater(r1["summary"]["steps"], 1)
                    diff = first_difference(strip_timing(r1), strip_timing(r2))
                    self.assertIsNone(diff, f"{name} with {solver}: two identical runs differ at {diff}")
                    # The snapshots (VTK of the fluid) are bitwise identical too.
                    self.assertEqual(len(r1["snapshots"]), 1)
                    for s in r1["snapshots"]:
                        with open(os.path.join(os.path.dirname(out1), s["file"]), "rb") as f1, \
                                open(os.path.join(os.path.dirname(out2), s["file"]), "rb") as f2:
                            self.assertEqual(f1.read(), f2.read(), f"{name} with {solver}: snapshot {s['file']} differs")


class TestFuzzCorpusThroughTheProgram(HardeningCase):
    """The fuzz corpus (fuzz/corpus, see scripts/fuzz.sh) through `sphbench check`: every input is
    valid (exit 0) or bad input (exit 2, one line on stderr), never an internal error or a crash.
    A corpus file's leading "#set key=value" lines become --set options."""

    def test_every_corpus_input_is_accepted_or_rejected_cleanly(self):
        files = sorted(glob.glob(os.path.join(SOURCE_DIR, "fuzz", "corpus", "*")))
        self.assertTrue(files, "no fuzz corpus")
        cwd = self.fresh("cwd")
        for k, path in enumerate(files):
            with self.subTest(input=os.path.basename(path)):
                with open(path, "rb") as f:
                    data = f.read()
                sets = []
                while data.startswith(b"#set "):
                    line, _, data = data.partition(b"\n")
                    sets += [b"--set", line[5:]]
                scenario = os.path.join(self.fresh(f"in{k}"), "scenario.json")
                with open(scenario, "wb") as f:
                    f.write(data)
                proc = subprocess.run([SPHBENCH, "check", scenario] + sets, cwd=cwd, capture_output=True, timeout=120)
                stderr = proc.stderr.decode("utf-8", "replace")
                shown = f"sphbench check {os.path.basename(path)}: exit {proc.returncode}, stderr {stderr!r}"
                self.assertIn(proc.returncode, (0, 2), shown)
                if proc.returncode == 2:
                    self.assertEqual(stderr.count("\n"), 1, shown)
                    self.assertTrue(stderr.startswith("sphbench: ") and stderr.endswith("\n"), shown)
        self.assertEqual(os.listdir(cwd), [])

    # Inputs the fuzzer found (or that guard what it found), each with what stderr must name.
    FOUND = [
        # An overflowing lattice count (1e12 x 1e12 points): signed overflow before the fix.
        ("bad_flat_wide_3d", "/particles:"),
        # A thin box whose volume allows 1e8 particles but whose lattice holds 5e8.
        ("bad_thin_fluid_many_points", "/spacing:"),
        # max - min overflows to infinity.
        ("bad_huge_coordinates", "/container/max:"),
        # An invalid UTF-8 --set value: an uncaught JSON type error (exit 3) before the fix.
        ("set_invalid_utf8_name", "--set:"),
        # A --set number beyond double range: an uncaught JSON out_of_range (exit 3) before the fix.
        ("set_number_overflow", "/time/end:"),
        # 10^5 nested arrays followed by more keys: a stack overflow under ASan (the ordered
        # object copies its members as it grows) before nesting was limited.
        ("bad_nested_100000_jitter", "/jitter:"),
        ("bad_nested_100000_solver", "/solver/pcisph_splash/error_term:"),
    ]

    def test_found_inputs_are_bad_input(self):
        cwd = self.fresh("cwd")
        for name, expected in self.FOUND:
            with self.subTest(input=name):
                with open(os.path.join(SOURCE_DIR, "fuzz", "corpus", name), "rb") as f:
                    data = f.read()
                sets = []
                while data.startswith(b"#set "):
                    line, _, data = data.partition(b"\n")
                    sets += [b"--set", line[5:]]
                folder = self.fresh(name)
                scenario = os.path.join(folder, "scenario.json")
                with open(scenario, "wb") as f:
                    f.write(data)
                out = os.path.join(folder, "result.json")
                proc = subprocess.run([SPHBENCH, "run", scenario, "--out", out, "--quiet"] + sets, cwd=cwd,
                                      capture_output=True, timeout=120)
                stderr = proc.stderr.decode("utf-8", "replace")
                self.assertEqual(proc.returncode, 2, stderr)
                self.assertIn(expected, stderr)
                self.assertEqual(stderr.count("\n"), 1, stderr)
                self.assertEqual(os.listdir(folder), ["scenario.json"])
        self.assertEqual(os.listdir(cwd), [])


if __name__ == "__main__":
    unittest.main(verbosity=2)

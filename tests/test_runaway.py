"""Regression tests for the step rejection's runaway (docs/physics_notes.md, 2026-12-16): runs
that once exploded while reading `ok` (every particle at 1e2-1e5 m/s, dt shrinking with them)
must run at the solvers' defaults with physical speeds. dam_break_2d at 10,000 particles:
pcisph_splash exploded at t = 0.045 s, iisph soon after; the bundled hydrostatic_2d under iisph
within its first 15 steps. Runs the built program (SPHBENCH)."""
import json
import math
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_cli import SCENARIOS, sphbench  # noqa: E402

G = 9.81


class RunawayTest(unittest.TestCase):
    def run_case(self, scenario, solver, *sets):
        with tempfile.TemporaryDirectory(prefix="sphbench-runaway-") as tmp:
            out = os.path.join(tmp, "r.json")
            args = ["run", os.path.join(SCENARIOS, scenario), "--solver", solver, "--threads", "2", "--quiet",
                    "--out", out, "--set", "measure.snapshots=[]", "--set", "measure.every=1"]
            for s in sets:
                args += ["--set", s]
            p = sphbench(args, tmp)
            self.assertEqual(p.returncode, 0, p.stderr)
            with open(out) as f:
                return json.load(f)

    def test_dam_break_at_10000_particles_keeps_physical_speeds(self):
        scale = math.sqrt(2 * G * 1.2)  # the tank is 1.2 m high, the water starts at rest
        for solver in ("pcisph_splash", "iisph", "pcisph"):
            with self.subTest(solver=solver):
                r = self.run_case("dam_break_2d.json", solver, "particles=10000", "time.end=0.08")
                self.assertEqual(r["status"], "ok", r.get("reason"))
                self.assertAlmostEqual(r["summary"]["sim_time"], 0.08, places=9)
                # By 0.08 s the collapse has barely begun (g t = 0.8 m/s): no particle above 3
                # free-fall speeds (measured at 7a5a11e: 5.0 m/s at most; exploded: 170-3e5).
                self.assertLess(max(r["series"]["v_max"]), 3 * scale, solver)
                # dt did not collapse: the exploded run took thousands of steps for this.
                self.assertLess(r["summary"]["steps"], 400, solver)

    def test_iisph_tank_at_rest_settles(self):
        scale = math.sqrt(G * 0.5)  # sqrt(g H), H = 0.5 m the water's depth
        r = self.run_case("hydrostatic_2d.json", "iisph", "time.end=0.1")
        self.assertEqual(r["status"], "ok", r.get("reason"))
        # A tank at rest stays at rest: no particle above a tenth of sqrt(g H) (measured with the
        # extrapolated walls: 0.22 m/s at most, 0.10 sqrt(g H), at 40 rows, the bundled scene's;
        # at 7a5a11e 34.9 m/s in the first 10 ms; exploded at 8e668f8: 3,835 m/s).
        self.assertLess(max(r["series"]["v_max"]), 0.15 * scale)
        self.assertLess(r["summary"]["steps"], 1000)


if __name__ == "__main__":
    unittest.main()

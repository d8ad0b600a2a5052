#!/usr/bin/python3
"""Tests of scripts/compare.py (slowdowns and accuracy changes between two result folders) on the
report's fixture (tests/report_fixture.py, which runs the built program; see there)."""
import json
import math
import os
import re
import statistics
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import compare, copy_folder, load, result_files, save  # noqa: E402


def tearDownModule():
    fx.cleanup()


def scale_fps(folder, factor):
    for path in result_files(folder):
        doc = load(path)
        doc["summary"]["fps"] *= factor
        for s in doc["samples"]:
            s["fps"] *= factor
        save(path, doc)


def set_fps(folder, by_repeat):
    for path in result_files(folder):
        doc = load(path)
        rep = int(re.search(r"-r([0-9]+)\.json$", path).group(1))
        doc["summary"]["fps"] = by_repeat[rep]
        save(path, doc)


def compare_json(base, new, *extra):
    p = compare(base, new, "--json", *extra)
    return p.returncode, (json.loads(p.stdout) if p.stdout.strip() else None), p


def planted(new_name, cid, change):
    """(the hydro folder, a copy named new_name whose cell cid has had change(doc) applied)."""
    changed = copy_folder("hydro", new_name)
    path = os.path.join(changed, cid + ".json")
    doc = load(path)
    change(doc)
    save(path, doc)
    return fx.folder("hydro"), changed


class CompareTest(unittest.TestCase):
    def test_identical_pair_passes(self):
        hydro = fx.folder("hydro")
        p = compare(hydro, hydro)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("no change", p.stdout)
        twin = copy_folder("hydro", "hydro_copy")
        rc, r, p = compare_json(hydro, twin)
        self.assertEqual(rc, 0, p.stdout)
        self.assertEqual((r["slowdowns"], r["accuracy_changes"]), (0, 0))
        timed = [e for e in r["speed"] if e["ratio"] is not None]
        self.assertEqual(len(timed), 8)  # 2 particle counts x 4 solver variants; the diverged cell is not timed
        self.assertTrue(all(e["ratio"] == 1.0 and e["n"] == 2 for e in timed))

    def test_planted_slowdown_is_flagged(self):
        # Single repeats: the threshold alone decides, a halving is always flagged.
        base = fx.folder("splash")
        slow = copy_folder("splash", "splash_slow")
        scale_fps(slow, 0.5)
        rc, r, p = compare_json(base, slow)
        self.assertEqual(rc, 1, p.stdout)
        self.assertEqual(r["slowdowns"], 4)
        self.assertEqual(r["accuracy_changes"], 0, r["accuracy"])
        p = compare(base, slow)
        self.assertEqual(p.returncode, 1)
        self.assertIn("SLOWER", p.stdout)
        # Two repeats: flagged unless the baseline repeats' own spread is so large (> 25 %) that a
        # halving is within the noise (tiny runs on a busy machine can be that noisy).
        base = fx.folder("hydro")
        slow = copy_folder("hydro", "hydro_slow")
        scale_fps(slow, 0.5)
        rc, r, p = compare_json(base, slow)
        expected = 0
        for e in r["speed"]:
            if e["ratio"] is None:
                continue
            self.assertTrue(math.isclose(e["ratio"], 0.5, rel_tol=1e-12), e)
            bf = e["baseline_fps"]
            spread = statistics.stdev(bf) / statistics.fmean(bf)
            self.assertTrue(math.isclose(e["baseline_spread"], spread, rel_tol=1e-9), e)
            self.assertEqual(e["slowdown"], 0.5 < 1 - max(0.1, 2 * spread), e)
            expected += e["slowdown"]
        self.assertEqual(r["slowdowns"], expected)
        self.assertEqual(r["accuracy_changes"], 0, r["accuracy"])
        self.assertEqual(rc, 1 if expected else 0, p.stdout)

    def test_shard_against_whole_baseline(self):
        # A folder whose index lists cells it has no result for (another shard's) compares the
        # cells it has and lists the rest as not compared: neither a slowdown nor a change.
        base = fx.folder("splash")
        shard = copy_folder("splash", "splash_shard")
        files = result_files(shard)
        self.assertGreater(len(files), 1)
        os.remove(files[0])
        dropped = os.path.basename(files[0])[:-len(".json")]
        for a, b in ((base, shard), (shard, base)):
            rc, r, p = compare_json(a, b)
            self.assertEqual(rc, 0, p.stdout)
            self.assertEqual((r["slowdowns"], r["accuracy_changes"]), (0, 0), r["accuracy"])
            self.assertIn(dropped, [e["cell"] for e in r["not_compared"]])
            self.assertNotIn(dropped, [c for e in r["speed"] for c in e["cells"]])
        # A planted change in a cell both have is still found.
        doc = load(files[1])
        doc["summary"]["density_error_avg"] = 2 * (doc["summary"]["density_error_avg"] or 1.0) + 1.0
        save(files[1], doc)
        rc, r, p = compare_json(base, shard)
        self.assertEqual((rc, r["accuracy_changes"]), (1, 1), p.stdout)

    def test_noise_aware(self):
        quiet = copy_folder("hydro", "hydro_quiet")
        noisy = copy_folder("hydro", "hydro_noisy")
        new = copy_folder("hydro", "hydro_new")
        set_fps(quiet, {0: 100.0, 1: 104.0})   # spread 2.8 %: limit 0.9
        set_fps(noisy, {0: 100.0, 1: 150.0})   # spread 28 %: limit 0.43
        set_fps(new, {0: 80.0, 1: 82.0})       # ratio 81 / 102 = 0.79 or 81 / 125 = 0.65
        rc, r, _ = compare_json(quiet, new)
        self.assertEqual(rc, 1)
        self.assertTrue(all(e["slowdown"] for e in r["speed"] if e["ratio"] is not None))
        rc, r, p = compare_json(noisy, new)
        self.assertEqual(rc, 0, p.stdout)
        self.assertFalse(any(e["slowdown"] for e in r["speed"]))
        # Without repeats the threshold alone decides: 0.85 passes at 0.1, fails at 0.2... the other way.
        single_base = copy_folder("splash", "splash_base")
        single_new = copy_folder("splash", "splash_85")
        set_fps(single_base, {0: 100.0})
        set_fps(single_new, {0: 85.0})
        self.assertEqual(compare(single_base, single_new).returncode, 1)
        self.assertEqual(compare(single_base, single_new, "--threshold", "0.2").returncode, 0)
        # Faster is reported, never flagged.
        self.assertEqual(compare(single_new, single_base).returncode, 0)

    def test_planted_accuracy_change_is_flagged(self):
        def change(doc):
            doc["summary"]["density_error_avg"] *= 1 + 1e-6
            doc["samples"][3]["iterations_avg"] += 1
        cid = "hydrostatic_2d-pcisph_splash-error_term=max-particles=300-t1-r1"
        base, changed = planted("hydro_accuracy", cid, change)
        rc, r, p = compare_json(base, changed)
        self.assertEqual(rc, 1, p.stdout)
        self.assertEqual(r["slowdowns"], 0)
        self.assertEqual([a["cell"] for a in r["accuracy"]], [cid])
        self.assertEqual(r["accuracy"][0]["differences"], 2)
        self.assertEqual({d["path"] for d in r["accuracy"][0]["first"]},
                         {"summary.density_error_avg", "samples[3].iterations_avg"})
        text = compare(base, changed).stdout
        self.assertIn("CHANGED " + cid, text)
        self.assertIn("Accuracy", text)

    def test_tiny_and_timing_changes_pass(self):
        base = fx.folder("hydro")
        changed = copy_folder("hydro", "hydro_tiny")
        for path in result_files(changed):
            doc = load(path)
            doc["summary"]["density_error_avg"] *= 1 + 1e-12  # below the 1e-9 tolerance
            doc["summary"]["wall_s"] *= 3                     # timing fields are not accuracy
            doc["summary"]["phase_seconds"]["pressure_solve"] *= 3
            doc["series"]["step_wall_s"] = [x * 3 for x in doc["series"]["step_wall_s"]]
            doc["context"]["start_time"] = "2000-01-01T00:00:00Z"
            doc["future_key"] = 1  # unknown keys are ignored
            save(path, doc)
        rc, r, p = compare_json(base, changed)
        self.assertEqual(rc, 0, p.stdout)

    def test_status_change_is_an_accuracy_change(self):
        def change(doc):
            doc["status"], doc["reason"], doc["failed_at"] = "diverged", "planted", 0.01
        cid = "hydrostatic_2d-pcisph-particles=600-t1-r0"
        base, changed = planted("hydro_diverged", cid, change)
        rc, r, _ = compare_json(base, changed)
        self.assertEqual(rc, 1)
        self.assertEqual([a["cell"] for a in r["accuracy"]], [cid])
        self.assertEqual(r["accuracy"][0]["status"], ["ok", "diverged"])



if __name__ == "__main__":
    unittest.main(verbosity=2)

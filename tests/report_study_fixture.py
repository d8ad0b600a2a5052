"""Study fixture folders with a divergence guaranteed (for tests/test_report_solvers.py,
test_report_stability.py, test_report_ablation_variants.py). Not a test file itself.

The study folders of tests/report_fixture.py are real `sphbench matrix` runs; which of their cells
diverge depends on the solvers (a step-rejecting time-step rule may rescue some). So that the
tests of how a diverged run is shown never pass vacuously, diverged_copy(name) copies such a
folder and turns its last cell that ran to the end into a diverged one: status, reason and
failed_at set (failed_at at half its simulated time), the index entry's status too; the real
divergences, if any, stay as they are."""
import os

import report_fixture as fx

SYNTHETIC_REASON = "synthetic divergence (tests/report_study_fixture.py)"
_copies = {}


def diverged_copy(name):
    """(folder, id of the cell made diverged) of a copy of the fixture folder `name`."""
    if name in _copies:
        return _copies[name]
    path = fx.copy_folder(name, name + "_diverged")
    index_path = os.path.join(path, "matrix.json")
    index = fx.load(index_path)
    ok = [e for e in index["cells"] if e["status"] == "ok"]
    if not ok:
        raise RuntimeError(f"{path}: no cell ran to the end")
    e = ok[-1]
    rpath = os.path.join(path, e["file"])
    r = fx.load(rpath)
    r["status"] = "diverged"
    r["reason"] = SYNTHETIC_REASON
    r["failed_at"] = r["summary"]["sim_time"] / 2
    fx.save(rpath, r)
    e["status"] = "diverged"
    e["reason"] = SYNTHETIC_REASON
    fx.save(index_path, index)
    _copies[name] = (path, e["id"])
    return _copies[name]


def report_of_copy(name):
    """(process, out folder) of report.py on diverged_copy(name)."""
    path, _ = diverged_copy(name)
    out = os.path.join(fx.tmp(), "report_" + name + "_diverged")
    return fx.report(path, "--out", out), out

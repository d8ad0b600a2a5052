"""Runs the builds alternately and collects their samples of time per benchmark.

Two kinds of benchmark, both samples of times (lower is faster):
- `cell:<id>`: a matrix cell; one sample is one run of the cell (`sphbench matrix --shard I/N`,
  a process of its own), its time the solver loop's seconds per step, 1 / summary.fps
  (measurement and output excluded, the README's fps). Beside it, the set-up fraction: the part
  of the process's wall time outside the loop, 1 - summary.wall_s / process wall time.
- `micro:<name>`: a Google Benchmark micro-benchmark; one sample is one repetition's real time
  per iteration (manual time where the benchmark sets it), from `--benchmark_format=json`.

Order: round k runs every cell (then, in the micro rounds, the whole micro-benchmark binary) on
each build, BASE first in even rounds and NEW first in odd ones (A B, B A, A B, ...), so a drift
of the machine falls on both sides alike. Google Benchmark's random interleaving shuffles the
repetitions inside each micro-benchmark process.
"""
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

UNIT = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


class RunError(Exception):
    """A run that produced no usable result: main prints it as one line and exits with status 2."""


def env():
    e = dict(os.environ)
    e.setdefault("OMP_WAIT_POLICY", "passive")  # the machine is shared: no spinning threads
    return e


def order(builds, k):
    return builds if k % 2 == 0 else builds[::-1]


def run_matrix(build, matrix, out_dir, threads, shard=None):
    """Runs the matrix (or one shard I/N of it) with `build` into out_dir; the process's wall seconds."""
    cmd = [build.sphbench, "matrix", matrix, "--out-dir", out_dir, "--quiet"]
    if threads:
        cmd += ["--threads", str(threads)]
    if shard:
        cmd += ["--shard", f"{shard[0]}/{shard[1]}"]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env())
    elapsed = time.monotonic() - t0
    if p.returncode not in (0, 1):  # 1: a cell failed; its status is the result (compared like any)
        raise RunError(f"{build.label}: {' '.join(cmd[1:3])} exited {p.returncode}: "
                       + (p.stderr.strip().splitlines() or ["no message"])[-1])
    return elapsed


def matrix_cells(folder):
    """[(index, id)] of a matrix out-dir's index, in matrix order."""
    try:
        with open(os.path.join(folder, "matrix.json")) as f:
            index = json.load(f)
        return [(c["index"], c["id"]) for c in index["cells"]]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise RunError(f"no matrix index in {folder}: {e}")


def cell_sample(build, matrix, index, count, threads, scratch):
    """One run of cell `index` of `count`: (seconds per step or None, set-up fraction or None, status,
    the result's context or None)."""
    out = tempfile.mkdtemp(dir=scratch)
    try:
        elapsed = run_matrix(build, matrix, out, threads, shard=(index + 1, count))
        files = [p for p in glob.glob(os.path.join(out, "*.json")) if os.path.basename(p) != "matrix.json"]
        if len(files) != 1:
            return None, None, "failed", None
        with open(files[0]) as f:
            r = json.load(f)
        s = r.get("summary") or {}
        fps, wall = s.get("fps"), s.get("wall_s")
        step_s = 1 / fps if isinstance(fps, (int, float)) and fps > 0 else None
        setup = 1 - wall / elapsed if isinstance(wall, (int, float)) and elapsed > 0 else None
        return step_s, setup, r.get("status", "?"), r.get("context")
    finally:
        shutil.rmtree(out, ignore_errors=True)


def cell_name(cid):
    """A cell's benchmark name: `cell:` and its id without the empty-snapshots part every cell has."""
    return "cell:" + cid.replace("-measure.snapshots=__", "")


def sample_cells(builds, plan, samples, threads, scratch, log=sys.stderr):
    """Runs the cells of plan, [(matrix file, [(index, id)])], samples times on each build:
    {benchmark: {label: [seconds per step]}}, {benchmark: {label: [set-up fractions]}},
    {label: the context of its first result}."""
    times, setup, context = {}, {}, {}
    for k in range(samples):
        print(f"perf: cells, round {k + 1}/{samples}", file=log, flush=True)
        for matrix, cells in plan:
            for index, cid in cells:
                name = cell_name(cid)
                for b in order(builds, k):
                    t, f, _, ctx = cell_sample(b, matrix, index, len(cells), threads, scratch)
                    if ctx is not None:
                        context.setdefault(b.label, ctx)
                    if t is not None:
                        times.setdefault(name, {}).setdefault(b.label, []).append(t)
                    if f is not None:
                        setup.setdefault(name, {}).setdefault(b.label, []).append(f)
    return times, setup, context


def micro_run(build, flt, repetitions, min_time, scratch):
    """{name: [seconds per iteration]} of one micro-benchmark process."""
    out = os.path.join(scratch, f"micro-{os.getpid()}-{time.monotonic_ns()}.json")
    cmd = [build.micro, f"--benchmark_filter={flt}", f"--benchmark_repetitions={repetitions}",
           "--benchmark_enable_random_interleaving=true", f"--benchmark_min_time={min_time}",
           "--benchmark_format=json", f"--benchmark_out={out}", "--benchmark_out_format=json"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env())
    if p.returncode != 0:
        raise RunError(f"{build.label}: sphbench_micro exited {p.returncode}: "
                       + (p.stderr.strip().splitlines() or ["no message"])[-1])
    try:
        with open(out) as f:
            doc = json.load(f)
    finally:
        if os.path.exists(out):
            os.remove(out)
    res = {}
    for b in doc.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration" or b.get("error_occurred"):
            continue
        name = b.get("run_name", b["name"])
        res.setdefault(name, []).append(float(b["real_time"]) * UNIT[b.get("time_unit", "ns")])
    return res


def sample_micro(builds, flt, samples, rounds, min_time, scratch, log=sys.stderr):
    """{benchmark: {label: [seconds per iteration]}}: `rounds` processes per build, alternating,
    ceil(samples / rounds) repetitions each."""
    reps = -(-samples // rounds)
    times = {}
    for k in range(rounds):
        print(f"perf: micro-benchmarks, round {k + 1}/{rounds} ({reps} repetitions each)", file=log, flush=True)
        for b in order(builds, k):
            if not b.has_micro:
                continue
            for name, values in micro_run(b, flt, reps, min_time, scratch).items():
                times.setdefault("micro:" + name, {}).setdefault(b.label, []).extend(values)
    return times

#!/usr/bin/python3
"""Records the speed of sphbench commit by commit, one result file per commit, and draws it.

    scripts/perf_history.sh A..B | COMMIT [COMMIT ...] [--samples 9] [--out DIR] [--micro] ...

A..B is every commit after A up to B (git rev-list A..B, oldest first); or list commits. For each
commit without a result in --out (default results/history/<machine id>/, one folder per machine
so that two machines are never mixed in one line), the commit is built (its own git worktree and
Release build, scripts/sphbench_perf/builds.py; commits with the same code share one) and its
benchmarks are sampled: the matrix cells of scenarios/matrices/perf_regression*.json (the working
tree's files, for every commit), and with --micro the micro-benchmarks. The commits measured in
one call run interleaved (round k runs every cell on every build, the order reversed in odd
rounds); commits whose code equals a commit measured before (here or in an earlier call) take
its samples, marked `samples_from`, since their programs are the same. Each commit's file,
<commit>.json (schema sphbench.perf_history/1), holds its context and every sample; a file that
is there with the same settings is reused, never rerun.

Then history.png in the folder: fps (1 / time) per benchmark against commit, the median and the
quartiles, and a red marker on a commit that the U test (scripts/sphbench_perf/stats.py: p <
alpha and the median's change above the threshold) reads as slower than the commit before.

Exit status: 0, or 2 on bad input (one line).
"""
import argparse
import hashlib
import json
import os
import re
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import perf_compare  # noqa: E402
from sphbench_perf import builds, figures, sampling, stats  # noqa: E402
from sphbench_perf.builds import InputError  # noqa: E402

SCHEMA = "sphbench.perf_history/1"
REPO = perf_compare.REPO


def machine_id():
    """<cpu>-<hardware threads>t-<first 8 characters of /etc/machine-id>: one folder per machine."""
    ctx = perf_compare.machine_context()
    cpu = re.sub(r"[^A-Za-z0-9]+", "_", ctx.get("cpu", "cpu")).strip("_")[:40]
    try:
        with open("/etc/machine-id") as f:
            mid = f.read().strip()[:8]
    except OSError:
        mid = ctx["host"]
    return f"{cpu}-{ctx['hardware_threads']}t-{mid}"


def commits_of(repo, specs):
    out = []
    for spec in specs:
        if ".." in spec:
            a, b = spec.split("..", 1)
            builds.resolve(repo, a or "HEAD")
            builds.resolve(repo, b or "HEAD")
            listed = builds.git(repo, "rev-list", "--reverse", spec).split()
            if not listed:
                raise InputError(f"{spec} holds no commit")
            out += listed
        else:
            out.append(builds.resolve(repo, spec))
    seen = set()
    return [c for c in out if not (c in seen or seen.add(c))]


def settings_of(a):
    digest = hashlib.sha1()
    for m in a.matrix:
        with open(m, "rb") as f:
            digest.update(f.read())
    return {"samples": a.samples, "matrices": [os.path.relpath(m, REPO) for m in a.matrix],
            "matrix_digest": digest.hexdigest()[:12], "micro_filter": a.micro_filter if a.micro else None,
            "threads": a.threads}


def load(path):
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("schema") == SCHEMA else None


def measure(unmeasured, a, settings, log):
    """({code key: {benchmark: [times]}}, {code key: a result's context}) for the builds in unmeasured
    ({code key: Build}), interleaved."""
    side = list(unmeasured.values())
    for b in side:
        b.label = b.info["code"]
    times = {b.label: {} for b in side}
    contexts = {}
    with tempfile.TemporaryDirectory() as scratch:
        plan = []
        for m in a.matrix:
            folder = os.path.join(scratch, "cells-" + os.path.basename(m))
            sampling.run_matrix(side[0], m, folder, a.threads)
            plan.append((m, sampling.matrix_cells(folder)))
        t, _, contexts = sampling.sample_cells(side, plan, a.samples, a.threads, scratch, log)
        if a.micro:
            t.update(sampling.sample_micro(side, a.micro_filter, a.samples, min(3, a.samples), 0.1, scratch, log))
    for name, per in t.items():
        for label, values in per.items():
            times[label][name] = values
    return times, contexts


def record(folder, c, info, context, settings, samples, samples_from, mid):
    ctx = perf_compare.machine_context()
    doc = {"schema": SCHEMA, "commit": c, "short": info["short"], "subject": info["subject"], "date": info["date"],
           "code": info["code"], "machine": {"id": mid, "cpu": ctx.get("cpu"), "hardware_threads": ctx.get("hardware_threads"),
                                            "host": ctx.get("host")},
           "context": context, "settings": settings, "measured": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "loadavg": ctx.get("loadavg"), "samples_from": samples_from,
           "benchmarks": {n: {"unit": "s/step" if n.startswith("cell:") else "s", "samples": v}
                          for n, v in sorted(samples.items())}}
    path = os.path.join(folder, c + ".json")
    with open(path + ".tmp", "w") as f:
        json.dump(doc, f, indent=1)
    os.replace(path + ".tmp", path)
    return doc


def draw(folder, commits, docs, alpha, threshold, path):
    """history.png from the docs of `commits` (in order); returns {benchmark: [steps]}."""
    points, steps, prev = {}, {}, {}
    labels = []
    for k, c in enumerate(commits):
        doc = docs[c]
        labels.append(doc["short"])
        for name, b in doc["benchmarks"].items():
            fps = [1 / v for v in b["samples"]]
            med, q25, q75 = stats.spread(fps)
            points.setdefault(name, []).append((k, med, q25, q75))
            if name in prev and stats.compare_samples(prev[name], b["samples"], alpha, threshold)["verdict"] == "slower":
                steps.setdefault(name, []).append(k)
            prev[name] = b["samples"]
    figures.history_figure({"id": os.path.basename(os.path.normpath(folder)), "commits": labels}, points, steps, path)
    return steps


def main(argv=None):
    ap = argparse.ArgumentParser(prog="perf_history.sh", description="A speed result per commit, and the figure.")
    ap.add_argument("commits", nargs="+", metavar="A..B|COMMIT")
    ap.add_argument("--samples", type=int, default=stats.MIN_SAMPLES, help="samples per commit and benchmark (default 9)")
    ap.add_argument("--matrix", action="append", help="matrix file (repeatable; default scenarios/matrices/perf_regression*.json)")
    ap.add_argument("--micro", action="store_true", help="the micro-benchmarks too (--micro-filter)")
    ap.add_argument("--micro-filter", default=perf_compare.DEFAULT_MICRO)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", help="folder of this machine's results (default results/history/<machine id>)")
    ap.add_argument("--machine", help="machine id (default <cpu>-<threads>t-<machine-id>)")
    ap.add_argument("--work-dir", default=os.path.join(REPO, "build", "perf"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--alpha", type=float, default=stats.ALPHA)
    ap.add_argument("--threshold", type=float, default=stats.THRESHOLD)
    ap.add_argument("--draw-only", action="store_true", help="draw the figure from the files there, run nothing")
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    log = sys.stderr
    try:
        if a.samples < 2:
            raise InputError(f"--samples must be at least 2, got {a.samples}")
        if not (0 < a.alpha < 1) or not (0 <= a.threshold < 1) or (a.threads is not None and a.threads < 1):
            raise InputError("--alpha must be in (0, 1), --threshold in [0, 1), --threads at least 1")
        if a.samples < stats.MIN_SAMPLES:
            print(f"perf_history: warning: {a.samples} samples a commit, fewer than {stats.MIN_SAMPLES}", file=log)
        a.matrix = a.matrix or perf_compare.DEFAULT_MATRICES
        for m in a.matrix:
            if not os.path.isfile(m):
                raise InputError(f"no matrix file {m}")
        a.matrix = [os.path.abspath(m) for m in a.matrix]
        mid = a.machine or machine_id()
        folder = a.out or os.path.join(REPO, "results", "history", mid)
        commits = commits_of(REPO, a.commits)
        settings = settings_of(a)
        os.makedirs(folder, exist_ok=True)
        docs = {}
        for c in commits:
            doc = load(os.path.join(folder, c + ".json"))
            if doc and doc.get("settings") == settings:
                docs[c] = doc
        by_code = {d["code"]: d for d in (load(os.path.join(folder, f)) for f in sorted(os.listdir(folder)) if f.endswith(".json"))
                   if d and d.get("settings") == settings and d.get("samples_from") is None}
        missing = [c for c in commits if c not in docs]
        if missing and a.draw_only:
            raise InputError(f"--draw-only: {len(missing)} commit(s) have no result in {folder}")
        print(f"perf_history: {len(commits)} commits, {len(commits) - len(missing)} with a result in {folder}", file=log)
        unmeasured, infos = {}, {}
        for c in missing:
            info = builds.describe(REPO, c)
            info["code"] = builds.code_key(REPO, c)
            infos[c] = info
            if info["code"] not in by_code and info["code"] not in unmeasured:
                unmeasured[info["code"]] = builds.prepare(REPO, c, a.work_dir, log)
        for b in unmeasured.values():
            builds.build(b, a.jobs, log)
        measured, contexts = measure(unmeasured, a, settings, log) if unmeasured else ({}, {})
        for c in missing:
            info = infos[c]
            if info["code"] in by_code:
                src = by_code[info["code"]]
                docs[c] = record(folder, c, info, src.get("context"), settings,
                                 {n: b["samples"] for n, b in src["benchmarks"].items()}, src["commit"], mid)
            else:
                docs[c] = record(folder, c, info, contexts.get(info["code"]), settings, measured[info["code"]], None, mid)
                by_code[info["code"]] = docs[c]
        png = os.path.join(folder, "history.png")
        steps = draw(folder, commits, docs, a.alpha, a.threshold, png)
    except (InputError, sampling.RunError) as e:
        print(f"perf_history: {e}", file=sys.stderr)
        return 2
    for c in commits:
        d = docs[c]
        print(f"{d['short']}  {'(samples of ' + d['samples_from'][:7] + ')' if d.get('samples_from') else '':22s} {d['subject'][:70]}")
    for name, ks in sorted(steps.items()):
        print(f"slower: {name} at " + ", ".join(docs[commits[k]]["short"] for k in ks))
    print(f"written: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A revision to a Release build of `sphbench` and `sphbench_micro`, each in its own git worktree.

Builds are keyed by the revision's code (the tree of the build inputs: CMakeLists.txt, cmake/,
common/, solvers/, benchmarks/), so commits that differ only in data, results or docs share one
worktree and one build folder. Every build gets the same flags: Release, the project's defaults
(-march=native, float), no GoogleTest suite. `WORKTREE` stands for the working tree as it is,
uncommitted changes included; it is built from the checkout itself, in its own folder.
"""
import hashlib
import os
import subprocess
import sys

CODE_PATHS = ("CMakeLists.txt", "cmake", "common", "solvers", "benchmarks")
WORKTREE = "WORKTREE"


class InputError(Exception):
    """Bad input: main prints it as one line and exits with status 2."""


def git(repo, *args, check=True):
    p = subprocess.run(["git", "-C", repo] + list(args), capture_output=True, text=True)
    if check and p.returncode != 0:
        raise InputError(f"git {' '.join(args)}: {p.stderr.strip().splitlines()[-1] if p.stderr.strip() else 'failed'}")
    return p.stdout.strip()


def resolve(repo, rev):
    """The full commit of `rev`; InputError when it names none."""
    p = subprocess.run(["git", "-C", repo, "rev-parse", "--verify", "--quiet", rev + "^{commit}"],
                       capture_output=True, text=True)
    if p.returncode != 0 or not p.stdout.strip():
        raise InputError(f"'{rev}' is not a commit of {repo}")
    return p.stdout.strip()


def code_key(repo, commit):
    """A digest of the commit's build inputs (the object ids of CODE_PATHS)."""
    h = hashlib.sha1()
    for path in CODE_PATHS:
        h.update(f"{path}:{git(repo, 'rev-parse', '--verify', '--quiet', commit + ':' + path, check=False)}\n".encode())
    return h.hexdigest()[:12]


def describe(repo, commit):
    """{commit, short, subject, date} of a commit."""
    out = git(repo, "show", "-s", "--format=%H%n%h%n%cI%n%s", commit).split("\n", 3)
    return {"commit": out[0], "short": out[1], "date": out[2], "subject": out[3] if len(out) > 3 else ""}


class Build:
    """A revision's programs: `sphbench` and (when the revision has it) `sphbench_micro`."""

    def __init__(self, label, source, folder, info):
        self.label, self.source, self.folder, self.info = label, source, folder, info
        self.sphbench = os.path.join(folder, "benchmarks", "sphbench")
        self.micro = os.path.join(folder, "benchmarks", "micro", "sphbench_micro")

    @property
    def has_micro(self):
        return os.access(self.micro, os.X_OK)


def prepare(repo, rev, work_dir, log=sys.stderr):
    """A Build of `rev` (a revision, or WORKTREE); the source is checked out and nothing is built."""
    if rev == WORKTREE:
        head = git(repo, "rev-parse", "HEAD")
        info = describe(repo, head)
        info["dirty"] = bool(git(repo, "status", "--porcelain", "--untracked-files=no"))
        info["rev"] = rev
        return Build(rev, repo, os.path.join(work_dir, "worktree", "build"), info)
    commit = resolve(repo, rev)
    info = describe(repo, commit)
    info.update({"dirty": False, "rev": rev})
    key = code_key(repo, commit)
    info["code"] = key
    src = os.path.join(work_dir, key, "src")
    if not os.path.isfile(os.path.join(src, "CMakeLists.txt")):
        git(repo, "worktree", "prune")
        print(f"perf: worktree of {info['short']} (code {key}) in {src}", file=log)
        git(repo, "worktree", "add", "--detach", "--force", src, commit)
    return Build(rev, src, os.path.join(work_dir, key, "build"), info)


def build(b, jobs=2, log=sys.stderr):
    """Configures and builds `b` (incremental when its folder exists); InputError naming the log
    when it fails."""
    os.makedirs(b.folder, exist_ok=True)
    log_path = os.path.join(b.folder, "perf_build.log")
    print(f"perf: building {b.label} ({b.info['short']}{' + changes' if b.info.get('dirty') else ''}) in {b.folder}",
          file=log, flush=True)
    with open(log_path, "w") as out:
        steps = [["cmake", "-S", b.source, "-B", b.folder, "-DCMAKE_BUILD_TYPE=Release", "-DSPHBENCH_BUILD_TESTS=OFF"],
                 ["cmake", "--build", b.folder, "-j", str(jobs), "--target", "sphbench"]]
        for cmd in steps:
            if subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT).returncode != 0:
                raise InputError(f"the build of {b.label} ({b.info['short']}) failed: see {log_path}")
        # A revision without the micro-benchmarks (or with a broken target) is compared on its cells.
        subprocess.run(["cmake", "--build", b.folder, "-j", str(jobs), "--target", "sphbench_micro"],
                       stdout=out, stderr=subprocess.STDOUT)
    if not os.access(b.sphbench, os.X_OK):
        raise InputError(f"the build of {b.label} has no program at {b.sphbench}")
    return b


def prebuilt(label, folder):
    """A Build of an already built folder (tests, or builds made by hand)."""
    b = Build(label, None, folder, {"commit": None, "short": label, "date": None, "subject": f"(prebuilt {folder})",
                                    "dirty": None, "rev": label})
    if not os.access(b.sphbench, os.X_OK):
        raise InputError(f"{folder} has no program benchmarks/sphbench")
    return b

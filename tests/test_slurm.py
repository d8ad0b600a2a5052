"""Tests of running a matrix on a real Slurm cluster (scripts/slurm_submit.sh, `sphbench matrix
--shard slurm`, `--finalise`): the test starts a throw-away single-node cluster (slurmctld and
slurmd of Debian's Slurm 22.05, auth/none, on free loopback ports, every file under one temporary
folder) and stops it whatever happens. It checks that

  - a matrix submitted as an array of 3 tasks ends with every cell present, the index complete,
    each task having run exactly its shard, the report made by the final job, and every result
    equal (non-timing content) to the same matrix run locally;
  - a task cancelled mid-cell (scancel) loses only that cell: the final job resubmits only its
    task (--resubmit-missing), the matrix completes with no cell lost or run twice (the results
    written before the cancel are untouched), equal to the local run again;
  - a job whose Slurm memory is below a run's estimate refuses it (exit 2, one line naming the
    estimate and the limit) before allocating.

Skipped, saying why, where the Slurm packages are not installed (scripts/setup.sh installs
slurmctld slurmd slurm-client munge) or not run as root (slurmd starts jobs as their user).
SPHBENCH_SLURM_MATRIX and SPHBENCH_SLURM_TASKS replace the first test's matrix (default
scenarios/matrices/smoke.json) and task count (3), e.g. for ablation_quick.json in 4 tasks by hand;
SPHBENCH_SLURM_DEADLINE (s, default 240) the deadline; SPHBENCH_SLURM_KEEP=DIR keeps the folders.
CTest runs this as /usr/bin/python3 tests/test_slurm.py with SPHBENCH and SPHBENCH_SOURCE_DIR set."""
import ctypes
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_cli import first_difference, strip_timing  # noqa: E402
from test_matrix import results  # noqa: E402  ({cell id: result} of a folder)

SPHBENCH = os.path.abspath(os.environ.get("SPHBENCH", "build/release/benchmarks/sphbench"))
SRC = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SUBMIT = os.path.join(SRC, "scripts", "slurm_submit.sh")
MATRIX = os.path.abspath(os.environ.get("SPHBENCH_SLURM_MATRIX", os.path.join(SRC, "scenarios", "matrices", "smoke.json")))
TASKS = int(os.environ.get("SPHBENCH_SLURM_TASKS", "3"))
# The whole file's deadline: a hung cluster fails the test (and is stopped) instead of hanging CI.
DEADLINE_S = float(os.environ.get("SPHBENCH_SLURM_DEADLINE", "240"))
NODE = "sphnode"
BINARIES = ("slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")


def skip_reason():
    path = os.environ.get("PATH", "") + ":/usr/sbin:/sbin"
    missing = [b for b in BINARIES if not shutil.which(b, path=path)]
    if missing:
        return (f"Slurm is not installed ({', '.join(missing)} not found); scripts/setup.sh installs "
                "slurmctld slurmd slurm-client munge")
    if os.geteuid() != 0:
        return "needs root: slurmd starts each job as its user"
    return None


def free_ports(n):
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def die_with_parent():
    """preexec_fn: the daemon gets SIGKILL when this test process dies (even by SIGKILL)."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


class Cluster:
    """A single-node Slurm cluster under one temporary folder; stop() ends every process of it."""

    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="sphbench-slurm-")
        os.chmod(self.dir, 0o755)
        self.daemons = []
        self.conf = os.path.join(self.dir, "slurm.conf")
        # The marker that finds this cluster's job processes when it stops (jobs inherit it).
        self.env = dict(os.environ, SLURM_CONF=self.conf, SPHBENCH_TEST_CLUSTER=self.dir)
        for k in list(self.env):
            if k.startswith("SLURM_") and k != "SLURM_CONF":
                del self.env[k]

    def start(self):
        ctld_port, d_port = free_ports(2)
        cpus = len(os.sched_getaffinity(0))  # the node may not promise more than the machine has
        with open("/proc/meminfo") as f:
            total_mb = next(int(line.split()[1]) for line in f if line.startswith("MemTotal:")) // 1024
        host = socket.gethostname().split(".")[0]
        for sub in ("state", "spool"):
            os.makedirs(os.path.join(self.dir, sub))
        d = self.dir
        conf = f"""ClusterName=sphbenchtest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
AuthType=auth/none
CredType=cred/none
SlurmUser=root
SlurmdUser=root
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
KillWait=5
MinJobAge=600
NodeName={NODE} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={int(total_mb * 0.8)} State=UNKNOWN
PartitionName=test Nodes={NODE} Default=YES MaxTime=INFINITE State=UP
"""
        with open(self.conf, "w") as f:
            f.write(conf)
        for cmd in (["slurmctld", "-D", "-f", self.conf], ["slurmd", "-D", "-f", self.conf, "-N", NODE]):
            log = open(os.path.join(self.dir, cmd[0] + ".out"), "w")
            self.daemons.append(subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                                 start_new_session=True, preexec_fn=die_with_parent))
            log.close()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            p = self.run(["sinfo", "-h", "-n", NODE, "-o", "%T"], check=False)
            if p.returncode == 0 and p.stdout.strip() == "idle":
                return
            for dmn in self.daemons:
                if dmn.poll() is not None:
                    raise RuntimeError(f"{dmn.args[0]} exited with {dmn.returncode}: {self.log_tail()}")
            time.sleep(0.2)
        raise RuntimeError(f"the node did not become idle in 30 s: {self.log_tail()}")

    def log_tail(self):
        out = []
        for name in ("slurmctld.out", "slurmd.out", "slurmctld.log", "slurmd.log"):
            p = os.path.join(self.dir, name)
            if os.path.exists(p):
                with open(p, errors="replace") as f:
                    out.append(f"{name}: " + " | ".join(f.read().splitlines()[-5:]))
        return "\n".join(out)

    def run(self, cmd, check=True, timeout=60, env=None):
        p = subprocess.run(cmd, env=env or self.env, capture_output=True, text=True, timeout=timeout)
        if check and p.returncode != 0:
            raise AssertionError(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
        return p

    def jobs(self):
        """{job id: state} of every job the controller still lists (array tasks as A_I)."""
        p = self.run(["squeue", "-h", "-o", "%i %T"])
        return dict(line.split() for line in p.stdout.splitlines() if line.strip())

    def wait_idle(self, timeout):
        """Polls squeue (sbatch --wait polls at 2, 10, 42 s) until no job is left."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            jobs = self.jobs()
            if not jobs:
                return
            stuck = [j for j, st in jobs.items() if st == "PENDING" and "DependencyNeverSatisfied" in
                     self.run(["squeue", "-h", "-j", j.split("_")[0], "-o", "%r"], check=False).stdout]
            if stuck:
                raise AssertionError(f"jobs {stuck} can never start (DependencyNeverSatisfied)")
            time.sleep(0.2)
        raise AssertionError(f"jobs still queued after {timeout} s: {self.jobs()}")

    def stop(self):
        try:
            if self.daemons and self.daemons[0].poll() is None:
                self.run(["scancel", "--user", "root"], check=False, timeout=10)
        except (OSError, subprocess.SubprocessError):
            pass
        for dmn in reversed(self.daemons):
            if dmn.poll() is None:
                try:
                    os.killpg(dmn.pid, signal.SIGTERM)
                    dmn.wait(timeout=5)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    try:
                        os.killpg(dmn.pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    dmn.wait()
        # Job processes of this cluster that outlived it (slurmstepd survives slurmd by design).
        marker = f"SPHBENCH_TEST_CLUSTER={self.dir}".encode()
        spool = self.dir.encode()
        for pid in os.listdir("/proc"):
            if not pid.isdigit() or int(pid) == os.getpid():
                continue
            try:
                with open(f"/proc/{pid}/environ", "rb") as f:
                    env = f.read().split(b"\0")
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    cmd = f.read()
            except OSError:
                continue
            if marker in env or (cmd.startswith(b"slurmstepd") and any(spool in e for e in env)):
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except ProcessLookupError:
                    pass
        shutil.rmtree(self.dir, ignore_errors=True)


def raw_results(folder):
    out = {}
    for f in sorted(os.listdir(folder)):
        if f.endswith(".json") and f != "matrix.json":
            with open(os.path.join(folder, f), "rb") as fh:
                out[f[:-5]] = fh.read()
    return out


@unittest.skipIf(skip_reason(), skip_reason())
class SlurmTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.t0 = time.monotonic()
        cls.tmp = tempfile.mkdtemp(prefix="sphbench-slurm-test-")
        cls.cluster = Cluster()
        try:
            cls.cluster.start()
        except BaseException:
            cls.cluster.stop()
            shutil.rmtree(cls.tmp, ignore_errors=True)
            raise
        signal.signal(signal.SIGALRM, cls.on_deadline)
        signal.alarm(int(DEADLINE_S))

    @staticmethod
    def on_deadline(signum, frame):
        raise TimeoutError(f"tests/test_slurm.py: past its {DEADLINE_S:.0f} s deadline")

    @classmethod
    def tearDownClass(cls):
        signal.alarm(0)
        try:
            cls.cluster.stop()
        finally:
            if os.environ.get("SPHBENCH_SLURM_KEEP"):  # the results, scripts and logs, for a look by hand
                shutil.copytree(cls.tmp, os.environ["SPHBENCH_SLURM_KEEP"], dirs_exist_ok=True)
            shutil.rmtree(cls.tmp, ignore_errors=True)
        print(f"\nslurm tests: {time.monotonic() - cls.t0:.1f} s with the cluster's start and stop", file=sys.stderr)

    def local_run(self, matrix, out):
        """The same matrix run here, one thread per cell as the cluster's tasks (--cpus-per-task 1)."""
        env = dict(self.cluster.env, SLURM_CPUS_PER_TASK="1")
        del env["SLURM_CONF"]
        p = subprocess.run([SPHBENCH, "matrix", matrix, "--out-dir", out, "--quiet"], env=env, capture_output=True,
                           text=True, timeout=600)
        self.assertEqual(p.returncode, 0, p.stderr)
        return {k: strip_timing(v) for k, v in results(out).items()}

    def submit(self, matrix, tasks, out, *extra):
        p = self.cluster.run(["bash", SUBMIT, matrix, "--tasks", str(tasks), "--out-dir", out, "--sphbench", SPHBENCH]
                             + list(extra))
        m = re.search(r"^array job (\d+) \((\d+) tasks\), final job (\d+)$", p.stdout, re.M)
        self.assertTrue(m, p.stdout + p.stderr)
        self.assertIn("follow: squeue -j", p.stdout)
        for script in ("array.sh", "final.sh", "matrix.json"):  # what it submitted lies beside the results
            self.assertTrue(os.path.isfile(os.path.join(out, "slurm", script)))
        return m.group(1), int(m.group(2)), m.group(3)

    def assert_equal_to_local(self, out, expected):
        with open(os.path.join(out, "matrix.json")) as f:
            idx = json.load(f)
        self.assertTrue(idx["complete"], [c for c in idx["cells"] if c["status"] not in ("ok", "diverged")])
        got = {k: strip_timing(v) for k, v in results(out).items()}
        self.assertEqual(sorted(got), sorted(expected))  # every cell, once
        self.assertEqual(sorted(c["id"] for c in idx["cells"]), sorted(expected))
        for k in expected:
            self.assertIsNone(first_difference(got[k], expected[k]), k)
        self.assertEqual([f for f in os.listdir(out) if ".tmp." in f or f.endswith(".failed")], [])
        return idx

    def shard_lines(self, out, array):
        """{shard I: cells to run} from each task's log line 'K to run in shard I/N'."""
        found = {}
        logs = os.path.join(out, "slurm", "logs")
        for name in sorted(os.listdir(logs)):
            if name.startswith(f"array-{array}_"):
                with open(os.path.join(logs, name)) as f:
                    text = f.read()
                m = re.search(r"(\d+) to run in shard (\d+)/(\d+)", text)
                self.assertTrue(m, f"{name}: {text}")
                found[int(m.group(2))] = (int(m.group(1)), int(m.group(3)), text)
        return found

    def test_array_equals_local_run_and_final_job_reports(self):
        out = os.path.join(self.tmp, "array")
        array, tasks, final = self.submit(MATRIX, TASKS, out)
        self.assertEqual(tasks, TASKS)
        expected = self.local_run(MATRIX, os.path.join(self.tmp, "array-local"))  # while the cluster runs
        self.cluster.wait_idle(DEADLINE_S)
        idx = self.assert_equal_to_local(out, expected)
        # Each task ran exactly its shard: cells whose index % N == I - 1.
        shards = self.shard_lines(out, array)
        self.assertEqual(sorted(shards), list(range(1, TASKS + 1)))
        for i, (count, n, text) in shards.items():
            self.assertEqual(n, TASKS)
            self.assertEqual(count, sum(1 for c in idx["cells"] if c["index"] % TASKS == i - 1), text)
        # The final job wrote the index and, since the matrix has a report block, the report.
        with open(os.path.join(out, "slurm", "finalise-0.txt")) as f:
            self.assertIn("(complete)", f.read())
        if idx.get("report"):
            self.assertTrue(os.path.isfile(os.path.join(out, "report", "report.md")),
                            os.listdir(os.path.join(out, "slurm", "logs")))

    def test_cancelled_task_loses_only_its_cell_and_resubmission_completes(self):
        # 6 cells of about 2 s (2D hydrostatic tank), 2 per task: task 1 is cancelled in its second cell.
        doc = {"schema": "sphbench.matrix/1", "name": "cancel",
               "scenarios": [os.path.join(SRC, "scenarios", "hydrostatic_2d.json")],
               "axes": {"solver": ["pcisph", "wcsph"], "time.end": [0.25], "measure.snapshots": [[]], "repeats": 3}}
        matrix = os.path.join(self.tmp, "cancel.json")
        with open(matrix, "w") as f:
            json.dump(doc, f)
        out = os.path.join(self.tmp, "cancel")
        array, tasks, final = self.submit(matrix, 3, out, "--resubmit-missing")
        self.assertEqual(tasks, 3)
        # Task 1 runs cells 0 and 3; cancel it once cell 0 is written (it is then in cell 3).
        first = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = results(out) if os.path.isdir(out) else {}
            first = next((k for k, r in done.items() if r["cell"]["index"] == 0), None)
            if first:
                break
            time.sleep(0.05)
        self.assertIsNotNone(first, "cell 0 never finished")
        self.assertEqual(self.cluster.jobs().get(f"{array}_1"), "RUNNING", "task 1 finished before it could be cancelled")
        self.cluster.run(["scancel", f"{array}_1"])
        before = raw_results(out)
        expected = self.local_run(matrix, os.path.join(self.tmp, "cancel-local"))
        self.cluster.wait_idle(DEADLINE_S)
        # The cancelled task abandoned cell 3 on SIGTERM; the final job found it missing and
        # resubmitted task 1 alone, whose final job found the matrix complete.
        logs = os.path.join(out, "slurm", "logs")
        with open(os.path.join(logs, f"array-{array}_1.out")) as f:
            log = f.read()
        self.assertIn("interrupted by signal 15 during cell", log)
        with open(os.path.join(out, "slurm", "finalise-0.txt")) as f:
            self.assertIn("incomplete cells: 3\n", f.read())
        with open(os.path.join(out, "slurm", "jobs.txt")) as f:
            jobs = f.read()
        m = re.search(r"resubmitted tasks 1 \(cells 3\) as array job (\d+), final job (\d+)", jobs)
        self.assertTrue(m, jobs)
        again = self.shard_lines(out, m.group(1))
        self.assertEqual(sorted(again), [1])
        self.assertEqual(again[1][:2], (1, 3))  # one cell to run, in shard 1/3
        with open(os.path.join(out, "slurm", "finalise-1.txt")) as f:
            self.assertIn("(complete)", f.read())
        self.assert_equal_to_local(out, expected)
        # No cell ran twice: what was written before the cancel is byte for byte what is there.
        after = raw_results(out)
        for k, data in before.items():
            self.assertEqual(after[k], data, k)
        self.assertNotIn(next(c for c in results(out).values() if c["cell"]["index"] == 3)["cell"]["id"], before)

    def test_job_memory_below_the_estimate_is_refused(self):
        out = os.path.join(self.tmp, "mem", "r.json")
        log = os.path.join(self.tmp, "mem.out")
        scenario = os.path.join(SRC, "scenarios", "hydrostatic_2d.json")
        p = self.cluster.run(["sbatch", "--parsable", "--mem=1", "-o", log, "--wrap",
                              f"{SPHBENCH} run {scenario} --out {out} --quiet"])
        job = p.stdout.strip().split(";")[0]
        self.cluster.wait_idle(60)
        with open(log) as f:
            text = f.read()
        self.assertEqual(text.count("\n"), 1, text)
        self.assertIn("needs an estimated", text)
        self.assertIn("the limit is 1.0 MiB (the Slurm job's memory, SLURM_MEM_PER_NODE=1 MB)", text)
        self.assertFalse(os.path.exists(out))
        state = self.cluster.run(["scontrol", "show", "job", job], check=False).stdout
        self.assertIn("ExitCode=2:0", state)


if __name__ == "__main__":
    unittest.main(verbosity=2)

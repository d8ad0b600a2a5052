#!/usr/bin/env bash
# Runs a sphbench matrix on a Slurm cluster: one job array whose N tasks each run their shard
# (`sphbench matrix --shard slurm`) into one shared out-dir, then a job that depends on the whole
# array (afterany: it runs however the tasks ended) and finalises the folder: the index
# (`sphbench matrix --finalise`), one re-submission of the tasks whose cells are missing or failed
# (with --resubmit-missing), and scripts/report.py when the matrix has a "report" block.
#
#   scripts/slurm_submit.sh MATRIX --tasks N [--out-dir DIR] [--cpus-per-task C] [--resume]
#                           [--resubmit-missing] [--sphbench PATH] [-- sbatch options...]
#
#   --tasks N            array tasks (at most the matrix's cell count); task I runs the cells
#                        whose index % N == I - 1
#   --out-dir DIR        results (default results/matrix/<matrix file name>); the batch scripts,
#                        the copy of the matrix they run and the Slurm logs go to DIR/slurm/
#   --cpus-per-task C    CPUs per task (default 1): the OpenMP threads of cells without a
#                        threads axis (SLURM_CPUS_PER_TASK); the final job gets the same, so that
#                        it resolves the same cell ids
#   --resume             allow an out-dir that already holds a run: only cells without a whole
#                        result run (every task runs with --resume)
#   --resubmit-missing   the final job resubmits the tasks of cells still missing or failed
#                        once, with a final job of their own
#   --sphbench PATH      the program (default $SPHBENCH, else build/release/benchmarks/sphbench)
#   -- ...               passed to both sbatch calls (partition, account, --time, ...). Without
#                        --mem/--mem-per-cpu there, each task asks for the largest cell's
#                        estimated peak memory (`sphbench check`) x 1.25 + 256 MB
# Prints the job ids and how to follow them. Exit status 2 on bad input, 1 when sbatch fails.
set -euo pipefail

die() {
  echo "slurm_submit: $*" >&2
  exit 2
}

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
matrix="" tasks="" out_dir="" cpus=1 resume=0 resubmit=0
sphbench="${SPHBENCH:-$repo/build/release/benchmarks/sphbench}"
sbatch_opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    --tasks) [ $# -ge 2 ] || die "--tasks: expected a count"; tasks="$2"; shift 2 ;;
    --out-dir) [ $# -ge 2 ] || die "--out-dir: expected a folder"; out_dir="$2"; shift 2 ;;
    --cpus-per-task) [ $# -ge 2 ] || die "--cpus-per-task: expected a count"; cpus="$2"; shift 2 ;;
    --sphbench) [ $# -ge 2 ] || die "--sphbench: expected the program's path"; sphbench="$2"; shift 2 ;;
    --resume) resume=1; shift ;;
    --resubmit-missing) resubmit=1; shift ;;
    --) shift; sbatch_opts=("$@"); break ;;
    -h|--help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) [ -z "$matrix" ] || die "expected one MATRIX, got '$matrix' and '$1'"; matrix="$1"; shift ;;
  esac
done
[ -n "$matrix" ] || die "expected a matrix file: slurm_submit.sh MATRIX --tasks N [options] (see --help)"
[ -f "$matrix" ] || die "$matrix: no such file"
[[ "$tasks" =~ ^[1-9][0-9]*$ ]] || die "--tasks: expected a positive integer, got '${tasks}'"
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || die "--cpus-per-task: expected a positive integer, got '${cpus}'"
[ -x "$sphbench" ] || die "--sphbench: $sphbench is not an executable (build it: cmake --build build/release --target sphbench)"
command -v sbatch >/dev/null || die "sbatch not found: this runs on a Slurm cluster's login node"
matrix="$(realpath "$matrix")"
sphbench="$(realpath "$sphbench")"
out_dir="$(realpath -m "${out_dir:-$repo/results/matrix/$(basename "$matrix" .json)}")"

# The matrix, its cells, the largest cell's memory and whether it feeds a report.
check="$(SLURM_CPUS_PER_TASK="$cpus" "$sphbench" check "$matrix")" || exit 2
cells="$(sed -n '1s/.*, \([0-9][0-9]*\) cells$/\1/p' <<<"$check")"
peak="$(sed -n 's/^memory: .*needs an estimated .* (\([0-9][0-9]*\) bytes).*/\1/p' <<<"$check")"
[ -n "$cells" ] && [ -n "$peak" ] || die "$matrix: sphbench check did not report the cells and their memory"
make_report=0
grep -q '^report: ' <<<"$check" && make_report=1
if [ "$tasks" -gt "$cells" ]; then
  echo "slurm_submit: --tasks $tasks > $cells cells: submitting $cells tasks" >&2
  tasks="$cells"
fi

user_mem=0
for o in "${sbatch_opts[@]}"; do
  case "$o" in --mem|--mem=*|--mem-per-cpu|--mem-per-cpu=*|--mem-per-gpu|--mem-per-gpu=*) user_mem=1 ;; esac
done
mem_mb=$(( (peak * 5 / 4 + 1048575) / 1048576 + 256 ))

if [ -e "$out_dir/matrix.json" ] && [ "$resume" -eq 0 ]; then
  die "--out-dir: $out_dir already holds a matrix run (matrix.json); pass --resume to complete it or choose another folder"
fi
slurm_dir="$out_dir/slurm"
mkdir -p "$slurm_dir/logs" || die "--out-dir: cannot create $slurm_dir"
commit="$(git -C "$repo" rev-parse --short HEAD 2>/dev/null || echo unknown)"
# The tasks read a copy of the matrix taken now, its scenario paths made absolute: a task that
# starts hours later must expand the same cells as the others, whatever happens to the file.
# (The scenario files themselves are read when each task starts: leave them alone meanwhile.)
original="$matrix"
matrix="$slurm_dir/matrix.json"
"${SPHBENCH_PYTHON:-/usr/bin/python3}" - "$original" "$matrix" <<'PY' || die "$original: cannot copy the matrix to $matrix"
import json, os, sys
src, dst = sys.argv[1], sys.argv[2]
with open(src) as f:
    doc = json.load(f)
base = os.path.dirname(src)
doc["scenarios"] = [os.path.normpath(p if os.path.isabs(p) else os.path.join(base, p)) for p in doc["scenarios"]]
with open(dst + ".tmp", "w") as f:
    json.dump(doc, f, indent=1)
os.replace(dst + ".tmp", dst)
PY
name="sph-$(basename "$matrix" .json)"
q() { printf '%q' "$1"; }

# One array task: its shard, resuming (a cell with a whole result is never run twice). The
# final job's re-submission names a subset of the tasks (--array=2,5) and passes the shard
# count in SPHBENCH_SHARDS, since Slurm's own count is then the subset's.
{
  echo "#!/usr/bin/env bash"
  echo "#SBATCH --job-name=$name"
  echo "#SBATCH --cpus-per-task=$cpus"
  [ "$user_mem" -eq 1 ] || echo "#SBATCH --mem=${mem_mb}M"
  echo "#SBATCH --output=$slurm_dir/logs/array-%A_%a.out"
  echo "# Written by scripts/slurm_submit.sh on $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $commit: one task of"
  echo "# $(q "$original") ($cells cells in $tasks shards), as copied to $(q "$matrix")."
  echo "# Memory: the largest cell's estimate, $peak bytes."
  echo "set -euo pipefail"
  echo 'export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"'
  echo 'shard=slurm'
  echo '[ -z "${SPHBENCH_SHARDS:-}" ] || shard="${SLURM_ARRAY_TASK_ID}/${SPHBENCH_SHARDS}"'
  echo "exec $(q "$sphbench") matrix $(q "$matrix") --out-dir $(q "$out_dir") --resume --shard \"\$shard\""
} >"$slurm_dir/array.sh"

# The final job: index, optional re-submission (once), report.
{
  echo "#!/usr/bin/env bash"
  echo "#SBATCH --job-name=$name-final"
  echo "#SBATCH --cpus-per-task=$cpus"
  [ "$user_mem" -eq 1 ] || echo "#SBATCH --mem=1024M"
  echo "#SBATCH --output=$slurm_dir/logs/final-%j.out"
  echo "# Written by scripts/slurm_submit.sh on $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $commit: finalises"
  echo "# $(q "$out_dir") after the array's tasks ended."
  echo "set -uo pipefail"
  echo 'export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"'
  echo "sphbench=$(q "$sphbench") matrix=$(q "$matrix") out=$(q "$out_dir") slurm_dir=$(q "$slurm_dir")"
  echo "tasks=$tasks resubmit=$resubmit make_report=$make_report"
  echo "report=$(q "$repo/scripts/report.py") python=\"\${SPHBENCH_PYTHON:-/usr/bin/python3}\""
  printf 'sbatch_opts=('
  for o in "${sbatch_opts[@]}"; do printf ' %q' "$o"; done
  echo ' )'
  cat <<'EOF'
round="${SPHBENCH_ROUND:-0}"
"$sphbench" matrix "$matrix" --out-dir "$out" --finalise | tee "$slurm_dir/finalise-$round.txt"
rc=${PIPESTATUS[0]}
[ "$rc" -le 1 ] || exit "$rc"
if [ "$rc" -eq 1 ] && [ "$resubmit" -eq 1 ] && [ "$round" -eq 0 ]; then
  cells="$(sed -n 's/^incomplete cells: //p' "$slurm_dir/finalise-$round.txt")"
  shards="$(for i in $cells; do echo $((i % tasks + 1)); done | sort -un | paste -sd, -)"
  array="$(sbatch --parsable --array="$shards" --export=ALL,SPHBENCH_SHARDS="$tasks" "${sbatch_opts[@]}" "$slurm_dir/array.sh")" || exit 1
  array="${array%%;*}"
  final="$(sbatch --parsable --dependency=afterany:"$array" --export=ALL,SPHBENCH_ROUND=1 "${sbatch_opts[@]}" "$slurm_dir/final.sh")" || exit 1
  echo "resubmitted tasks $shards (cells $cells) as array job $array, final job ${final%%;*}" | tee -a "$slurm_dir/jobs.txt"
  exit 0
fi
if [ "$make_report" -eq 1 ]; then
  [ "$rc" -eq 0 ] || echo "final: the report covers the cells that finished"
  "$python" "$report" "$out" || exit 1
fi
exit "$rc"
EOF
} >"$slurm_dir/final.sh"
chmod +x "$slurm_dir/array.sh" "$slurm_dir/final.sh"

array="$(sbatch --parsable --array=1-"$tasks" "${sbatch_opts[@]}" "$slurm_dir/array.sh")" || { echo "slurm_submit: sbatch of the array failed" >&2; exit 1; }
array="${array%%;*}"
if ! final="$(sbatch --parsable --dependency=afterany:"$array" "${sbatch_opts[@]}" "$slurm_dir/final.sh")"; then
  scancel "$array" || true
  echo "slurm_submit: sbatch of the final job failed; array job $array cancelled" >&2
  exit 1
fi
final="${final%%;*}"
echo "array job $array ($tasks tasks), final job $final" | tee -a "$slurm_dir/jobs.txt"
echo "memory per task: $([ "$user_mem" -eq 1 ] && echo "as given" || echo "${mem_mb} MB (largest cell estimated at $((peak / 1048576)) MB)")"
echo "results: $out_dir (index matrix.json; report in report/ when the final job made one)"
echo "follow: squeue -j $array,$final; logs in $slurm_dir/logs/"

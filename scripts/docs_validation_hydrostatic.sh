#!/usr/bin/env bash
# Writes docs/validation_hydrostatic.md (and the figure it shows) from the committed digests of
# the tank-at-rest validation, results/validation/hydrostatic/, with scripts/report.py: the page
# is the report's validation section under a head that names the results' commit, machine and
# dates (from the results' own context). Regenerate after rerunning the matrix:
#   sphbench matrix scenarios/matrices/validation_hydrostatic.json --out-dir DIR --threads 1   (shards: README)
#   scripts/digest_results.py DIR results/validation/hydrostatic
#   scripts/docs_validation_hydrostatic.sh
# Exit status 2 when the digests are missing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
src=results/validation/hydrostatic
[ -f "$src/matrix.json" ] || { echo "docs_validation_hydrostatic: no digests in $src (see the head of this script)" >&2; exit 2; }
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
/usr/bin/python3 scripts/report.py "$src" --out "$out" > /dev/null
cp "$out/validation_hydrostatic.png" docs/validation_hydrostatic.png
ens=results/validation/hydrostatic_ensemble
/usr/bin/python3 - "$src" "$out/validation.md" docs/validation_hydrostatic.md "$ens" <<'EOF'
import glob, json, os, sys
src, body, dst, ens = sys.argv[1:]
ctx = []
for f in sorted(glob.glob(os.path.join(src, "*.json"))):
    if os.path.basename(f) == "matrix.json":
        continue
    with open(f, encoding="utf-8") as h:
        ctx.append(json.load(h)["context"])
commits = sorted({c.get("git_commit", "?") for c in ctx})
cpus = sorted({c.get("cpu", "?") for c in ctx})
starts = sorted(c.get("start_time", "") for c in ctx if c.get("start_time"))
with open(body, encoding="utf-8") as h:
    text = h.read()
text = text.replace("# Validation\n", "", 1).lstrip("\n")
head = ["# The tank at rest: every solver, both wall options, 20 and 40 rows", "",
        "Written by `scripts/docs_validation_hydrostatic.sh` from the committed digests in "
        f"`{src}/` ({len(ctx)} results of `scenarios/matrices/validation_hydrostatic.json`); do not edit by hand.", "",
        f"- **Commit:** {', '.join(c[:7] for c in commits)} (the results' `context.git_commit`)",
        f"- **Machine:** {'; '.join(cpus)}",
        f"- **Runs:** {starts[0] if starts else '?'} to {starts[-1] if starts else '?'} (the results' start times)",
        "", "![probe pressure against rho0 g (H - y)](validation_hydrostatic.png)", ""]
sys.path.insert(0, "scripts")
from sphbench_report.load import load_folders
from sphbench_report.validation import build_validation, ensemble_markdown, gradient_markdown


def section(folder, matrix, markdown):
    """The section `markdown` writes from the digests in `folder` (results of scenarios/matrices/`matrix`),
    after a sentence naming them, their commit and dates; "" when the folder is absent or gives none."""
    if not os.path.isfile(os.path.join(folder, "matrix.json")):
        return ""
    cells = load_folders([folder])[0].cells
    fctx = [c.result["context"] for c in cells if c.result]
    fcommits = sorted({c.get("git_commit", "?")[:7] for c in fctx})
    fstarts = sorted(c.get("start_time", "") for c in fctx if c.get("start_time"))
    source = (f"From `{folder}/` ({len(fctx)} results of `scenarios/matrices/{matrix}`, "
              f"commit {', '.join(fcommits)}, run {fstarts[0] if fstarts else '?'} to {fstarts[-1] if fstarts else '?'}).")
    text = markdown(build_validation(cells), source)
    return "\n" + text if text else ""


# The spread between runs, then the corrected pressure gradient.
tail = (section(ens, "validation_hydrostatic_ensemble.json", ensemble_markdown)
        + section("results/validation/ablation_pressure_gradient", "ablation_pressure_gradient.json", gradient_markdown))
with open(dst, "w", encoding="utf-8") as h:
    h.write("\n".join(head) + "\n" + text + tail)
EOF
echo "docs_validation_hydrostatic: wrote docs/validation_hydrostatic.md and docs/validation_hydrostatic.png"

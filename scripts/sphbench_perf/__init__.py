"""sphbench's speed tracking: two builds interleaved and tested (perf_compare), a result per commit (perf_history)."""
# Modules, by job:
#   stats      the Mann-Whitney U test, the Hodges-Lehmann ratio and its interval, the verdict
#   builds     a revision to a git worktree and a Release build of the program and micro-benchmarks
#   sampling   runs of the matrix cells and the micro-benchmarks, alternating between builds
#   figures    the two samples per benchmark (compare), fps against commit (history)
# The command lines and their tables: scripts/perf_compare.py, scripts/perf_history.py.

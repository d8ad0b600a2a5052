#!/usr/bin/env bash
# Builds two revisions of sphbench, runs them interleaved and compares speed (Mann-Whitney U test)
# and accuracy (every non-timing number, exactly). See scripts/perf_compare.py for the options.
#   scripts/perf_compare.sh BASE [NEW]        NEW defaults to the working tree
# Exit: 0 no slowdown, 1 a slowdown, 3 an accuracy change, 2 bad input.
exec /usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/perf_compare.py" "$@"

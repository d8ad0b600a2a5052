#!/usr/bin/env bash
# A speed result per commit (results/history/<machine id>/<commit>.json) and the figure of fps per
# benchmark against commit, with the U test's slower steps marked. See scripts/perf_history.py.
#   scripts/perf_history.sh A..B | COMMIT ... [--samples 9] [--micro] [--out DIR]
exec /usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/perf_history.py" "$@"

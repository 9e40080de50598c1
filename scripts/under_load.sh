#!/usr/bin/env bash
# Run a command while a busy loop occupies one of the machine's cores (the suite's "loaded" check).
#   scripts/under_load.sh make test        # or: make test-loaded
# The busy loop is a normal-priority process pinned to the last core; it ends with the command.
set -euo pipefail
core=$(( $(nproc) - 1 ))
taskset -c "$core" python3 -c 'while True: pass' &
busy=$!
trap 'kill "$busy" 2>/dev/null || true' EXIT
echo "under_load: busy loop pid $busy on core $core" >&2
"$@"

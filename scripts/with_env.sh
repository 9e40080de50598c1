#!/usr/bin/env bash
# Run a command inside the suite's environment: the virtual environment, the colcon install space,
# the wheels' ament prefix, and localhost-only DDS discovery. Usage: scripts/with_env.sh CMD [ARGS...]
set -eo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${VENV:-$root/.venv}"
# shellcheck disable=SC1091
source "$venv/bin/activate"
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ -f "$root/install/setup.bash" ]; then
  set +u
  # shellcheck disable=SC1091
  source "$root/install/setup.bash"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1
exec "$@"

#!/usr/bin/env bash
# Sets up the virtual environment from the pinned lists, builds the rosidl interface package
# tether_msgs into it (scripts/build_interfaces.sh), installs the ament_python packages as
# ament_python lays them out (share/ament_index marker and package.xml included), and installs the
# Foxglove decoders of the tests (tests/foxglove, `npm ci` from its package-lock.json; Node >= 20).
# Safe to run again: the pinned lists are installed and tether_msgs is rebuilt only when they or its
# sources changed; the ament_python packages are reinstalled every time.
#
#   PYTHON=python3.11 VENV=.venv bash scripts/setup.sh      (both optional, these are the defaults)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}

if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
# One set-up at a time per venv (concurrent pip installs into one prefix corrupt it).
if command -v flock >/dev/null; then
  exec 9> "$VENV/.setup.lock"
  flock 9
fi
stamp="$VENV/.requirements.sha256"
wanted=$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$wanted" ]; then
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
  echo "$wanted" > "$stamp"
fi
bash scripts/build_interfaces.sh "$VENV"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
  --force-reinstall ./tether_sim ./tether_analysis ./tether_msgs_py

# The compiled kernels (numba, cached on disk per installation) compiled once here, so that the first
# sim process does not spend its start compiling them: fixed-length and reeled runs, planar and 3-D.
"$VENV/bin/python" -c '
from tether_sim.core import Discretization, ModelOptions, ReelLaw, TetherModel, make_stepper, solve_equilibrium
for planar in (True, False):
    model = TetherModel(discretization=Discretization(8), options=ModelOptions(planar=planar))
    state = solve_equilibrium(model).state
    reeled = TetherModel(discretization=Discretization(8), options=ModelOptions(planar=planar),
                         reel=ReelLaw("rate", rate_m_s=1.0))
    for integrator in ("rk4", "dopri5", "rosw3"):
        make_stepper(integrator, model, state).advance_to(0.01)
        make_stepper(integrator, reeled, reeled.reeled_start(state)).advance_to(0.01)
' || echo "setup: the compiled kernels were not warmed up (they compile on first use)" >&2

# Foxglove's own decoders for the tests (tests/foxglove): Node.js >= 20 and npm.
node_major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
if [ "$node_major" -lt 20 ] || ! command -v npm >/dev/null; then
  echo "setup: tests/foxglove needs Node.js >= 20 and npm; node: $(node --version 2>/dev/null || echo missing)," \
    "npm: $(npm --version 2>/dev/null || echo missing)" >&2
  exit 1
fi
lock_stamp=tests/foxglove/node_modules/.package-lock.sha256
lock_wanted=$(sha256sum tests/foxglove/package-lock.json | cut -d' ' -f1)
if [ ! -f "$lock_stamp" ] || [ "$(cat "$lock_stamp")" != "$lock_wanted" ]; then
  (cd tests/foxglove && npm ci --no-audit --no-fund --loglevel=error)
  echo "$lock_wanted" > "$lock_stamp"
fi

#!/usr/bin/env bash
# The README's first command on a fresh venv, then one tiny run of every subcommand: a missing base
# dependency (one that only the [test] extra brings) fails here. Usage: scripts/plain_install_smoke.sh
# [VENV] (default .venv-plain; reused when it exists). About 3 minutes on a 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
export PYGAME_HIDE_SUPPORT_PROMPT=1
venv=${1:-.venv-plain}
if [ ! -x "$venv/bin/pcsg-bench" ]; then
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/pip" install -q torch==2.13.0 -e .  # the README's install, no extras
fi
pb="$venv/bin/pcsg-bench"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() { echo "+ pcsg-bench $*"; "$pb" "$@"; }

run --help > /dev/null
run routes list --suite smoke > /dev/null
run drive --suite smoke --route smoke/stop-right --agent route_follower
run suite generate --town-seed 3 --routes 1 --length 100-200 --out "$work/suite.json"
run collect --suite smoke --frames 20 --sensors small --out "$work/data"
run dataset info "$work/data" > /dev/null
run dataset verify "$work/data"
run collect --suite smoke --frames 20 --sensors small --seed 5 --out "$work/data2"
run dataset merge "$work/data" "$work/data2" --out "$work/merged"
run train --agent pcsg --data "$work/data" --epochs 1 --batch-size 4 --val-towns --out "$work/run"
run evaluate --routes smoke --route smoke/stop-right --agent expert --out "$work/eval"
run leaderboard "$work/eval" --maps --out "$work/report"
run render --route smoke/stop-right --max-steps 5 --sensors small --out "$work/route.mp4"
# rl train with its progress bar (SB3's needs rich and tqdm): the case that once crashed.
run rl train --algo ppo --sensors none --steps 64 --envs 1 --n-steps 64 --batch-size 32 \
  --eval-every 0 --out "$work/rl"
run reproduce --help > /dev/null
run dagger --help > /dev/null
# Minari is an extra: without it the export fails in one line, exit 2, no traceback.
set +e
"$pb" dataset export "$work/data" --format minari --out pcsg/plain-smoke-v0 2> "$work/minari.err"
status=$?
set -e
if [ "$status" -ne 2 ] || grep -q Traceback "$work/minari.err" || [ "$(wc -l < "$work/minari.err")" -ne 1 ]; then
  echo "dataset export without minari: expected a one-line error and exit 2, got $status:" >&2
  cat "$work/minari.err" >&2
  exit 1
fi
echo "plain install: every subcommand ran"

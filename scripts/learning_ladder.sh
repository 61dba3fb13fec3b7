#!/usr/bin/env bash
# The learning ladder's recipe (results/ladder/README.md, issue 27), end to end and resumable.
#
# Each step skips itself when its output is complete and resumes when it is partial, so the
# script can be killed and rerun at any point (a new machine regenerates the deterministic
# dataset and retrains). Wall times go to $WORK/ladder-times.tsv, one line per step.
#
#   WORK=/work ITERATIONS=3 bash scripts/learning_ladder.sh          # everything
#   STEPS="collect train" bash scripts/learning_ladder.sh            # only some steps
#   MEASUREMENTS=none ITERATIONS=2 bash scripts/learning_ladder.sh   # rungs 1 + no measurements, 3', 4'
#   MEASUREMENTS=none BRAKE=1 bash scripts/learning_ladder.sh       # the same with the brake head
#   MEASUREMENTS=none TRAIN_SEED=1 bash scripts/learning_ladder.sh  # the same recipe, training seed 1
#
# Steps: collect (expert data), train (rung 1), dagger (iterations 1..ITERATIONS, each warm-started
# from the last), eval (each iteration's best checkpoint on town05-long-like, 3 seeds, as soon as
# it is trained), creep (the last iteration again with `evaluate --creep`; not in the default).
set -euo pipefail
cd "$(dirname "$0")/.."
WORK=${WORK:-/work}
ITERATIONS=${ITERATIONS:-3}
WORKERS=${WORKERS:-2}
STEPS=${STEPS:-collect train dagger eval}
PB=${PB:-.venv/bin/pcsg-bench}
# What rung 1's model reads of the measurements (train --measurements): unset = the default
# (speed); "none" = the no-measurements rungs, whose runs and results are named *-nomeas*.
MEASUREMENTS=${MEASUREMENTS:-}
DATA=$WORK/data/v3
R1=$WORK/runs/r1-defects
D=$WORK/runs/d1
TAG=""          # result folders: r<k+2>${TAG}-dagger<k>
meas=()
if [[ -n $MEASUREMENTS ]]; then
  [[ $MEASUREMENTS == none ]] && TAG=-nomeas || TAG=-$MEASUREMENTS
  R1=$WORK/runs/r1$TAG; D=$WORK/runs/d1$TAG
  meas=(--measurements "$MEASUREMENTS")
fi
# BRAKE=1: rung 1 (and so every DAgger iteration) has the learned brake for road users
# (train --brake-head, docs/agents.md §Brake head); runs and results get "-brake" in their names.
if [[ ${BRAKE:-0} == 1 ]]; then
  TAG=$TAG-brake; R1=$WORK/runs/r1$TAG; D=$WORK/runs/d1$TAG
  meas+=(--brake-head)
fi
# TRAIN_SEED=S (S > 0): rung 1 trains with `train --seed S` and every DAgger iteration with it
# (dagger takes over init's training seed); the expert data stays seed 0's. Names get "-sS".
TRAIN_SEED=${TRAIN_SEED:-0}
if [[ $TRAIN_SEED != 0 ]]; then
  TAG=$TAG-s$TRAIN_SEED; R1=$WORK/runs/r1$TAG; D=$WORK/runs/d1$TAG
fi
meas+=(--seed "$TRAIN_SEED")
TIMES=$WORK/ladder-times.tsv
mkdir -p "$WORK/data" "$WORK/runs"

timed() {  # timed NAME CMD...: run CMD, append NAME and its wall time to $TIMES
  local name=$1; shift
  local t0; t0=$(date +%s)
  "$@"
  printf '%s\t%s\t%s\n' "$name" "$(( $(date +%s) - t0 ))" "$(date -Is)" >> "$TIMES"
}

has() { [[ " $STEPS " == *" $1 "* ]]; }

label() {  # label K: the leaderboard label of DAgger iteration K's evaluation
  if [[ -n $TAG ]]; then echo "pcsg$TAG-dagger$1"; else echo "pcsg-r$(($1 + 2))-dagger$1"; fi
}

if has collect; then
  resume=(); [[ -e $DATA ]] && resume=(--resume)
  timed collect "$PB" -q collect --suite training-scenarios --frames 30000 --sensors small \
    --workers "$WORKERS" --seed 0 --out "$DATA" "${resume[@]}"
fi

if has train; then
  resume=(); [[ -e $R1/train_config.json ]] && resume=(--resume)
  timed train-r1 "$PB" -q train --agent pcsg --data "$DATA" --preset small --epochs 4 \
    --batch-size 32 --lr 1e-4 --exclude-flagged --val-towns town10-like --precision auto \
    "${meas[@]}" --out "$R1" "${resume[@]}"
fi

# One iteration at a time (dagger --resume extends the run), each scored as soon as it is trained.
for k in $(seq 1 "$ITERATIONS"); do
  if has dagger; then
    resume=(); [[ -e $D ]] && resume=(--resume)
    timed "dagger-$k" "$PB" -q dagger --data "$DATA" --init "$R1/best" --out "$D" \
      --iterations "$k" --frames 10000 --beta 0.5 --epochs 2 --val-towns town10-like \
      --workers "$WORKERS" --no-progress "${resume[@]}"
  fi
  if has eval && [[ -d $D/iter-$k/run/best ]]; then
    out=results/ladder/r$((k + 2))$TAG-dagger$k
    args=(--routes town05-long-like --agent pcsg --checkpoint "$D/iter-$k/run/best" --seeds 3
      --workers "$WORKERS" --label "$(label "$k")")
    if [[ ! -e $out/results.json ]]; then
      timed "eval-dagger$k" "$PB" -q evaluate "${args[@]}" --out "$out"
    elif ! "$PB" -q evaluate "${args[@]}" --out "$out" --resume; then
      # The folder holds another checkpoint's scores (an earlier machine's run of the same
      # recipe): keep them; RERUN=1 scores this checkpoint beside them.
      if [[ ${RERUN:-0} == 1 ]]; then
        resume=(); [[ -e $out-rerun/results.json ]] && resume=(--resume)
        timed "eval-dagger$k-rerun" "$PB" -q evaluate "${args[@]}" --out "$out-rerun" "${resume[@]}"
      fi
    fi
  fi
done

# The last iteration again with the creeping rule (evaluate --creep), if asked.
if has creep && [[ -d $D/iter-$ITERATIONS/run/best ]]; then
  out=results/ladder/r$((ITERATIONS + 2))$TAG-dagger$ITERATIONS-creep
  resume=(); [[ -e $out/results.json ]] && resume=(--resume)
  timed "eval-dagger$ITERATIONS-creep" "$PB" -q evaluate --routes town05-long-like --agent pcsg \
    --checkpoint "$D/iter-$ITERATIONS/run/best" --seeds 3 --workers "$WORKERS" --creep \
    --label "$(label "$ITERATIONS")-creep" --out "$out" "${resume[@]}"
fi

#!/usr/bin/env bash
# Issue 19 study: train the main job's config with each batch step, export, and play the
# learned team against tier1-tier3 on seeds it never trained on (the same for every arm).
#   studies/batch_step/run.sh mean sequential     (from the repository root)
# Writes runs/batch_step/<arm>/ (the run), out/batch_step/<arm>.bin and <arm>.json.
set -euo pipefail
M=${MATCHES:-40}
mkdir -p out/batch_step
for arm in "$@"; do
  run=runs/batch_step/$arm
  start=$SECONDS
  .venv/bin/mirosot train --config studies/batch_step/quick_$arm.toml --out "$run" --resume --no-progress
  echo "$arm: trained in $((SECONDS - start)) s"
  .venv/bin/mirosot export "$run" --out out/batch_step/$arm.bin
  .venv/bin/mirosot eval --tables out/batch_step/$arm.bin --opponent tier1,tier2,tier3 \
    --matches "$M" --seconds 30 --seed 7000 --json > out/batch_step/$arm.json
  echo "$arm: done in $((SECONDS - start)) s"
done

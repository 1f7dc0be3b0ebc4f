#!/usr/bin/env bash
# Rebuild the model that ships in the package, reproducibly, from the synthetic speaker only
# (no licensed data): make the corpus, train semi-supervised from its seed spans.
set -euo pipefail
cd "$(dirname "$0")/.."
corpus=${1:-build/default_corpus}
.venv/bin/gesture-synth make-corpus -o "$corpus" --minutes 10 --seed 2016
.venv/bin/gesture-synth train "$corpus" -o gesture_synth/data/default_model.npz --seed 0 \
    --plot build/default_model.durations.png

#!/bin/bash
# SITL over a range of seeds: one `spibot sitl` run per seed (lock-step), wall time per run.
# Compare with `spibot campaign` rows on the same seeds (docs/results.md, issue 14):
#   benchmarks/sitl_campaign.sh pontoon 5000 5019 runs/sitl20
#   .venv/bin/spibot campaign --suite examples/suites/pontoon_camera.yaml --n 20 \
#       --seed-base 5000 --workers 2 --out runs/cam/pontoon_camera
set -euo pipefail
scenario=${1:?scenario}; first=${2:?first seed}; last=${3:?last seed}; out=${4:?out dir}
mkdir -p "$out"
for seed in $(seq "$first" "$last"); do
  start=$(date +%s.%N)
  MUJOCO_GL=egl timeout 600 .venv/bin/spibot sitl --scenario "$scenario" --seed "$seed" \
    --out "$out/s$seed" > "$out/s$seed.log" 2>&1 || echo "seed $seed: spibot sitl exited $?"
  end=$(date +%s.%N)
  echo "$seed $(echo "$end - $start" | bc)" >> "$out/wall.txt"
done
python3 - "$out" "$first" "$last" <<'PY'
import json, statistics, sys
out, first, last = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rows = [json.load(open(f"{out}/s{s}/report.json")) for s in range(first, last + 1)]
ok = [r for r in rows if r.get("success")]
print(f"{len(ok)}/{len(rows)} retrieved, attempts {[r.get('attempts') for r in rows]}, "
      f"median ground {statistics.median(r['ground_time_s'] for r in ok):.2f} s")
PY

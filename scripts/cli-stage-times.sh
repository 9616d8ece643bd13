#!/usr/bin/env bash
# Median per-stage times of the offline CLI on the bundled sample, N = 512 and
# 1024, 1 and 2 threads, 9 runs each.   scripts/cli-stage-times.sh [R3PM_BINARY]
R3PM=$(realpath "${1:-build/release/core/cli/r3pm}")
cd "$(dirname "$0")/.."
for n in 512 1024; do
  for t in 1 2; do
    for i in $(seq 9); do
      $R3PM register --cad models/cad/angle_bracket.ply --scan models/samples/angle_bracket_scan.ply --points $n --threads $t --json 2>/dev/null
    done | /usr/bin/python3 -c "
import json,sys,statistics
docs=[]; buf=''
for line in sys.stdin:
    buf+=line
    if line.startswith('}'):
        docs.append(json.loads(buf)); buf=''
st=['preprocess','coarse','fine','evaluate','total']
print('N=$n threads=$t runs=%d' % len(docs), ' '.join('%s %.1f' % (s, statistics.median(d['times_ms'][s] for d in docs)) for s in st), 'ms (median)')
"
  done
done

"""Wall time of one 1M-step `paper` run per algorithm, extrapolated from the committed Walker2d-v4 runs.

Uses steps 50k-100k of each run (after warm-up, at the steady rate of one update per 4 steps) and scales to 1M.
The committed runs ran two at a time on a 2-core machine, one thread each, beside other work: an upper bound.
    python benchmarks/run_cost.py [results/walker2d-v4]
"""
import sys
from pathlib import Path

import pandas as pd

root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/walker2d-v4")
print("| algorithm | seeds | seconds per 50k steps (median) | extrapolated 1M steps (hours) |")
print("| --- | --- | --- | --- |")
for algo_dir in sorted(p for p in root.iterdir() if p.is_dir()):
    spans = []
    for progress in sorted(algo_dir.glob("seed*/progress.csv")):
        p = pd.read_csv(progress).set_index("step")["wall_time_s"]
        if 50_000 in p.index and 100_000 in p.index:
            spans.append(p[100_000] - p[50_000])
    if spans:
        per50k = float(pd.Series(spans).median())
        print(f"| {algo_dir.name} | {len(spans)} | {per50k:.0f} | {per50k * 20 / 3600:.1f} |")

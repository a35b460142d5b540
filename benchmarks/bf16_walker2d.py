"""Does bf16 autocast change learning on Walker2d-v4? The committed fp32 runs against the same runs in bf16.

Both sets are `reproduce` runs of the paper preset, seeds 0-2, differing only in `precision`:

    python -m ddpg_sac_lite reproduce --out results/walker2d-v4-bf16 --seeds 0 1 2 --every 100000 \\
        --pause-at 300000 --set precision=bf16
    python benchmarks/bf16_walker2d.py     # writes benchmarks/bf16_walker2d.csv and benchmarks/bf16_walker2d.png

Compared at the last step every run of both sets has reached: the final test return (mean of the last 5
evaluations per seed) and a bootstrap interval of the bf16 - fp32 difference of the seed means. Speed is not
compared here: the two sets ran at different times, beside different loads; benchmarks/throughput.py measures it.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ddpg_sac_lite import analysis  # noqa: E402
from ddpg_sac_lite.plotting import plot_curves  # noqa: E402

HERE = Path(__file__).parent
ROOTS = {"fp32": HERE.parent / "results" / "walker2d-v4", "bf16": HERE.parent / "results" / "walker2d-v4-bf16"}


def difference_ci(a: np.ndarray, b: np.ndarray, n_boot: int = 10_000, seed: int = 0) -> tuple[float, float, float]:
    """mean(b) - mean(a) and its 95% percentile bootstrap interval, resampling the seeds of each set."""
    rng = np.random.default_rng(seed)
    diffs = (b[rng.integers(0, len(b), (n_boot, len(b)))].mean(1) - a[rng.integers(0, len(a), (n_boot, len(a)))].mean(1))
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return float(b.mean() - a.mean()), float(lo), float(hi)


def main() -> pd.DataFrame:
    sets = {p: analysis.load_results(root) for p, root in ROOTS.items()}
    algos = [a for a in analysis.ORDER if all(a in s for s in sets.values())]
    if not algos:
        raise SystemExit(f"no algorithm has runs under both {ROOTS['fp32']} and {ROOTS['bf16']}")
    step = min(analysis.common_step({a: s[a] for a in algos}) for s in sets.values())
    rows = []
    for algo in algos:
        final = {p: np.array([analysis.window_mean(h, "test_return", step) for h in s[algo]]) for p, s in sets.items()}
        diff, lo, hi = difference_ci(final["fp32"], final["bf16"])
        row = {"algo": algo, "step": step, "seeds": f"{len(final['fp32'])} / {len(final['bf16'])}"}
        for p in sets:
            row[f"{p}_final_test"] = final[p].mean()
        row.update({"bf16_minus_fp32": diff, "diff_lo": lo, "diff_hi": hi, "interval_holds_0": lo <= 0 <= hi})
        rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(HERE / "bf16_walker2d.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.round(1).to_string(index=False))

    fig, axes = plt.subplots(1, len(algos), figsize=(5 * len(algos), 3.6), squeeze=False)
    for ax, algo in zip(axes[0], algos):
        plot_curves(ax, {f"{algo} {p}": [h[h["step"] <= step] for h in s[algo]] for p, s in sets.items()},
                    "test_return", ylabel="test return")
        ax.set_title(f"{algo}, Walker2d-v4")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "bf16_walker2d.png", dpi=100)
    print(f"wrote {HERE / 'bf16_walker2d.csv'} and {HERE / 'bf16_walker2d.png'}")
    return table


if __name__ == "__main__":
    main()

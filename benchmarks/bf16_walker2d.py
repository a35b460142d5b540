"""Does bf16 autocast change learning on Walker2d-v4? The committed fp32 runs against the same runs in bf16.

Both sets are `reproduce` runs of the paper preset, differing only in `precision`; they are compared on the seeds
both have (0-2; the bf16 set has more):

    python -m ddpg_sac_lite reproduce --out results/walker2d-v4-bf16 --seeds 0 1 2 --every 100000 \\
        --pause-at 300000 --set precision=bf16
    python benchmarks/bf16_walker2d.py     # writes benchmarks/bf16_walker2d.csv and benchmarks/bf16_walker2d.png

Compared at the last step every run of both sets has reached: the final test return (mean of the last 5
evaluations per seed) and Welch's 95% t interval of the bf16 - fp32 difference of the seed means. Speed is not
compared here: the two sets ran at different times, beside different loads; benchmarks/throughput.py measures it.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from ddpg_sac_lite import analysis  # noqa: E402
from ddpg_sac_lite.plotting import plot_curves  # noqa: E402

HERE = Path(__file__).parent


def main() -> pd.DataFrame:
    roots = analysis.sets_by(HERE.parent / "results" / "walker2d-v4*", "precision")
    if not {"fp32", "bf16"} <= set(roots):
        raise SystemExit(f"need one fp32 and one bf16 result set under results/walker2d-v4*, found {roots}")
    sets = analysis.load_matched({p: roots[p] for p in ["fp32", "bf16"]})  # the seeds both sets have
    table = analysis.compare(sets["fp32"], sets["bf16"]).rename(columns=lambda c: c.replace("base", "fp32")
                                                                .replace("other", "bf16"))
    if table.empty:
        raise SystemExit(f"no algorithm has at least 2 runs under both {roots['fp32']} and {roots['bf16']}")
    table.to_csv(HERE / "bf16_walker2d.csv")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.round(1).to_string())
    step, algos = int(table["step"].iloc[0]), list(table.index)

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

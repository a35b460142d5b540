"""Do the lower-precision paths change learning? SAC and DDPG on Pendulum-v1 in fp32, bf16 (autocast) and bf32
(fp32 with bf16 matmul inputs), 3 seeds each, quick preset.

    python benchmarks/precision_learning.py   # writes benchmarks/precision_learning.csv and .png
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from ddpg_sac_lite import make_config, train  # noqa: E402
from ddpg_sac_lite.plotting import plot_curves  # noqa: E402

HERE = Path(__file__).parent
rows, groups = [], {}
for algo in ["sac", "ddpg"]:
    for precision in ["fp32", "bf16", "bf32"]:
        for seed in range(3):
            _, history = train(make_config(algo, "Pendulum-v1", "quick", total_steps=8000, seed=seed,
                                           precision=precision))
            groups.setdefault(f"{algo} {precision}", []).append(history)
            rows.append({"algo": algo, "precision": precision, "seed": seed,
                         "final_test_return": float(history["test_return"].iloc[-1]),
                         "updates_per_s": float(history["updates_per_s"].median())})
            print(rows[-1], flush=True)
table = pd.DataFrame(rows)
table.to_csv(HERE / "precision_learning.csv", index=False)
print(table.groupby(["algo", "precision"])["final_test_return"].agg(["mean", "std"]))
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
for ax, algo in zip(axes, ["sac", "ddpg"]):
    plot_curves(ax, {k: v for k, v in groups.items() if k.startswith(algo)}, "test_return")
    ax.set_title(f"{algo} on Pendulum-v1, 3 seeds")
    ax.legend()
fig.tight_layout()
fig.savefig(HERE / "precision_learning.png", dpi=100)

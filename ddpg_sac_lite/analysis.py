"""Reading committed runs: per-algorithm summaries with t intervals over seeds, and the paper's claims as tests."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .config import ALGOS, Config
from .plotting import group_runs
from .rundir import DIVERGED, stored_config
from .stats import difference_ci, mean_ci

RESULTS = "results/walker2d-v4"
"""The result set the book reads, relative to the repository root: DDPG, twin DDPG, TD3 and SAC, 5 seeds each, 1M
steps, trained by `reproduce` with the paper preset."""


def load_results(root: str | Path) -> dict[str, list[pd.DataFrame]]:
    """{algo: [progress DataFrame per seed]} for every run directory under root (root/ALGO/seedS/)."""
    groups = group_runs(sorted(p.parent for p in Path(root).glob("*/seed*/progress.csv")))
    return {a: groups[a] for a in ALGOS if a in groups}


def run_config(run_dir: str | Path) -> Config:
    """A run's Config as its config.json stores it; the fields of earlier versions of the package are ignored."""
    return stored_config(run_dir)


def run_configs(root: str | Path) -> list[Config]:
    """The Config of every run under root (root/ALGO/seedS/) that has progress rows."""
    return [run_config(p.parent) for p in sorted(Path(root).glob("*/seed*/progress.csv"))]


def config_values(root: str | Path, field: str) -> set:
    """The values of one Config field over the runs under root that have progress rows."""
    return {getattr(c, field) for c in run_configs(root)}


def common_step(groups: dict[str, list[pd.DataFrame]]) -> int:
    """The last step that every run of every algorithm has reached: comparisons are made there."""
    return int(min(h["step"].max() for hs in groups.values() for h in hs))


FINAL_EVALS = 5
"""A run's final value of a column: the mean of its last FINAL_EVALS progress rows up to the compared step."""


def window_mean(history: pd.DataFrame, column: str, until: int, last: int = FINAL_EVALS) -> float:
    """Mean of the column over the last `last` rows up to step `until` (an average, not one noisy point)."""
    rows = history[history["step"] <= until].tail(last)
    return float(rows[column].mean())


def final_and_best(history: pd.DataFrame, until: int, last: int = FINAL_EVALS) -> tuple[float, float]:
    """A run's final test return up to step `until`, the mean of its last `last` evaluations, and its best, the
    highest mean of `last` consecutive ones: both average the same number of noisy evaluations."""
    returns = history.loc[(history["step"] <= until) & history["test_return"].notna(), "test_return"]
    return float(returns.tail(last).mean()), float(returns.rolling(last).mean().max())


def lost_from_best(history: pd.DataFrame, until: int, last: int = FINAL_EVALS) -> float:
    """The share of its best test return that a run has lost by step `until`: 1 - final / best (final_and_best).
    0 for a run that ends at its best; NaN where the best is not positive."""
    final, best = final_and_best(history, until, last)
    # the final window is one of the windows, so final <= best; max() drops the rounding that puts it a hair above
    return max(0.0, 1 - final / best) if best > 0 else float("nan")


def short_of_budget(root: str | Path) -> list[str]:
    """The runs under root (as "algo/seedS") whose last logged step falls short of their config's total_steps:
    runs that stopped, diverged or were paused (`--pause-at`) before the end of their budget."""
    short = []
    for f in sorted(Path(root).glob("*/seed*/progress.csv")):
        budget = run_config(f.parent).total_steps
        if pd.read_csv(f)["step"].max() < budget:
            short.append(f"{f.parent.parent.name}/{f.parent.name}")
    return short


def sweep_outcomes(root: str | Path) -> pd.DataFrame:
    """One row per trial of a sweep (root/SETTING/ALGO/seedS/): its final test return (the mean of its last 5
    evaluations), its best window (the highest mean of 5 consecutive ones), and its outcome: diverged (it stopped at
    a NaN), collapsed (its final return is below half its best window) or held."""
    rows = []
    for f in sorted(Path(root).glob("*/*/seed*/progress.csv")):
        run = f.parent
        history = pd.read_csv(f)
        final, best = final_and_best(history, history["step"].max())
        outcome = ("diverged" if (run / DIVERGED).exists() else
                   "collapsed" if best > 0 and final < best / 2 else "held")
        rows.append({"setting": run.parent.parent.name, "algo": run.parent.name, "seed": stored_config(run).seed,
                     "final_test": final, "best_window": best, "outcome": outcome})
    return pd.DataFrame(rows, columns=["setting", "algo", "seed", "final_test", "best_window", "outcome"])


def final_returns(roots: dict[str, str | Path]) -> pd.DataFrame:
    """Per result set and algorithm, index (set, algo): the final test return (mean of the last 5 evaluations) of
    each run that reached its budget, as their mean, min and max, and the number of runs that ended before it
    (diverged or stopped), whose last return is no final one. The exercises' reference results."""
    rows = []
    for name, root in roots.items():
        short = set(short_of_budget(root))
        for algo in ALGOS:
            files = sorted(Path(root, algo).glob("seed*/progress.csv"))
            finished = [pd.read_csv(f) for f in files if f"{algo}/{f.parent.name}" not in short]
            finals = np.array([window_mean(h, "test_return", h["step"].max()) for h in finished])
            if files:
                empty = not len(finals)
                rows.append({"set": name, "algo": algo, "runs": len(files), "ended_early": len(files) - len(finals),
                             **{f"final_{s}": np.nan if empty else float(getattr(finals, s)())
                                for s in ("mean", "min", "max")}})
    columns = ["set", "algo", "runs", "ended_early", "final_mean", "final_min", "final_max"]
    return pd.DataFrame(rows, columns=columns).set_index(["set", "algo"])


def final_range(row: pd.Series) -> str:
    """One row of final_returns as "mean (min to max)"; a row with runs that ended early has no final return."""
    if row["ended_early"]:
        raise ValueError(f"{int(row['ended_early'])} of {int(row['runs'])} runs ended before their budget: their "
                         "last return is no final one; finish them (train --resume) or leave them out")
    return f"{row['final_mean']:.0f} ({row['final_min']:.0f} to {row['final_max']:.0f})"


def summary(groups: dict[str, list[pd.DataFrame]], until: int | None = None) -> pd.DataFrame:
    """Per algorithm: final (mean of the last 5 evaluations up to `until`) and best test return, mean and 95% CI."""
    until = until or common_step(groups)
    test, train = finals_per_seed(groups, until), finals_per_seed(groups, until, "train_return")
    rows = []
    for algo, histories in groups.items():
        best = np.array([h.loc[h["step"] <= until, "test_return"].max() for h in histories])
        row = {"algo": algo, "seeds": len(histories), "step": until}
        for name, values in [("final_test", test[algo]), ("best_test", best), ("final_train", train[algo])]:
            mean, lo, hi = mean_ci(values[:, None])
            row.update({name: float(mean[0]), f"{name}_lo": float(lo[0]), f"{name}_hi": float(hi[0])})
        rows.append(row)
    return pd.DataFrame(rows).set_index("algo")


def compare(base: dict[str, list[pd.DataFrame]], other: dict[str, list[pd.DataFrame]],
            until: int | None = None) -> pd.DataFrame:
    """Two sets of runs that differ in one setting, per algorithm: final test returns and other - base, 95% CI.

    Compared at `until`, by default the last step every run of both sets has reached. An interval that holds 0 means
    no difference these seeds can detect; with a few seeds per set, only a large one would show. Algorithms with fewer
    than 2 runs in either set are left out: one run has no seed-to-seed spread to compare against.
    """
    algos = [a for a in ALGOS if len(base.get(a, [])) >= 2 and len(other.get(a, [])) >= 2]
    if not algos:
        return pd.DataFrame()
    until = until or min(common_step({a: s[a] for a in algos}) for s in (base, other))
    rows = []
    for algo in algos:
        final = [np.array([window_mean(h, "test_return", until) for h in s[algo]]) for s in (base, other)]
        diff, lo, hi = difference_ci(*final)
        rows.append({"algo": algo, "step": until, "seeds": f"{len(final[0])} / {len(final[1])}",
                     "base_final_test": final[0].mean(), "other_final_test": final[1].mean(),
                     "other_minus_base": diff, "diff_lo": lo, "diff_hi": hi, "interval_holds_0": lo <= 0 <= hi})
    return pd.DataFrame(rows).set_index("algo")


def entropy_bonus(history: pd.DataFrame, gamma: float) -> pd.Series:
    """What a soft critic (SAC) counts beyond rewards, per progress row: the discounted future entropy bonuses,
    sum_{t>=1} gamma^t alpha H = gamma alpha H / (1 - gamma) with the logged alpha and entropy H. 0 for DDPG."""
    if "entropy" not in history or history["entropy"].isna().all():
        return pd.Series(0.0, index=history.index)
    return gamma * history["alpha"] * history["entropy"] / (1.0 - gamma)


def overestimation(groups: dict[str, list[pd.DataFrame]], until: int | None = None,
                   *, gamma: float) -> pd.DataFrame:
    """Per algorithm, over the last 5 evaluations: the critic estimate q_pred against the Monte Carlo return.

    `q_pred_reward_only` subtracts the soft critic's entropy bonus, so that its ratio to the reward-only Monte Carlo
    return measures overestimation for SAC too; for the DDPG family it equals q_pred.
    """
    until = until or common_step(groups)
    rows = []
    for algo, histories in groups.items():
        q = np.mean([window_mean(h, "q_pred", until) for h in histories])
        mc = np.mean([window_mean(h, "mc_return", until) for h in histories])
        bonus = np.mean([window_mean(h.assign(bonus=entropy_bonus(h, gamma)), "bonus", until) for h in histories])
        rows.append({"algo": algo, "q_pred": q, "entropy_bonus": bonus, "q_pred_reward_only": q - bonus,
                     "mc_return": mc, "ratio": (q - bonus) / mc if mc > 0 else np.nan})
    return pd.DataFrame(rows).set_index("algo")


def finals_per_seed(groups, until: int, column: str = "test_return") -> dict[str, np.ndarray]:
    """{algo: the final value of `column` per seed}, final meaning the mean of the last 5 rows up to `until`."""
    return {a: np.array([window_mean(h, column, until) for h in hs]) for a, hs in groups.items()}

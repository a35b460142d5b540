"""Reading committed runs: per-algorithm summaries with t intervals over seeds, and the paper's claims as tests."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .config import ALGOS, Config
from .plotting import aligned, group_runs
from .stats import difference_ci, mean_ci, ratio_ci

ORDER = list(ALGOS)

RESULTS = "results/walker2d-v4-bf16"
"""The result set the book and the README figure read, relative to the repository root: the paper runs (every
algorithm, several seeds) to 1M steps, trained with `--set precision=bf16` (the actors' and the critics' hidden
matmuls in bf16, a cheaper update). The fp32 runs of seeds 0-2 stop at 300k steps in results/walker2d-v4, and so do
the bf32 runs (bf16-rounded matmul inputs) of seeds 0-2 in results/walker2d-v4-bf32, and the fp32 runs with
denormals flushed in results/walker2d-v4-flush; the Performance chapter compares the sets."""

PUBLISHED = pd.DataFrame([
    # source, algorithm, value, what was measured, budget, env version; the paper's code's rows are the highest
    # "Test" line of runs/{ddpg,ddpg_dc,sac}/train.log in github.com/Zumo09/AAS_Project at commit c279151
    ("the paper's code (its one run)", "ddpg", 3467, "best test return", "15k episodes (about 4M steps)", "v4"),
    ("the paper's code (its one run)", "twin-ddpg", 4688, "best test return", "15k episodes (about 8M steps)", "v4"),
    ("the paper's code (its one run)", "sac", 4361, "best test return", "15k episodes (about 12M steps)", "v4"),
    # Table 2 is TD3's ablation: the mean of the last 10 evaluations over 10 seeds. Its clipped double-Q row is
    # "AHE + CDQ", DDPG with TD3's architecture and hyperparameters plus clipped double-Q learning.
    ("TD3 paper, Table 2", "ddpg", 1521, "mean of the last 10 evaluations", "1M steps", "v1"),
    ("TD3 paper, Table 2 (AHE + CDQ)", "twin-ddpg", 3979, "mean of the last 10 evaluations", "1M steps", "v1"),
    ("CleanRL", "ddpg", 1240, "training return (± 390)", "1M steps", "v4"),
    ("CleanRL", "sac", 3591, "training return (± 911)", "1M steps", "v4"),
    ("SB3 RL Zoo", "sac", 3863, "return (± 254)", "1M steps", "v3"),
], columns=["source", "algo", "value", "measure", "budget", "env"])
"""Published reference points, as their sources report them (not measured here)."""


def load_results(root: str | Path) -> dict[str, list[pd.DataFrame]]:
    """{algo: [progress DataFrame per seed]} for every run directory under root (root/ALGO/seedS/)."""
    groups = group_runs(sorted(p.parent for p in Path(root).glob("*/seed*/progress.csv")))
    return {a: groups[a] for a in ORDER if a in groups}


def load_matched(roots: dict[str, str | Path]) -> dict[str, dict[str, list[pd.DataFrame]]]:
    """{set name: {algo: [progress per seed]}} for result sets that differ in one setting, each limited to the
    algorithms and seeds that every set has, so that a comparison of the sets compares the same seeds."""
    def seeds(root, algo: str) -> set[str]:
        return {p.parent.name for p in Path(root, algo).glob("seed*/progress.csv")}

    algos = set.intersection(*({p.parent.parent.name for p in Path(r).glob("*/seed*/progress.csv")}
                               for r in roots.values()))
    matched = {name: {} for name in roots}
    for algo in [a for a in ORDER if a in algos]:
        common = sorted(set.intersection(*(seeds(r, algo) for r in roots.values())))
        for name, root in roots.items():
            matched[name].update(group_runs([Path(root, algo, s) for s in common]))
    return matched


def run_configs(root: str | Path) -> list:
    """The Config of every run under root that has progress rows, as Config.from_run reads its config.json."""
    from .train import read_meta
    dirs = sorted(p.parent for p in Path(root).glob("*/seed*/progress.csv"))
    return [Config.from_run(read_meta(d)["config"]) for d in dirs]


def config_values(root: str | Path, field: str) -> set:
    """The values of one Config field over the runs under root that have progress rows (e.g. their precision), as
    Config.from_run reads their config.json."""
    return {getattr(c, field) for c in run_configs(root)}


def sets_by(pattern: str | Path, field: str, **where) -> dict:
    """{value: directory} for the result directories matching a glob pattern whose runs share one value of a Config
    field, among those whose runs all have the values `where` gives to other fields; e.g.
    sets_by("results/walker2d-v4*", "precision", flush_denormals=False) finds the fp32, bf16 and bf32 runs trained
    without the flush, wherever they are. Two directories with the same value are an error."""
    pattern = Path(pattern)
    found = {}
    for root in sorted(pattern.parent.glob(pattern.name)):
        configs = run_configs(root)  # read once for every field asked about
        values = {getattr(c, field) for c in configs}
        if len(values) != 1 or any({getattr(c, k) for c in configs} != {v} for k, v in where.items()):
            continue
        value = values.pop()
        if value in found:
            raise ValueError(f"{found[value]} and {root} both hold runs with {field}={value!r}"
                             + (f" and {where}" if where else "")
                             + "; pass the value of another field, e.g. flush_denormals=False")
        found[value] = root
    return found


def provenance(root: str | Path) -> pd.DataFrame:
    """Per run under root: the commit it started at and its machine (config.json); from its segments.jsonl, the step
    of its first recorded segment (a run started before segments were recorded has none for step 0), its number of
    segments and every commit it ran at (in order; "-dirty": with uncommitted changes); and from progress.csv, its
    last logged step and the wall time it logged to there (every segment summed)."""
    import json

    from .train import read_meta
    rows = []
    for f in sorted(Path(root).glob("*/seed*/segments.jsonl")):
        segments = [json.loads(line) for line in f.read_text().splitlines() if line.strip()]
        if not segments:
            continue
        config = read_meta(f.parent)
        machine = config.get("machine") or {}
        last = pd.read_csv(f.parent / "progress.csv").iloc[-1]
        rows.append({"algo": f.parent.parent.name, "seed": f.parent.name.removeprefix("seed"),
                     "started at": _short(config.get("git_commit")),
                     "first recorded step": segments[0]["from_step"], "segments": len(segments),
                     "commits": ", ".join(dict.fromkeys(_short(s.get("git_commit")) for s in segments)),
                     "machine": f"{machine.get('cpu', '?')}, {machine.get('cpu_count', '?')} cores, "
                                f"torch {machine.get('torch', '?')}",
                     "last step": int(last["step"]), "wall time (h)": round(last["wall_time_s"] / 3600, 2)})
    return pd.DataFrame(rows)


def _short(commit: str | None) -> str:
    """A commit as seven hex digits, "-dirty" kept; a run started outside a git checkout records none."""
    if not commit:
        return "unknown"
    return commit[:7] + ("-dirty" if commit.endswith("-dirty") else "")


def common_step(groups: dict[str, list[pd.DataFrame]]) -> int:
    """The last step that every run of every algorithm has reached: comparisons are made there."""
    return int(min(h["step"].max() for hs in groups.values() for h in hs))


FINAL_EVALS = 5
"""A run's final value of a column: the mean of its last FINAL_EVALS progress rows up to the compared step."""


def window_mean(history: pd.DataFrame, column: str, until: int, last: int = FINAL_EVALS) -> float:
    """Mean of the column over the last `last` rows up to step `until` (an average, not one noisy point)."""
    rows = history[history["step"] <= until].tail(last)
    return float(rows[column].mean())


def lost_from_best(history: pd.DataFrame, until: int, last: int = FINAL_EVALS) -> float:
    """The share of its best test return that a run has lost by step `until`: 1 - final / best, where final is the
    mean of its last `last` evaluations and best the highest mean of `last` consecutive ones, so that both average
    the same number of noisy evaluations. 0 for a run that ends at its best; NaN where the best is not positive."""
    returns = history.loc[(history["step"] <= until) & history["test_return"].notna(), "test_return"]
    best = returns.rolling(last).mean().max()
    return float(1 - returns.tail(last).mean() / best) if best > 0 else float("nan")


def short_of_budget(root: str | Path) -> list[str]:
    """The runs under root (as "algo/seedS") whose last logged step falls short of their config's total_steps:
    runs that stopped, diverged or were paused (`--pause-at`) before the end of their budget."""
    from .train import read_meta
    short = []
    for f in sorted(Path(root).glob("*/seed*/progress.csv")):
        budget = Config.from_run(read_meta(f.parent)["config"]).total_steps
        if pd.read_csv(f)["step"].max() < budget:
            short.append(f"{f.parent.parent.name}/{f.parent.name}")
    return short


def final_returns(roots: dict[str, str | Path]) -> pd.DataFrame:
    """Per result set and algorithm, index (set, algo): the final test return (mean of the last 5 evaluations) of
    each run that reached its budget, as their mean, min and max, and the number of runs that ended before it
    (diverged or stopped), whose last return is no final one. The exercises' reference results."""
    rows = []
    for name, root in roots.items():
        short = set(short_of_budget(root))
        for algo in ORDER:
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
    """One row of final_returns in words: the mean, the range over runs, and the runs that ended early."""
    runs, early = int(row["runs"]), int(row["ended_early"])  # a row of mixed columns holds floats
    if np.isnan(row["final_mean"]):
        return f"no final return ({'the run' if runs == 1 else f'all {runs} runs'} ended early)"
    early = f", {early} of {runs} ended early" if early else ""
    return f"{row['final_mean']:.0f} ({row['final_min']:.0f} to {row['final_max']:.0f}{early})"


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
    algos = [a for a in ORDER if len(base.get(a, [])) >= 2 and len(other.get(a, [])) >= 2]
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


def matched_pairs(base: str, roots: dict[str, str | Path]) -> dict[str, dict[str, dict[str, list[pd.DataFrame]]]]:
    """{name: load_matched((base, name))} for every result set: each set matched with the base alone, on the seeds
    both have, so that adding a third set, or one still training, changes no other pair. The base's own entry holds
    all its runs."""
    return {name: load_matched({base: roots[base], name: roots[name]}) for name in roots}


def compare_to(base: str, pairs: dict[str, dict[str, dict[str, list[pd.DataFrame]]]]) -> pd.DataFrame:
    """compare() of every other set against the base, from matched_pairs(), stacked with index (algo, set) and the
    columns named after base (e.g. fp32_final_test, final_test, minus_fp32); each pair is compared at the last step
    both of its sets have reached."""
    tables = {name: compare(m[base], m[name]) for name, m in pairs.items() if name != base}
    tables = {name: t for name, t in tables.items() if not t.empty}
    if not tables:
        return pd.DataFrame()
    table = pd.concat(tables, names=["set"]).swaplevel()
    algos = [a for a in ORDER if a in table.index.get_level_values("algo")]
    table = pd.concat([table.xs(a, level="algo", drop_level=False) for a in algos])
    return table.rename(columns={"base_final_test": f"{base}_final_test", "other_final_test": "final_test",
                                 "other_minus_base": f"minus_{base}"})


def sensitivity(base: str | Path, changed: dict[str, str | Path]) -> pd.DataFrame:
    """Result sets that each change one setting of the base set's config, per set and algorithm: the change, how
    many runs ended before their total_steps (a divergence stops a run), and compare()'s final test returns of the
    finished runs against the base's runs of the seeds both sets have, at the changed set's total_steps."""
    def show(value) -> str:
        return f"{value:g}" if isinstance(value, float) else str(value)
    base_configs = {c.algo: c.to_dict() for c in run_configs(base)}
    rows = []
    for name, root in changed.items():
        matched = load_matched({"base": base, name: root})
        configs = {c.algo: c.to_dict() for c in run_configs(root)}
        for algo, histories in matched[name].items():
            config, ref = configs[algo], base_configs[algo]
            setting = ", ".join(f"{k}={show(config[k])} (base {show(ref[k])})" for k in config
                                if k not in ("seed", "total_steps") and config[k] != ref[k])
            finished = [h for h in histories if h["step"].max() >= config["total_steps"]]
            table = compare({algo: matched["base"][algo]}, {algo: finished}, until=config["total_steps"])
            row = {"set": name, "algo": algo, "setting": setting, "runs": len(histories),
                   "ended early": len(histories) - len(finished)}
            if algo in table.index:
                row.update(table.loc[algo, ["step", "base_final_test", "other_final_test", "other_minus_base",
                                            "diff_lo", "diff_hi"]])
            rows.append(row)
    return pd.DataFrame(rows).set_index(["set", "algo"])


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


def update_time_share(history: pd.DataFrame, start: int, end: int) -> float:
    """The share of a run's wall time between two logged steps spent inside agent.update, from its progress rows:
    each row's updates since the last row, over its updates_per_s (timed around update alone), against the growth
    of wall_time_s. The rest is acting, simulating, the replay buffer, evaluation and logging."""
    rows = history[(history["step"] >= start) & (history["step"] <= end)]
    in_update = (rows["updates"].diff() / rows["updates_per_s"]).iloc[1:].sum()
    return float(in_update / (rows["wall_time_s"].iloc[-1] - rows["wall_time_s"].iloc[0]))


def logged_hours(histories: list[pd.DataFrame]) -> tuple[float, int]:
    """The median over runs of their logged wall time (wall_time_s, every segment summed by the trainer) up to the
    last step that all of them reached, in hours, and that step."""
    last = min(int(h["step"].max()) for h in histories)
    hours = np.median([h.set_index("step")["wall_time_s"][last] for h in histories]) / 3600
    return float(hours), last


def trend(histories: list[pd.DataFrame], column: str, until: int) -> float:
    """Least-squares slope of the seed-mean of `column` over the second half of training, per 100k steps."""
    steps, values = aligned([h[h["step"] <= until] for h in histories], column)
    half = steps >= steps[-1] / 2
    if half.sum() < 2:
        return float("nan")
    return float(np.polyfit(steps[half] / 1e5, values.mean(axis=0)[half], 1)[0])


def finals_per_seed(groups, until: int, column: str = "test_return") -> dict[str, np.ndarray]:
    """{algo: the final value of `column` per seed}, final meaning the mean of the last 5 rows up to `until`."""
    return {a: np.array([window_mean(h, column, until) for h in hs]) for a, hs in groups.items()}


def _sign(interval: tuple[float, float, float]) -> bool | None:
    _, lo, hi = interval
    return True if lo > 0 else False if hi < 0 else None


def _above(a: np.ndarray, b: np.ndarray) -> bool | None:
    """True if mean(a) > mean(b) with a 95% interval of the difference above 0, False if below 0, None if it holds 0
    or if either set is a single seed, whose spread is unknown."""
    return None if min(len(a), len(b)) < 2 else _sign(difference_ci(b, a))


def _above_value(a: np.ndarray, value: float) -> bool | None:
    """As _above, against a fixed value (a threshold): the one-sample t interval of mean(a) - value."""
    return None if len(a) < 2 else _sign(difference_ci(np.array([value]), a))


def all_of(checks) -> bool | None:
    """Several checks together: True if all hold, False if any fails, None (cannot tell) otherwise."""
    checks = list(checks)
    return True if all(checks) else False if False in checks else None


def claims(groups: dict[str, list[pd.DataFrame]], until: int | None = None) -> pd.DataFrame:
    """The paper's claims, each with the numbers that test it and a verdict from our data.

    A verdict is "supported" or "not supported" only where a 95% interval over seeds (Welch's t interval of a
    difference of means, the one-sample t interval of a mean of per-seed values against a threshold, Fieller's of
    a ratio: see stats) settles the question; where it does not, it is "inconclusive", with what these seeds
    cannot tell apart. The ordering claim lists the outcome of each of its comparisons: SAC against twin DDPG and twin
    DDPG against DDPG, at training and at test time.
    """
    until = until or common_step(groups)
    test, train = finals_per_seed(groups, until), finals_per_seed(groups, until, "train_return")
    have = set(groups)
    out = []

    def add(claim, numbers, holds, why_not="", why_unsure="the 95% interval of the difference holds 0"):
        """why_not: how the data contradict the claim; why_unsure: what the seeds cannot tell apart."""
        verdict = {True: "supported", False: f"not supported: {why_not}",
                   None: f"inconclusive: {why_unsure}"}[holds]
        out.append({"claim": claim, "our numbers": numbers, "verdict": verdict})

    def failing(checks: dict, say: str = "{}", outcome=False) -> str:
        return say.format(", ".join(what for what, holds in checks.items() if holds is outcome))

    by_kind = {"training": train, "test": test}
    if {"ddpg", "twin-ddpg", "sac"} <= have:
        # the paper does not say at which time SAC "performs better": both are tested, as for "DDPG is the worst"
        steps = {(kind, a, b): _above(finals[a], finals[b]) for kind, finals in by_kind.items()
                 for a, b in [("sac", "twin-ddpg"), ("twin-ddpg", "ddpg")]}
        label = {True: "separated", False: "reversed", None: "cannot tell"}

        def ordering(kind: str, finals) -> str:
            each = "; ".join(f"{a} above {b}: {label[holds]}" for (k, a, b), holds in steps.items() if k == kind)
            return f"{kind}: " + " > ".join(f"{a} {finals[a].mean():.0f}" for a in sorted(
                ORDER, key=lambda a: -finals[a].mean())) + f" ({each})"

        def pairs(outcome, word: str) -> str:
            return ", ".join(f"{a} {word} {b} at {kind} time" for (kind, a, b), holds in steps.items()
                             if holds is outcome)
        add("SAC best, then twin DDPG, then DDPG, at training and at test time",
            "; ".join(ordering(kind, finals) for kind, finals in by_kind.items()), all_of(steps.values()),
            pairs(False, "below"), "cannot separate " + pairs(None, "from"))
        worst = {f"{a} at {kind} time": _above(finals[a], finals["ddpg"])
                 for kind, finals in by_kind.items() for a in ("twin-ddpg", "sac")}
        add("vanilla DDPG is the worst of the three, at training and at test time",
            "; ".join(f"{kind}: " + ", ".join(f"{a} {finals[a].mean():.0f}" for a in ORDER)
                      for kind, finals in by_kind.items()),
            all_of(worst.values()), failing(worst, "DDPG above {}"),
            failing(worst, "cannot separate DDPG from {}", outcome=None))
    if {"ddpg", "twin-ddpg"} <= have:
        d, t = test["ddpg"], test["twin-ddpg"]
        # Fieller's interval: unbounded where DDPG's mean is not clearly above 0, NaN where it is not positive
        ratio, lo, hi = ratio_ci(d, t)
        one_seed = min(len(d), len(t)) < 2
        if one_seed:
            lo = hi = np.nan
        about_double = (1.5, 2.5)  # "almost doubling": within a quarter of a factor of 2
        holds = (None if np.isnan(ratio) or one_seed else True if about_double[0] <= lo and hi <= about_double[1]
                 else False if hi < about_double[0] or lo > about_double[1] else None)
        # the verdict reads the final return, as the other claims do; the best and the run's average read the
        # same runs otherwise (a DDPG that peaks and falls back has a far lower final return than best)
        def ratio_of(stat) -> tuple[float, float, float]:
            """twin / DDPG of one statistic of each seed's test returns up to `until`, Fieller's interval."""
            return ratio_ci(*(np.array([stat(h.loc[h["step"] <= until, "test_return"]) for h in groups[k]])
                              for k in ("ddpg", "twin-ddpg")))
        also = "; ".join(f"{name} {r:.2f} [{a:.2f}, {b:.2f}]" for name, (r, a, b) in [
            ("best test return", ratio_of(pd.Series.max)),
            ("test return averaged over the run", ratio_of(pd.Series.mean))])
        add('the double-Q trick is "almost doubling" DDPG\'s return (twin DDPG / DDPG near 2)',
            f"twin / DDPG = {ratio:.2f} [{lo:.2f}, {hi:.2f}] (final test return; {also})" if not np.isnan(ratio)
            else "DDPG's return is not positive",
            holds, f"its interval lies {'above' if lo > about_double[1] else 'below'} {about_double[0]}-{about_double[1]}",
            "the ratio is undefined, DDPG's return not being positive" if np.isnan(ratio)
            else "a single seed has no spread to judge by" if one_seed
            else f"its interval reaches both inside and outside {about_double[0]}-{about_double[1]}")
    if {"ddpg", "twin-ddpg"} <= have and all("q_pred" in h for a in ("ddpg", "twin-ddpg") for h in groups[a]):
        # one ratio of the critic estimate to the measured return per seed; the paper's claim has two parts: DDPG's
        # critic overestimates (its ratio is above 1), and twin DDPG's does so less
        pair = {a: groups[a] for a in ("ddpg", "twin-ddpg")}
        q, mc = finals_per_seed(pair, until, "q_pred"), finals_per_seed(pair, until, "mc_return")
        logged = all(np.isfinite(x).all() for x in [*q.values(), *mc.values()])
        measurable = logged and all((m > 0).all() for m in mc.values())
        bias = {a: q[a] / mc[a] for a in q}
        parts = ({"DDPG's critic overestimates": _above_value(bias["ddpg"], 1.0),
                  "twin DDPG's critics overestimate less": _above(bias["ddpg"], bias["twin-ddpg"])}
                 if measurable else {})
        add("the clipped double-Q target shrinks DDPG's overestimation (critic estimate / measured return)",
            "per-seed mean ratio: " + ", ".join(f"{a} {b.mean():.2f}" for a, b in bias.items()) if measurable
            else "no ratio", all_of(parts.values()) if measurable else None,
            failing(parts, "the 95% interval contradicts: {}"),
            failing(parts, "cannot tell whether {}", outcome=None) if measurable else
            "the ratio is undefined, " + ("a measured return not being positive" if logged
                                          else "the critic estimate or the measured return not being logged"))
    # each seed's first logged test return, and its step (the first evaluation, after eval_every steps)
    first_rows = {a: [h.loc[h["test_return"].notna()].iloc[0] for h in hs] for a, hs in groups.items()}
    first = {a: np.array([r["test_return"] for r in rows]) for a, rows in first_rows.items()}
    steps = sorted({int(r["step"]) for rows in first_rows.values() for r in rows})
    when = f"{steps[0]:,}" if len(steps) == 1 else f"{steps[0]:,}-{steps[-1]:,}"
    gains = {a: test[a] - first[a] for a in groups}  # paired by seed
    improved = {a: _above_value(g, 0.0) for a, g in gains.items()}
    add("all agents improve their performance during training",
        f"final minus first test return (at step {when}): "
        + ", ".join(f"{a} {g.mean():+.0f}" for a, g in gains.items()),
        all_of(improved.values()), failing(improved, "the final test return is below the first for {}"),
        failing(improved, "the interval of final minus first test return holds 0 for {}", outcome=None))
    gaps = {a: test[a] - train[a] for a in groups}  # paired by seed
    signs = {a: _above_value(g, 0.0) for a, g in gaps.items()}
    add("test return above training return for every algorithm",
        "mean over seeds of test - training return: "
        + ", ".join(f"{a} {g.mean():+.0f}" for a, g in gaps.items()), all_of(signs.values()),
        failing(signs, "test below training return for {}"),
        failing(signs, "the interval of test - training return holds 0 for {}", outcome=None))
    if "sac" in have and len(have) > 1:
        smaller = {a: _above(np.abs(gaps[a]), np.abs(gaps["sac"])) for a in gaps if a != "sac"}
        add("the train-test gap is smallest for SAC",
            "mean over seeds of |test - training return|: "
            + ", ".join(f"{a} {np.abs(g).mean():.0f}" for a, g in gaps.items()),
            all_of(smaller.values()), failing(smaller, "a smaller gap for {}"),
            failing(smaller, "cannot separate SAC's gap from that of {}", outcome=None))
    if "ddpg" in have:
        # one slope per seed, so that each half of the claim is judged by an interval over seeds
        la = np.array([trend([h], "actor_loss", until) for h in groups["ddpg"]])
        ra = np.array([trend([h], "test_return", until) for h in groups["ddpg"]])
        stalled_below = 0.1 * test["ddpg"].mean()  # "stalls": under 10% of the return per 100k steps
        # a slope below a value is minus the slope above minus the value
        stall = {"the actor loss does not fall": None if np.isnan(la).any() else _above_value(-la, 0.0),
                 "the return still climbs": None if np.isnan(ra).any() else _above_value(-ra, -stalled_below)}
        add("DDPG's actor loss keeps falling while its return stalls",
            f"second-half slopes per 100k steps, mean over seeds: actor loss {la.mean():+.1f}, "
            f"test return {ra.mean():+.0f} (a stall or a fall: below {stalled_below:+.0f}, a tenth of DDPG's final "
            "return)" + ("; the others' actor losses: " + ", ".join(
                f"{a} {trend(groups[a], 'actor_loss', until):+.1f}" for a in groups if a != "ddpg")
                if len(groups) > 1 else ""),
            all_of(stall.values()), failing(stall), failing(stall, "cannot tell whether {}", outcome=None))
    return pd.DataFrame(out)

"""The analysis of committed runs, on synthetic progress tables whose answers are known."""
import re

import numpy as np
import pandas as pd
import pytest

from ddpg_sac_lite import analysis, stats


def runs(level: float, seeds: int = 3, steps: int = 10, noise: float = 5.0, seed: int = 0) -> list[pd.DataFrame]:
    rng = np.random.default_rng(seed)
    return [pd.DataFrame({"step": np.arange(1, steps + 1) * 1000,
                          "test_return": level + noise * rng.standard_normal(steps),
                          "train_return": level - 10.0 + noise * rng.standard_normal(steps),
                          "actor_loss": -level - np.arange(steps)})
            for _ in range(seeds)]


def test_compare_finds_a_real_difference_and_none_where_there_is_none():
    base = {"ddpg": runs(100.0), "sac": runs(300.0)}
    other = {"ddpg": runs(100.0, seed=1), "sac": runs(400.0, seed=2)}
    table = analysis.compare(base, other)
    assert list(table.index) == ["ddpg", "sac"] and (table["step"] == 10_000).all()
    assert table.loc["ddpg", "interval_holds_0"] and abs(table.loc["ddpg", "other_minus_base"]) < 10
    assert not table.loc["sac", "interval_holds_0"] and 90 < table.loc["sac", "other_minus_base"] < 110
    assert table.loc["sac", "diff_lo"] < table.loc["sac", "other_minus_base"] < table.loc["sac", "diff_hi"]


def test_compare_stops_at_the_step_every_run_reached():
    short = runs(100.0, steps=4)
    table = analysis.compare({"ddpg": runs(100.0)}, {"ddpg": short})
    assert table.loc["ddpg", "step"] == 4000
    assert analysis.compare({"ddpg": runs(1.0)}, {"sac": runs(1.0)}).empty  # nothing in common
    assert analysis.compare({"ddpg": runs(1.0)}, {"ddpg": runs(1.0, seeds=1)}).empty  # one run: no spread


def write_set(root, groups: dict[str, list[pd.DataFrame]]):
    """Synthetic runs on disk, laid out as a result set: root/ALGO/seedS/{config.json, progress.csv}."""
    import json
    for algo, histories in groups.items():
        for seed, history in enumerate(histories):
            d = root / algo / f"seed{seed}"
            d.mkdir(parents=True)
            (d / "config.json").write_text(json.dumps({"config": {"algo": algo}}))
            history.to_csv(d / "progress.csv", index=False)
    return root


def test_difference_ci_is_welchs_interval():
    x = np.array([1.0, 2.0, 3.0])
    diff, lo, hi = stats.difference_ci(x, x + 5.0)
    # equal spreads and sizes: Welch's df is 4, the standard error sqrt(2/3)
    assert diff == 5.0 and np.isclose(hi - diff, 2.776445 * np.sqrt(2 / 3), rtol=1e-5) and np.isclose(diff - lo, hi - diff)
    diff, lo, hi = stats.difference_ci(x, x)
    assert diff == 0.0 and lo < 0.0 < hi
    # one value is a known constant: the one-sample t interval of the other set (df 2)
    assert np.isclose(stats.difference_ci(np.zeros(1), x)[2], 2.0 + 4.302653 * np.sqrt(1 / 3), rtol=1e-5)
    assert stats.difference_ci(np.ones(2), np.full(3, 2.0)) == (1.0, 1.0, 1.0)  # no spread: width 0
    assert np.isnan(stats.difference_ci(np.ones(1), np.ones(1))[1])  # two single values: no interval


def test_intervals_cover_95_percent_where_a_percentile_bootstrap_covers_less():
    """Normal seeds, 4 per set: the t, Welch and Fieller intervals hold the true value about 95% of the time."""
    rng = np.random.default_rng(0)
    trials, covered = 1000, {"mean": 0, "difference": 0, "ratio": 0, "bootstrap": 0}
    for _ in range(trials):
        a, b = rng.normal(1000, 300, 4), rng.normal(3000, 900, 4)
        _, lo, hi = stats.mean_ci(a[:, None])
        covered["mean"] += lo[0] <= 1000 <= hi[0]
        _, lo, hi = stats.difference_ci(a, b)
        covered["difference"] += lo <= 2000 <= hi
        _, lo, hi = stats.ratio_ci(a, b)
        covered["ratio"] += lo <= 3 <= hi
        boot = np.percentile(a[rng.integers(0, 4, (1000, 4))].mean(axis=1), [2.5, 97.5])
        covered["bootstrap"] += boot[0] <= 1000 <= boot[1]
    rate = {k: v / trials for k, v in covered.items()}
    # 3 standard errors of a 95% rate over 1000 trials: 0.021
    assert all(abs(rate[k] - 0.95) < 0.021 for k in ["mean", "difference", "ratio"]), rate
    assert rate["bootstrap"] < 0.85, rate


def test_ratio_ci_is_unbounded_when_the_denominator_may_be_zero():
    ratio, lo, hi = stats.ratio_ci(np.array([-40.0, 10.0, 60.0]), np.array([900.0, 1000.0, 1100.0]))
    assert np.isclose(ratio, 100.0) and (lo, hi) == (-np.inf, np.inf)
    assert np.isnan(stats.ratio_ci(np.array([-5.0, -1.0]), np.array([1.0, 2.0]))[0])
    ratio, lo, hi = stats.ratio_ci(np.array([99.0, 100.0, 101.0]), np.array([198.0, 200.0, 202.0]))
    assert ratio == 2.0 and 1.9 < lo < 2.0 < hi < 2.1


def test_overestimation_removes_the_soft_critics_entropy_bonus():
    hist = runs(100.0)
    for h in hist:
        h["q_pred"], h["mc_return"] = 150.0, 100.0
    soft = [h.assign(alpha=0.2, entropy=1.0) for h in hist]
    table = analysis.overestimation({"ddpg": hist, "sac": soft}, gamma=0.99)
    assert table.loc["ddpg", "ratio"] == 1.5 and table.loc["ddpg", "entropy_bonus"] == 0.0
    assert np.isclose(table.loc["sac", "entropy_bonus"], 0.99 * 0.2 / 0.01)  # gamma alpha H / (1 - gamma) = 19.8
    assert np.isclose(table.loc["sac", "q_pred_reward_only"], 150.0 - 19.8)


def test_lost_from_best_compares_window_means_not_single_evaluations():
    steps = np.arange(1, 21) * 1000
    peaked = pd.DataFrame({"step": steps, "test_return": np.r_[np.full(10, 1000.0), np.full(10, 250.0)]})
    assert analysis.lost_from_best(peaked, 20_000) == pytest.approx(0.75)
    assert analysis.lost_from_best(peaked, 10_000) == 0.0  # ends at its best
    # one lucky evaluation is averaged with its neighbours: the best window is (5000 + 4 x 250) / 5
    lucky = peaked.assign(test_return=np.r_[np.full(19, 250.0), 5000.0][::-1])
    assert analysis.lost_from_best(lucky, 20_000) == pytest.approx(1 - 250.0 / 1200.0)
    unlogged = peaked.assign(test_return=np.where(steps % 2000 == 0, peaked["test_return"], np.nan))
    assert analysis.lost_from_best(unlogged, 20_000) == pytest.approx(0.75)  # rows without an evaluation skipped
    assert np.isnan(analysis.lost_from_best(peaked.assign(test_return=-5.0), 20_000))


def test_short_of_budget_names_the_runs_that_did_not_reach_their_total_steps(tmp_path):
    import json
    for algo, seed, last, budget in [("ddpg", 0, 10_000, 10_000), ("ddpg", 1, 4000, 10_000), ("sac", 0, 10_000, 10_000)]:
        d = tmp_path / algo / f"seed{seed}"
        d.mkdir(parents=True)
        (d / "config.json").write_text(json.dumps({"config": {"algo": algo, "total_steps": budget}}))
        runs(1.0, seeds=1, steps=last // 1000)[0].to_csv(d / "progress.csv", index=False)
    assert analysis.short_of_budget(tmp_path) == ["ddpg/seed1"]


def test_final_returns_take_the_last_five_evaluations_of_finished_runs_and_count_the_others(tmp_path):
    import json
    # set "a": ddpg seeds 0-2, seed 2 stopped at 4000 of 10 000 steps; set "b": one sac run that stopped early
    for name, algo, seed, last, final in [("a", "ddpg", 0, 10_000, 100.0), ("a", "ddpg", 1, 10_000, 300.0),
                                          ("a", "ddpg", 2, 4000, 900.0), ("b", "sac", 0, 2000, 50.0)]:
        d = tmp_path / name / algo / f"seed{seed}"
        d.mkdir(parents=True)
        (d / "config.json").write_text(json.dumps({"config": {"algo": algo, "total_steps": 10_000}}))
        steps = np.arange(1, last // 1000 + 1) * 1000
        # -1000 before the last five evaluations, so that a window of any other length shows in the mean
        pd.DataFrame({"step": steps, "test_return": np.where(steps > last - 5000, final, -1000.0)}).to_csv(
            d / "progress.csv", index=False)
    table = analysis.final_returns({"a": tmp_path / "a", "b": tmp_path / "b"})
    assert list(table.index) == [("a", "ddpg"), ("b", "sac")]
    a = table.loc[("a", "ddpg")]
    assert (a["runs"], a["ended_early"]) == (3, 1)
    assert (a["final_mean"], a["final_min"], a["final_max"]) == (200.0, 100.0, 300.0)  # seed 2 left out
    b = table.loc[("b", "sac")]
    assert (b["runs"], b["ended_early"]) == (1, 1) and np.isnan(b["final_mean"])
    assert analysis.final_range(a.copy().set_axis(a.index).mask(a.index == "ended_early", 0)) == "200 (100 to 300)"
    for row in (a, b):
        with pytest.raises(ValueError, match="ended before their budget"):
            analysis.final_range(row)
    assert analysis.final_returns({"none": tmp_path / "missing"}).empty




def test_exercise_references_are_runs_of_the_exercises_commands():
    """The reference results read results/exercises/: each set holds seeds 0-2 of the algorithms, steps and the one
    changed setting that its exercise's text names, on Pendulum-v1 with the quick preset's networks, trained by the
    current package (format 2)."""
    from pathlib import Path

    from ddpg_sac_lite import make_config
    from ddpg_sac_lite.noise import OrnsteinUhlenbeckNoise
    from ddpg_sac_lite.rundir import read_meta
    ou_std = OrnsteinUhlenbeckNoise(1, 0.15, 0.2, 1.0, seed=0).stationary_variance() ** 0.5  # the exercise's S
    sets = {"ddpg-noise/ou": (["ddpg"], 8000, {"noise": "ou", "noise_sigma": 0.2, "noise_theta": 0.15,
                                                 "noise_dt": 1.0}),
            "ddpg-noise/gaussian": (["ddpg"], 8000, {"noise": "gaussian", "noise_sigma": ou_std}),
            **{f"twin-actor-q/{q}": (["twin-ddpg"], 8000, {"actor_q": q}) for q in ["min", "q1"]},
            **{f"sac-alpha/alpha-{a}": (["sac"], 8000, {"autotune_alpha": False, "alpha": float(a)})
               for a in ["0.01", "0.2", "1.0"]},
            "critic-lr/preset": (["ddpg", "twin-ddpg"], 10_000, {}),
            **{f"critic-lr/critic_lr-x{k}": (["ddpg", "twin-ddpg"], 10_000, {"critic_lr": lr})
               for k, lr in [(3, 3e-3), (10, 1e-2)]}}
    root = Path(__file__).resolve().parent.parent / "results" / "exercises"
    assert {str(p.parents[2].relative_to(root)) for p in root.glob("**/seed*/progress.csv")} == set(sets)
    for name, (algos, steps, changed) in sets.items():
        configs = analysis.run_configs(root / name)
        assert sorted((c.algo, c.seed) for c in configs) == [(a, s) for a in algos for s in range(3)], name
        for c in configs:
            asked = make_config(c.algo, "Pendulum-v1", "quick", total_steps=steps, seed=c.seed, **changed)
            assert c.to_dict() == asked.to_dict(), name
        assert not analysis.short_of_budget(root / name), name
        assert {read_meta(p.parent).get("format") for p in (root / name).glob("*/seed*/progress.csv")} == {2}


def test_ablation_runs_are_runs_of_the_ablation_script():
    """results/ablations/ holds what scripts/ablations.sh trains and the Pitfalls chapter reads: one changed setting
    per set, seeds 0-2, 10 000 Pendulum-v1 steps with the quick preset, by the current package (format 2)."""
    from pathlib import Path

    from ddpg_sac_lite import make_config
    from ddpg_sac_lite.rundir import read_meta
    sets = {"tau-1": ("ddpg", {"tau": 1.0}), "td3": ("td3", {}), "td3-no-smoothing": ("td3", {"target_noise": 0.0})}
    root = Path(__file__).resolve().parent.parent / "results" / "ablations"
    assert {p.parents[2].name for p in root.glob("*/*/seed*/progress.csv")} == set(sets)
    for name, (algo, changed) in sets.items():
        configs = analysis.run_configs(root / name)
        assert sorted((c.algo, c.seed) for c in configs) == [(algo, s) for s in range(3)], name
        for c in configs:
            asked = make_config(algo, "Pendulum-v1", "quick", total_steps=10_000, seed=c.seed, **changed)
            assert c.to_dict() == asked.to_dict(), name
        assert not analysis.short_of_budget(root / name), name
        assert {read_meta(p.parent).get("format") for p in (root / name).glob("*/seed*/progress.csv")} == {2}

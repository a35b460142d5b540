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


def test_compare_to_compares_each_set_with_the_base_alone(tmp_path):
    roots = {"fp32": write_set(tmp_path / "a", {"ddpg": runs(100.0), "sac": runs(300.0)}),
             "bf16": write_set(tmp_path / "b", {"ddpg": runs(100.0, seed=1), "sac": runs(400.0, seed=2)}),
             # shorter, and with one DDPG run only: no DDPG row, and no effect on the bf16 rows
             "bf32": write_set(tmp_path / "c", {"ddpg": runs(100.0, seeds=1), "sac": runs(300.0, seed=4, steps=4)})}
    table = analysis.compare_to("fp32", analysis.matched_pairs("fp32", roots))
    assert list(table.index) == [("ddpg", "bf16"), ("sac", "bf16"), ("sac", "bf32")]
    assert list(table["step"]) == [10_000, 10_000, 4000]
    alone = analysis.compare_to("fp32", analysis.matched_pairs("fp32", {k: roots[k] for k in ["fp32", "bf16"]}))
    pd.testing.assert_frame_equal(table.xs("bf16", level="set"), alone.xs("bf16", level="set"))
    bf16 = table.xs("bf16", level="set")
    assert not bf16.loc["sac", "interval_holds_0"] and 90 < bf16.loc["sac", "minus_fp32"] < 110
    assert bf16.loc["ddpg", "interval_holds_0"] and table.loc[("sac", "bf32"), "interval_holds_0"]
    assert {"fp32_final_test", "final_test", "minus_fp32"} <= set(table.columns)
    assert analysis.compare_to("fp32", analysis.matched_pairs("fp32", {"fp32": roots["fp32"]})).empty  # alone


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


def test_t_quantile_matches_the_t_table():
    for df, q in [(1, 12.7062), (2, 4.3027), (3, 3.1824), (4, 2.7764), (10, 2.2281), (1e6, 1.9600),
                  (1.3, 7.5005), (2.5, 3.5747)]:  # Welch's df is fractional
        assert abs(stats.t_quantile(0.975, df) - q) < 1e-3
    assert abs(stats.t_quantile(0.995, 3) - 5.8409) < 1e-3
    assert abs(stats.t_quantile(0.9995, 1) - 636.619) < 1e-2  # the far tail of the heaviest t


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


def test_sets_by_finds_result_sets_by_their_config(tmp_path):
    import json
    for name, precision in [("a", "fp32"), ("b", "bf16"), ("mixed", "fp32"), ("mixed2", "bf16")]:
        d = tmp_path / ("mixed" if name.startswith("mixed") else name) / "sac" / f"seed{len(name)}"
        d.mkdir(parents=True)
        (d / "config.json").write_text(json.dumps({"config": {"precision": precision}}))
        runs(1.0)[0].to_csv(d / "progress.csv", index=False)
    assert analysis.sets_by(tmp_path / "*", "precision") == {"fp32": tmp_path / "a", "bf16": tmp_path / "b"}
    # runs stored before flush_denormals existed trained without it; a set with the flush is told apart by where=
    d = tmp_path / "c" / "sac" / "seed0"
    d.mkdir(parents=True)
    (d / "config.json").write_text(json.dumps({"config": {"precision": "fp32", "flush_denormals": True}}))
    runs(1.0)[0].to_csv(d / "progress.csv", index=False)
    with pytest.raises(ValueError, match="both hold runs with precision='fp32'; pass the value of another field"):
        analysis.sets_by(tmp_path / "*", "precision")
    assert analysis.sets_by(tmp_path / "*", "precision", flush_denormals=False) == {"fp32": tmp_path / "a",
                                                                                    "bf16": tmp_path / "b"}
    assert analysis.sets_by(tmp_path / "*", "flush_denormals", precision="fp32") == {False: tmp_path / "a",
                                                                                     True: tmp_path / "c"}


def verdicts(groups) -> dict[str, str]:
    table = analysis.claims(groups)
    return dict(zip(table["claim"].str.split(" ").str[:3].str.join(" "), table["verdict"]))


def test_claims_are_supported_where_the_data_say_so_and_inconclusive_where_seeds_cannot_tell():
    # 100 rows: long enough for each seed's slope over the second half to be precise
    clear = {"ddpg": runs(1000.0, steps=100), "twin-ddpg": runs(2000.0, steps=100, seed=1),
             "sac": runs(3000.0, steps=100, seed=2)}
    v = verdicts(clear)
    assert v["SAC best, then"] == "supported"
    assert v["vanilla DDPG is"] == "supported"
    assert v["the double-Q trick"] == "supported"  # 2000 / 1000, tight intervals
    assert v["test return above"] == "supported"  # runs() puts training 10 below test
    assert v["DDPG's actor loss"] == "supported"  # runs(): the actor loss falls, the return is flat
    reversed_ = {"ddpg": runs(3000.0), "twin-ddpg": runs(2000.0, seed=1), "sac": runs(1000.0, seed=2)}
    assert verdicts(reversed_)["SAC best, then"] == (
        "not supported: sac below twin-ddpg at training time, twin-ddpg below ddpg at training time, "
        "sac below twin-ddpg at test time, twin-ddpg below ddpg at test time")
    assert verdicts(reversed_)["vanilla DDPG is"] == ("not supported: DDPG above twin-ddpg at training time, "
                                                      "sac at training time, twin-ddpg at test time, sac at test time")
    assert verdicts(reversed_)["the double-Q trick"] == "not supported: its interval lies below 1.5-2.5"  # 2/3
    rising = {"ddpg": [h.assign(test_return=h["step"] / 10.0) for h in runs(1000.0)]}
    assert verdicts(rising)["DDPG's actor loss"] == "not supported: the return still climbs"
    noisy = {"ddpg": runs(1000.0, noise=2000.0), "twin-ddpg": runs(2000.0, noise=2000.0, seed=1),
             "sac": runs(3000.0, noise=2000.0, seed=2)}
    assert verdicts(noisy)["SAC best, then"].startswith("inconclusive: cannot separate ")
    # the ordering reports each of its two comparisons, at training and at test time
    numbers = analysis.claims(clear).set_index("claim")["our numbers"].iloc[0]
    both = "(sac above twin-ddpg: separated; twin-ddpg above ddpg: separated)"
    assert re.fullmatch(rf"training: sac 29\d\d > twin-ddpg 19\d\d > ddpg 9\d\d {re.escape(both)}; "
                        rf"test: sac 29\d\d > twin-ddpg 19\d\d > ddpg 9\d\d {re.escape(both)}", numbers), numbers
    # SAC above twin DDPG at training time only: the test-time comparison alone is left open
    test_tie = {**clear, "sac": [h.assign(test_return=level)  # seeds at 1000, 2000, 3000: twin DDPG's mean
                                 for h, level in zip(runs(3000.0, steps=100, seed=2), [1000.0, 2000.0, 3000.0])]}
    assert verdicts(test_tie)["SAC best, then"] == "inconclusive: cannot separate sac from twin-ddpg at test time"
    assert verdicts(noisy)["DDPG's actor loss"].startswith("inconclusive: cannot tell whether")
    one_seed = {"ddpg": runs(1000.0, seeds=1), "twin-ddpg": runs(2000.0, seed=1)}
    assert verdicts(one_seed)["the double-Q trick"] == "inconclusive: a single seed has no spread to judge by"
    assert verdicts(one_seed)["test return above"].startswith("inconclusive:")
    negative = {"ddpg": runs(-100.0), "twin-ddpg": runs(2000.0, seed=1)}
    assert verdicts(negative)["the double-Q trick"] == \
        "inconclusive: the ratio is undefined, DDPG's return not being positive"
    tripled = {"ddpg": runs(1000.0), "twin-ddpg": runs(3000.0, seed=1)}
    assert verdicts(tripled)["the double-Q trick"] == "not supported: its interval lies above 1.5-2.5"  # 3000 / 1000
    overfit = {a: [h.assign(train_return=h["test_return"] + 50.0) for h in hs] for a, hs in clear.items()}
    assert verdicts(overfit)["test return above"] == \
        "not supported: test below training return for ddpg, twin-ddpg, sac"
    wide = {"ddpg": runs(1000.0), "sac": [h.assign(train_return=h["test_return"] - 500.0) for h in runs(1000.0)]}
    assert verdicts(wide)["the train-test gap"] == "not supported: a smaller gap for ddpg"


def test_claims_of_learning_and_of_the_smaller_overestimation():
    """Rising returns support "all agents improve"; flat ones leave it open. A DDPG critic that overestimates more
    than twin DDPG's supports the double-Q claim, and the reverse contradicts it."""
    rising = {a: [h.assign(test_return=h["test_return"] + 100.0 * np.arange(len(h))) for h in runs(level, seed=i)]
              for i, (a, level) in enumerate([("ddpg", 1000.0), ("twin-ddpg", 2000.0), ("sac", 3000.0)])}
    assert verdicts(rising)["all agents improve"] == "supported"
    falling = {**rising, "sac": [h.assign(test_return=h["test_return"].iloc[::-1].to_numpy()) for h in rising["sac"]]}
    assert verdicts(falling)["all agents improve"] == "not supported: the final test return is below the first for sac"
    late_start = {a: [h.assign(test_return=h["test_return"].where(h["step"] > 1000)) for h in hs]
                  for a, hs in rising.items()}  # no first evaluation: the gain counts from the second
    table = analysis.claims(late_start).set_index("claim")
    assert table.loc["all agents improve their performance during training", "our numbers"].startswith(
        "final minus first test return (at step 2,000): ddpg +")
    flat = {"ddpg": runs(1000.0), "sac": runs(3000.0, seed=2)}
    assert verdicts(flat)["all agents improve"].startswith("inconclusive: the interval of final minus first")
    rng = np.random.default_rng(0)

    def with_bias(histories, ratio):
        return [h.assign(mc_return=1000.0, q_pred=1000.0 * ratio + rng.normal(0, 20, len(h))) for h in histories]
    biased = {"ddpg": with_bias(runs(1000.0), 2.5), "twin-ddpg": with_bias(runs(2000.0, seed=1), 1.1)}
    assert verdicts(biased)["the clipped double-Q"] == "supported"
    reversed_ = {"ddpg": with_bias(runs(1000.0), 1.1), "twin-ddpg": with_bias(runs(2000.0, seed=1), 2.5)}
    assert verdicts(reversed_)["the clipped double-Q"] == \
        "not supported: the 95% interval contradicts: twin DDPG's critics overestimate less"
    underestimating = {"ddpg": with_bias(runs(1000.0), 0.9), "twin-ddpg": with_bias(runs(2000.0, seed=1), 0.5)}
    assert verdicts(underestimating)["the clipped double-Q"] == \
        "not supported: the 95% interval contradicts: DDPG's critic overestimates"
    unlogged = {a: [h.assign(q_pred=np.nan) for h in hs] for a, hs in biased.items()}
    assert verdicts(unlogged)["the clipped double-Q"] == ("inconclusive: the ratio is undefined, the critic "
                                                          "estimate or the measured return not being logged")
    assert "the clipped double-Q" not in verdicts({"ddpg": runs(1000.0), "twin-ddpg": runs(2000.0, seed=1)})


def test_overestimation_removes_the_soft_critics_entropy_bonus():
    hist = runs(100.0)
    for h in hist:
        h["q_pred"], h["mc_return"] = 150.0, 100.0
    soft = [h.assign(alpha=0.2, entropy=1.0) for h in hist]
    table = analysis.overestimation({"ddpg": hist, "sac": soft}, gamma=0.99)
    assert table.loc["ddpg", "ratio"] == 1.5 and table.loc["ddpg", "entropy_bonus"] == 0.0
    assert np.isclose(table.loc["sac", "entropy_bonus"], 0.99 * 0.2 / 0.01)  # gamma alpha H / (1 - gamma) = 19.8
    assert np.isclose(table.loc["sac", "q_pred_reward_only"], 150.0 - 19.8)


def test_update_time_share_counts_the_time_inside_updates():
    """Rows every 1000 steps: 250 updates at 100 updates/s (2.5 s) in each 10 s of wall time, a quarter."""
    h = pd.DataFrame({"step": [1000, 2000, 3000, 4000], "updates": [0, 250, 500, 750],
                      "updates_per_s": [np.nan, 100.0, 100.0, 100.0], "wall_time_s": [5.0, 15.0, 25.0, 35.0]})
    assert analysis.update_time_share(h, 1000, 4000) == 0.25
    assert analysis.update_time_share(h, 2000, 3000) == 0.25


def test_load_matched_keeps_the_algorithms_and_seeds_every_set_has(tmp_path):
    import json
    layout = {"a": {"sac": [0, 1], "twin-ddpg": [0]}, "b": {"sac": [0, 1, 2], "ddpg": [0, 1]}}
    for root, algos in layout.items():
        for algo, seeds in algos.items():
            for seed in seeds:
                d = tmp_path / root / algo / f"seed{seed}"
                d.mkdir(parents=True)
                (d / "config.json").write_text(json.dumps({"config": {"algo": algo}}))
                runs(100.0 * (seed + 1), seeds=1)[0].to_csv(d / "progress.csv", index=False)
    matched = analysis.load_matched({"a": tmp_path / "a", "b": tmp_path / "b"})
    assert {name: list(groups) for name, groups in matched.items()} == {"a": ["sac"], "b": ["sac"]}
    for groups in matched.values():  # seeds 0 and 1, in order, in both sets
        assert [round(h["test_return"].mean(), -2) for h in groups["sac"]] == [100.0, 200.0]


def test_sensitivity_compares_finished_runs_of_a_changed_setting_with_the_base(tmp_path):
    """A set that changes tau: its finished runs are compared with the base's runs of the same seeds at its
    total_steps; a run that ended early (a divergence stops it) is counted, not averaged."""
    import json

    from ddpg_sac_lite import make_config

    def write(root, seed, level, tau, steps, total):
        d = tmp_path / root / "ddpg" / f"seed{seed}"
        d.mkdir(parents=True)
        config = make_config("ddpg", "Walker2d-v4", "paper", seed=seed, tau=tau, total_steps=total)
        (d / "config.json").write_text(json.dumps({"config": config.to_dict()}))
        h = runs(level, seeds=1, steps=steps, seed=seed)[0]
        h.to_csv(d / "progress.csv", index=False)
    for seed in range(3):
        write("base", seed, 1000.0, 1e-3, steps=20, total=20_000)
        write("fast", seed, 500.0, 1e-2, steps=10 if seed < 2 else 4, total=10_000)  # seed 2 stops at step 4,000
    table = analysis.sensitivity(tmp_path / "base", {"fast": tmp_path / "fast"})
    row = table.loc[("fast", "ddpg")]
    assert row["setting"] == "tau=0.01 (base 0.001)"
    assert (row["runs"], row["ended early"], row["step"]) == (3, 1, 10_000)
    assert -520 < row["other_minus_base"] < -480 and row["diff_hi"] < 0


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
    assert analysis.final_range(a) == "200 (100 to 300, 1 of 3 ended early)"
    assert analysis.final_range(b) == "no final return (the run ended early)"
    assert analysis.final_returns({"none": tmp_path / "missing"}).empty


def test_claims_show_the_measures_their_verdicts_do_not_read():
    """The twin / DDPG ratio of final returns decides its verdict; the best and whole-run ratios stand beside it.
    The DDPG actor-loss row shows the other algorithms' actor-loss slopes too."""
    peaked = [h.assign(test_return=np.where(h["step"] <= 50_000, 2000.0, 500.0) + h["test_return"] - 1000.0)
              for h in runs(1000.0, steps=100)]
    groups = {"ddpg": peaked, "twin-ddpg": runs(2000.0, steps=100, seed=1), "sac": runs(3000.0, steps=100, seed=2)}
    table = analysis.claims(groups).set_index("claim")
    numbers = table.filter(like="almost doubling", axis=0)["our numbers"].iloc[0]
    def ratio(pattern: str) -> float:
        return float(re.search(pattern + r" (\d+\.\d\d) \[", numbers).group(1))
    assert ratio("twin / DDPG =") == pytest.approx(4.0, rel=0.02)  # 2000 against DDPG's final 500
    assert ratio("best test return") == pytest.approx(1.0, abs=0.02)  # both near 2000: DDPG peaked there
    assert ratio("test return averaged over the run") == pytest.approx(1.6, rel=0.02)  # 2000 / 1250
    actor = table.filter(like="actor loss keeps falling", axis=0)["our numbers"].iloc[0]
    assert re.search(r"the others' actor losses: twin-ddpg -\d+\.\d, sac -\d+\.\d$", actor), actor

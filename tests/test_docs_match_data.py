"""The result tables copied into README.md and benchmarks/RESULTS.md agree with the CSVs their scripts wrote."""
import re
from pathlib import Path

import pandas as pd

from ddpg_sac_lite import analysis

ROOT = Path(__file__).resolve().parents[1]


def test_readme_performance_tables_are_the_throughput_csvs():
    """README's two speed tables, in order: benchmarks/throughput.csv, then the second CPU's."""
    bench = pd.concat([pd.read_csv(ROOT / "benchmarks" / name)
                       for name in ["throughput.csv", "throughput_amd_epyc.csv"]], ignore_index=True)
    rows = re.findall(r"^\| (\d) \| ([a-z0-9-]+) \| (fp32|bf16|bf32) \| (\d+) \| (\d+) \| ([0-9.]+)x \|$",
                      (ROOT / "README.md").read_text(), flags=re.M)
    assert len(rows) == len(bench), "README's tables and the throughput CSVs have different rows"
    for (threads, algo, precision, ours, sb3, ratio), (_, row) in zip(rows, bench.iterrows()):
        assert (int(threads), algo, precision) == (row["threads"], row["algo"], row["precision"])
        assert (int(ours), int(sb3), float(ratio)) == (round(row["ours"]), round(row["sb3"]), round(row["ratio"], 2))


def test_results_precision_walker2d_table_is_its_csv():
    table = pd.read_csv(ROOT / "benchmarks" / "precision_walker2d.csv")
    text = (ROOT / "benchmarks" / "RESULTS.md").read_text()
    assert len(table) > 0
    for _, row in table.iterrows():
        numbers = [row[c] for c in ["fp32_final_test", "final_test", "minus_fp32", "diff_lo", "diff_hi"]]
        line = " +".join(re.escape(str(x)) for x in [row["algo"], row["set"], row["step"], row["seeds"]]
                         + [f"{x:.1f}" for x in numbers])
        assert re.search(rf"^{line} ", text, flags=re.M), f"RESULTS.md lacks the precision_walker2d.csv row: {line}"


def test_readme_performance_summary_is_throughput_csv():
    """The ranges and the 2x budget that README's performance section quotes, recomputed from the CSV."""
    bench = pd.read_csv(ROOT / "benchmarks" / "throughput.csv")
    text = " ".join((ROOT / "README.md").read_text().split())  # one line: the quotes span line breaks
    label = {"fp32": "the fp32 path is", "bf16": "the opt-in bf16 path is", "bf32": "the opt-in bf32 path is"}
    for precision in bench["precision"].unique():
        ratio = bench.loc[bench["precision"] == precision, "ratio"]
        assert f"{label[precision]} {ratio.min():.2f}-{ratio.max():.2f}x faster" in text, precision
        if precision != "fp32":
            fixed = bench.loc[(bench["precision"] == precision) & (bench["threads"] == 1), "fixed_ms"]
            assert f"{fixed.min():.1f}-{fixed.max():.1f} ms under {precision}" in text, precision
    bf32 = bench.loc[(bench["precision"] == "bf32") & (bench["threads"] == 1), "ratio"]
    assert f"({bf32.min():.2f}-{bf32.max():.2f}x at one thread)" in text
    one = bench[(bench["threads"] == 1) & (bench["precision"] == "fp32")]
    assert f"fixed cost of {one['fixed_ms'].min():.1f}-{one['fixed_ms'].max():.1f} ms" in text
    assert f"against SB3's {one['sb3_fixed_ms'].min():.1f}-{one['sb3_fixed_ms'].max():.1f} ms" in text
    sac = one.set_index("algo").loc["sac"]
    assert f"leave SAC {1e3 / (2 * sac['sb3']):.1f} ms per update" in text
    floor = 1e3 * sac["gflop_per_update"] / sac["peak"]
    assert f"matmul floor ({floor:.1f} ms at the measured peak)" in text
    assert f"plus that fixed cost take {floor + sac['fixed_ms']:.1f} ms" in text
    assert f"which leaves {1e3 / (2 * sac['sb3']) - floor - sac['fixed_ms']:.2f} ms for the rest" in text
    assert f"measured at {1e3 / sac['ours'] - floor - sac['fixed_ms']:.1f} ms" in text
    share = one["gflops"] / one["peak"]
    assert f"run at {share.min():.0%}-{share.max():.0%} of the machine's matmul peak".replace("%-", "-") in text
    bf32_sac = bench[(bench["threads"] == 1) & (bench["precision"] == "bf32")].set_index("algo").loc["sac"]
    assert f"falls from {floor:.1f} to {1e3 * bf32_sac['gflop_per_update'] / bf32_sac['peak']:.1f} ms" in text


def test_readme_second_cpu_summary_is_its_csv():
    """The ranges, the 2x budget and the bf16 rates that README quotes for the second CPU, from its CSV."""
    second = pd.read_csv(ROOT / "benchmarks" / "throughput_amd_epyc.csv")
    text = " ".join((ROOT / "README.md").read_text().split())
    fp32 = second[second["precision"] == "fp32"]
    one, two = (fp32[fp32["threads"] == t] for t in (1, 2))
    assert (f"the fp32 path is {one['ratio'].min():.2f}-{one['ratio'].max():.2f}x SB3's speed at one thread and "
            f"{two['ratio'].min():.2f}-{two['ratio'].max():.2f}x at two") in text
    one = one.set_index("algo")
    # "only matches": the same speed to within the noise of a few percent
    assert "`twin-ddpg` (one critic pass more than SB3's) only matches SB3" in text
    assert abs(one.loc["twin-ddpg", "ratio"] - 1) < 0.05
    assert f"`twin-ddpg-q1` (the same work) runs at {one.loc['twin-ddpg-q1', 'ratio']:.2f}x" in text
    sac = one.loc["sac"]
    floor_and_fixed = 1e3 * sac["gflop_per_update"] / sac["peak"] + sac["fixed_ms"]
    budget = 1e3 / (2 * sac["sb3"])
    assert budget < floor_and_fixed
    assert (f"leave SAC {budget:.1f} ms per update there, less than its matmul floor and fixed cost take alone "
            f"({floor_and_fixed:.1f} ms)") in text
    bf16 = second[second["precision"] == "bf16"]
    assert f"bf16 autocast runs at {bf16['ratio'].min():.2f}-{bf16['ratio'].max():.2f}x SB3's speed" in text
    assert f"bf16 matmul rate was {bf16['peak'].iloc[0]:.0f} GFLOP/s against {one['peak'].iloc[0]:.0f} in fp32" in text
    commits = second.groupby("precision")["commit"].first()
    assert f"`--precision fp32 --reps 5 --updates 300` at commit {commits['fp32'][:7]}" in text
    assert f"--append` at commit {commits['bf16'][:7]}" in text
    assert set(second["date"]) == {"2026-12-18"} and "measured on 2026-12-18" in text


def test_readme_denormals_table_is_its_csv():
    table = pd.read_csv(ROOT / "benchmarks" / "denormals.csv")
    rows = re.findall(r"^\| (\d) \| ([a-z-]+) \| (step \d+|fresh) \| (\d+) \| (\d+) \| (\d+) \| ([0-9.]+)x \|$",
                      (ROOT / "README.md").read_text(), flags=re.M)
    assert len(rows) == len(table), "README's denormals table and benchmarks/denormals.csv have different rows"
    for (threads, algo, state, count, flushed, plain, speedup), (_, row) in zip(rows, table.iterrows()):
        assert (int(threads), algo, state, int(count)) == (row["threads"], row["algo"], row["state"], row["denormals"])
        assert (int(flushed), int(plain), float(speedup)) == (round(row["flushed"]), round(row["not_flushed"]),
                                                              round(row["speedup"], 2))


def test_readme_denormals_summary_is_its_csvs():
    """The speed-ups and the learning differences that README quotes for the flush, recomputed from the CSVs."""
    text = " ".join((ROOT / "README.md").read_text().split())
    den = pd.read_csv(ROOT / "benchmarks" / "denormals.csv")
    one = den[(den["threads"] == 1) & (den["state"] != "fresh")].set_index("algo")["speedup"]
    assert (f"makes a trained DDPG update {one['ddpg']:.2f}x and a trained twin DDPG update "
            f"{one['twin-ddpg']:.2f}x faster") in text
    two = den[(den["threads"] == 2) & (den["state"] != "fresh")].set_index("algo")["speedup"]
    assert f"at two threads, {two['ddpg']:.2f}x and {two['twin-ddpg']:.2f}x" in text
    learning = pd.read_csv(ROOT / "benchmarks" / "precision_walker2d.csv")
    flushed = learning[learning["set"] == "fp32 flushed"].set_index("algo")
    for algo, name in [("ddpg", "DDPG"), ("twin-ddpg", "twin DDPG")]:
        r = flushed.loc[algo]
        assert f"{name} {r['minus_fp32']:+.0f} [{r['diff_lo']:.0f}, {r['diff_hi']:.0f}]" in text, algo


def test_flush_wall_times_are_the_logged_ones():
    """README's and RESULTS.md's wall times of the fp32 runs with and without the flush, recomputed from the runs'
    progress rows."""
    hours = {}
    for name in ["walker2d-v4-flush", "walker2d-v4"]:
        for algo, histories in analysis.load_results(ROOT / "results" / name).items():
            hours[name, algo], last = analysis.logged_hours(histories)
            assert last == 300_000, (name, algo, last)  # the texts say "to 300k steps"
    flushed = {algo: f"{h:.2f}" for (name, algo), h in hours.items() if name == "walker2d-v4-flush"}
    plain = {algo: f"{h:.2f}" for (name, algo), h in hours.items() if name == "walker2d-v4"}
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert (f"took {flushed['ddpg']} h (DDPG) and {flushed['twin-ddpg']} h (twin DDPG) to 300k steps, against "
            f"{plain['ddpg']} h and {plain['twin-ddpg']} h without it (medians)") in readme
    assert flushed["sac"] == plain["sac"] and f"SAC took {plain['sac']} h in both sets" in readme
    results = " ".join((ROOT / "benchmarks" / "RESULTS.md").read_text().split())
    assert (f"DDPG {plain['ddpg']} h to 300k steps, twin DDPG {plain['twin-ddpg']} h, SAC {plain['sac']} h"
            in results)


def test_readme_run_times_are_the_logged_ones():
    """README's time for the whole bf16 set and for one learning curve of it, from the runs' logged wall times."""
    readme = " ".join((ROOT / "README.md").read_text().split())
    groups = analysis.load_results(ROOT / analysis.RESULTS)
    total = sum(h["wall_time_s"].iloc[-1] for histories in groups.values() for h in histories) / 3600
    assert f"It takes about {total / 2:.1f} h on two cores in bf16" in readme
    one = {algo: pd.read_csv(ROOT / analysis.RESULTS / algo / "seed0" / "progress.csv")["wall_time_s"].iloc[-1] / 3600
           for algo in groups}
    assert (f"logged {one['sac']:.2f} h (SAC), {one['ddpg']:.2f} h (DDPG) and {one['twin-ddpg']:.2f} h "
            "(twin DDPG) of wall time") in readme


def test_readme_benchmark_history_is_the_recorded_one():
    """The earlier benchmark runs README quotes are the ones benchmarks/RESULTS.md records."""
    readme = " ".join((ROOT / "README.md").read_text().split())
    results = " ".join((ROOT / "benchmarks" / "RESULTS.md").read_text().split())
    speeds = re.search(r"SB3's one-thread SAC ran at ([0-9, and]+) updates/s", readme).group(1)
    assert f"SB3's one-thread SAC ran at {speeds}" in results
    moved = re.search(r"a ratio moved by up to ([0-9.]+) between them", readme).group(1)
    assert f"by up to {moved} (" in results
    low, high = re.search(r"gave bf32 ([0-9.]+)-([0-9.]+)x \(in RESULTS.md\)", readme).groups()
    # the range of one recorded run: the bf32 rows of one output block
    blocks = (ROOT / "benchmarks" / "RESULTS.md").read_text().split("```")[1::2]
    ranges = []
    for block in blocks:
        ratios = [float(r) for r in re.findall(r"bf32: ours [^|]*\| SB3 [^|]*\| ratio ([0-9.]+)x", block)]
        if ratios:
            ranges.append((min(ratios), max(ratios)))
    assert (float(low), float(high)) in ranges, ranges


def test_readme_verdicts_follow_the_data():
    """The words README puts around its numbers (short of 2x and of 4x, out of reach, no difference detected), which
    a new CSV could make false while every number around them still matches."""
    from ddpg_sac_lite.stats import difference_ci

    text = " ".join((ROOT / "README.md").read_text().split())
    bench = pd.read_csv(ROOT / "benchmarks" / "throughput.csv")
    best = bench.groupby("precision")["ratio"].max()
    assert "short of this project's goal of 2x" in text and best["fp32"] < 2
    assert "Both lower-precision paths fall short of their goal of 4x" in text and best[["bf16", "bf32"]].max() < 4
    sac = bench[(bench["threads"] == 1) & (bench["precision"] == "fp32")].set_index("algo").loc["sac"]
    floor = 1e3 * sac["gflop_per_update"] / sac["peak"]
    left_at_2x = 1e3 / (2 * sac["sb3"]) - floor - sac["fixed_ms"]
    # "out of reach": what twice SB3's speed leaves for the rest of an update is a small part of what it takes
    assert "the 2x target is out of reach" in text and left_at_2x < 0.1 * (1e3 / sac["ours"] - floor - sac["fixed_ms"])

    walker = pd.read_csv(ROOT / "benchmarks" / "precision_walker2d.csv")
    lower = walker[walker["set"].isin(["bf16", "bf32"])]
    assert "neither bf16 nor bf32 shows a difference from fp32 that three seeds can detect, on Walker2d-v4 at 300k" in text
    assert set(lower["algo"]) == {"ddpg", "twin-ddpg", "sac"} and lower["interval_holds_0"].all()
    assert set(lower["seeds"]) == {"3 / 3"} and set(lower["step"]) == {300_000}
    pendulum = pd.read_csv(ROOT / "benchmarks" / "precision_learning.csv")
    assert "on Pendulum-v1 (SAC and DDPG; one bf16 DDPG seed ended worse)" in text
    assert set(pendulum["algo"]) == {"sac", "ddpg"} and set(pendulum.groupby(["algo", "precision"]).size()) == {3}
    # "ended worse": further below its algorithm's worst fp32 seed than the fp32 seeds spread; exactly one run does,
    # a bf16 DDPG one
    fp32 = pendulum[pendulum["precision"] == "fp32"].groupby("algo")["final_test_return"]
    worse_than = pendulum["algo"].map(fp32.min() - (fp32.max() - fp32.min()))
    worse = pendulum[(pendulum["precision"] != "fp32") & (pendulum["final_test_return"] < worse_than)]
    assert list(zip(worse["algo"], worse["precision"])) == [("ddpg", "bf16")]
    for (algo, precision), runs in pendulum[pendulum["precision"] != "fp32"].groupby(["algo", "precision"]):
        base = pendulum[(pendulum["algo"] == algo) & (pendulum["precision"] == "fp32")]
        _, lo, hi = difference_ci(base["final_test_return"].to_numpy(), runs["final_test_return"].to_numpy())
        assert lo < 0 < hi, (algo, precision)
    flushed = walker[walker["set"] == "fp32 flushed"]
    assert "No difference in learning is detected" in text and len(flushed) and flushed["interval_holds_0"].all()


def test_readme_describes_the_committed_result_sets():
    """The README's first paragraph counts the runs of each committed set, their seeds and their last step."""
    readme = " ".join((ROOT / "README.md").read_text().split())
    words = {9: "nine", 18: "eighteen"}

    def describe(root):
        groups = analysis.load_results(root)
        seeds = {int(p.parent.name.removeprefix("seed")) for p in root.glob("*/seed*/progress.csv")}
        last = {int(h["step"].max()) for hs in groups.values() for h in hs}
        return sum(map(len, groups.values())), len(groups), sorted(seeds), last

    runs, algos, seeds, last = describe(ROOT / analysis.RESULTS)
    assert last == {1_000_000} and seeds == list(range(len(seeds)))
    assert (f"the {words[runs]} runs ({algos} algorithms x {len(seeds)} seeds) to 1M steps in "
            f"`{analysis.RESULTS}/`") in readme
    for name in ["walker2d-v4", "walker2d-v4-bf32", "walker2d-v4-flush"]:
        runs, algos, seeds, last = describe(ROOT / "results" / name)
        assert (runs, seeds, last) == (9, [0, 1, 2], {300_000}), name
        assert f"`results/{name}/`" in readme
    assert "three comparison sets of nine runs (seeds 0-2) to 300k steps" in readme


def test_readme_names_the_date_commit_and_machine_its_tables_were_measured_at():
    """The first speed table's and the denormal table's date, commit, CPU and torch are their CSVs' own."""
    readme = " ".join((ROOT / "README.md").read_text().split())
    speed = pd.read_csv(ROOT / "benchmarks" / "throughput.csv")
    (date, commit, cpu, cores, torch_version), = speed[["date", "commit", "cpu", "cores", "torch"]].drop_duplicates(
        ).itertuples(index=False)
    assert f"measured by `benchmarks/throughput.py` on {date} at commit {commit[:7]}," in readme
    assert f"Machine: {cpu} (AMX and AVX512-BF16), {cores} cores, torch {torch_version}." in readme
    den = pd.read_csv(ROOT / "benchmarks" / "denormals.csv")
    (date, commit), = den[["date", "commit"]].drop_duplicates().itertuples(index=False)
    assert f"on {date} at commit {commit[:7]}, nothing else running" in readme


def test_exercise_references_are_runs_of_the_exercises_commands():
    """The reference results read results/exercises/: each set holds seeds 0-2 of the algorithms, steps and the one
    changed setting that its exercise's text names, on Pendulum-v1 with the quick preset's networks."""
    from ddpg_sac_lite import make_config
    from ddpg_sac_lite.noise import OrnsteinUhlenbeckNoise
    ou_std = OrnsteinUhlenbeckNoise(1, 0.15, 0.2, 1.0, seed=0).stationary_variance() ** 0.5  # the exercise's S
    sets = {"ddpg-noise/ou": (["ddpg"], 8000, {"noise": "ou", "noise_sigma": 0.2, "noise_theta": 0.15,
                                                 "noise_dt": 1.0}),
            "ddpg-noise/gaussian": (["ddpg"], 8000, {"noise": "gaussian", "noise_sigma": ou_std}),
            **{f"twin-actor-q/{q}": (["twin-ddpg"], 8000, {"actor_q": q}) for q in ["min", "q1"]},
            **{f"sac-alpha/alpha-{a}": (["sac"], 8000, {"autotune_alpha": False, "alpha": float(a)})
               for a in ["0.01", "0.2", "1.0"]},
            **{f"critic-lr/critic_lr-{lr}": (["ddpg", "twin-ddpg"], 10_000, {"critic_lr": float(lr)})
               for lr in ["0.001", "0.003", "0.01"]}}
    root = ROOT / "results" / "exercises"
    # root/SET/ALGO/seedS/progress.csv: no set that the chapters do not read, none missing
    assert {str(p.parents[2].relative_to(root)) for p in root.glob("**/seed*/progress.csv")} == set(sets)
    for name, (algos, steps, changed) in sets.items():
        configs = analysis.run_configs(root / name)
        assert sorted((c.algo, c.seed) for c in configs) == [(a, s) for a in algos for s in range(3)], name
        for c in configs:  # the whole config: the chapters' wording leans on eval_every and the networks too
            asked = make_config(c.algo, "Pendulum-v1", "quick", total_steps=steps, seed=c.seed, **changed)
            assert c.to_dict() == asked.to_dict(), name
        assert not analysis.short_of_budget(root / name), name


def test_the_committed_sets_first_command_predates_the_flush_field():
    """The Experiments chapter says so, and that the retrain needs --set flush_denormals=false; it reads this set as
    the bf16 one."""
    import json
    root = ROOT / analysis.RESULTS
    first = json.loads((root / "sac" / "seed0" / "segments.jsonl").read_text().splitlines()[0])
    assert "flush_denormals" not in " ".join(first["command"])
    assert analysis.config_values(root, "flush_denormals") == {False}
    assert analysis.config_values(root, "precision") == {"bf16"}  # "the set the Experiments chapter reads"

"""Command line: python -m ddpg_sac_lite {train, evaluate, plot, verify, reproduce} --help."""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from .config import ALGOS, PRESETS, Config, ConfigError, make_config, parse_overrides
from .envs import EnvError, make_env
from .evaluate import evaluate
from .train import (TIMING_COLUMNS, CheckpointError, TrainingDiverged, checkpoint_lost, load_agent, load_run,
                    lock_run_dir, read_meta, train, unlock_run_dir)


def _train_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=ALGOS, help="ddpg, twin-ddpg (clipped double-Q) or sac")
    p.add_argument("--env", default="Walker2d-v4", help="gymnasium id with a Box action space (default Walker2d-v4)")
    p.add_argument("--preset", default="paper", choices=sorted(PRESETS),
                   help="paper: Table 1 of the paper; quick: small networks for Pendulum-v1 (default paper)")
    p.add_argument("--steps", type=int, help="total environment steps (default: the preset's total_steps; with "
                                             "--resume, the run's own)")
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--run-dir", help="directory for config.json, progress.csv and checkpoints (optional)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any Config field, repeatable: --set tau=0.005 --set hidden_sizes=256,256")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --run-dir from its last checkpoint (a finished run is left as it is, "
                        "unless --steps is larger: then it is extended)")
    p.add_argument("--device", default=None, choices=["auto", "cpu", "cuda"], help="training device (default cpu)")
    p.add_argument("--pause-at", type=int, metavar="STEP",
                   help="stop at the first episode end at or after STEP, checkpointed; --resume continues exactly")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m ddpg_sac_lite",
        description="Train DDPG, twin DDPG or SAC, evaluate and plot runs, verify that a run retrains identically, "
                    "and reproduce the paper's comparison. Each command's --help gives its options.")
    sub = parser.add_subparsers(dest="command", required=True)
    _train_args(sub.add_parser("train", help="train one agent"))
    ev = sub.add_parser("evaluate", help="evaluate a run's deterministic policy")
    ev.add_argument("run_dir", help="a run directory made by train (its checkpoint.pt, or else its actor.pt)")
    ev.add_argument("--episodes", type=int, help="test episodes (default: the run's eval_episodes)")
    ev.add_argument("--seed", type=int, help="seed of the first test episode (default: the run's own; with both "
                                             "defaults a finished run's result is its last test_return)")
    pl = sub.add_parser("plot", help="plot learning curves of one or more runs (mean and 95%% CI per algorithm)")
    pl.add_argument("run_dirs", nargs="+", help="run directories; runs of one algorithm are averaged")
    pl.add_argument("--out", required=True, help="output image, e.g. curves.png")
    vf = sub.add_parser("verify", help="retrain the first steps of a run from its config.json and compare with "
                                       "its progress rows")
    vf.add_argument("run_dir", help="a run directory with config.json and progress.csv")
    vf.add_argument("--steps", type=int, help="how many steps to retrain (default 20000, or as far as the run has "
                                              "progress rows if that is less)")
    rp = sub.add_parser("reproduce", help="the paper's comparison: every algorithm x seed, resumable")
    rp.add_argument("--out", default="runs/walker2d-v4",
                    help="result directory, one OUT/ALGO/seedS run directory per run (default runs/walker2d-v4; "
                         "the committed set is results/walker2d-v4-bf16, retrained exactly with --set precision=bf16 "
                         "--set flush_denormals=false)")
    rp.add_argument("--env", default="Walker2d-v4", help="gymnasium environment id (default Walker2d-v4)")
    rp.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS, help="default: all three")
    rp.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4, 5],
                    help="default: 0 1 2 3 4 5, the seeds of the committed set")
    rp.add_argument("--steps", type=int, default=1_000_000, help="steps per run (default 1000000)")
    rp.add_argument("--jobs", type=int, default=2, help="runs in parallel, one thread each (default 2)")
    rp.add_argument("--set", dest="overrides", action="append", default=[], metavar="FIELD=VALUE",
                    help="a Config override for every run, as for train (repeatable)")
    rp.add_argument("--pause-at", type=int, metavar="STEP",
                    help="advance every run to STEP only (checkpointed), so that all runs progress in turns")
    rp.add_argument("--every", type=int, metavar="STEPS",
                    help="advance all runs together, in rounds of STEPS steps (the slowest run of a round starts "
                         "first), so that stopping at any time leaves them at similar steps")
    rp.add_argument("--status", action="store_true", help="print the table of run states and exit")
    return parser


def _check_pause_at(pause_at: int | None) -> None:
    if pause_at is not None and pause_at < 1:
        raise ConfigError(f"--pause-at {pause_at}: give a step the runs should reach, e.g. --pause-at 300000")


def cmd_train(args) -> int:
    _check_pause_at(args.pause_at)
    overrides = parse_overrides(args.overrides)
    for field, flag, value in [("seed", "--seed", args.seed), ("total_steps", "--steps", args.steps),
                               ("device", "--device", args.device)]:
        if value is None:
            continue
        if overrides.get(field, value) != value:
            raise ConfigError(f"{flag} {value} and --set {field}={overrides[field]} disagree; give only one of them")
        overrides[field] = value
    if args.resume and args.run_dir and not (Path(args.run_dir) / "config.json").exists():
        print(f"--resume: {args.run_dir} holds no run yet; starting a new one there", file=sys.stderr)
    elif args.resume and args.run_dir and "total_steps" not in overrides:
        # the preset's total_steps would silently lengthen (or cut) a run trained with its own --steps
        overrides["total_steps"] = Config.from_run(read_meta(args.run_dir)["config"]).total_steps
    config = make_config(args.algo, args.env, args.preset, **overrides)
    agent, history = train(config, run_dir=args.run_dir, resume=args.resume, progress_bar=not args.no_progress,
                           pause_at=args.pause_at)
    if len(history):
        last = history.iloc[-1]
        print(f"last progress row: step {int(last['step'])}, test return {last['test_return']:.1f} "
              f"± {last['test_return_std']:.1f}" + (f", run dir {args.run_dir}" if args.run_dir else ""))
    return 0


def cmd_evaluate(args) -> int:
    meta, _ = load_run(args.run_dir)
    config = Config.from_run(meta["config"])
    episodes = config.eval_episodes if args.episodes is None else args.episodes
    if episodes < 1:
        raise ConfigError(f"--episodes {episodes}: evaluate needs at least one test episode, e.g. --episodes 10")
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed {args.seed}: the environment takes seeds >= 0, e.g. --seed 0")
    agent = load_agent(args.run_dir)
    seed = config.stream_seeds()["eval"] if args.seed is None else args.seed
    result = evaluate(agent, make_env(config.env_id), episodes, seed, gamma=config.gamma)
    # without checkpoint.pt the agent is the committed actor.pt alone, its critics untrained
    critics = (f"critic estimate {result['q_pred']:.1f} vs Monte Carlo return {result['mc_return']:.1f}"
               if (Path(args.run_dir) / "checkpoint.pt").exists() else
               f"Monte Carlo return {result['mc_return']:.1f} (no checkpoint.pt, so no trained critics to compare)")
    print(f"{args.run_dir}: test return {result['test_return']:.1f} ± {result['test_return_std']:.1f} "
          f"over {episodes} episodes; {critics}")
    return 0


def cmd_verify(args) -> int:
    """Same seed, same config, same machine type: the retrained rows must equal the stored ones (timings aside)."""
    meta, stored = load_run(args.run_dir)
    config = Config.from_run(meta["config"])
    total = config.total_steps
    logged = int(stored["step"].max()) if len(stored) else 0
    if args.steps is None:
        args.steps = min(20_000, total, logged)
    on_gpu = config.device == "cuda" or (config.device == "auto" and (meta.get("machine") or {}).get("cuda"))
    if on_gpu and not torch.cuda.is_available():
        raise ConfigError(f"{args.run_dir} trained on a CUDA GPU, and verify retrains a run on the device it "
                          "trained on; this machine has none, so run verify on one that has")
    if args.steps > total:
        raise ConfigError(f"--steps {args.steps}: the run's config.json trains {total} steps, and verify retrains "
                          f"at most those; pass --steps {total} or less")
    if args.steps > logged:
        raise ConfigError(f"--steps {args.steps}: the run has progress rows only up to step {logged}, and verify "
                          f"compares rows; pass --steps {logged} or less")
    stored = stored[stored["step"] <= args.steps].drop(columns=TIMING_COLUMNS).reset_index(drop=True)
    if stored.empty:
        raise ConfigError(f"{args.run_dir} has no progress row at or before step {args.steps}; pass a larger --steps")
    with tempfile.TemporaryDirectory() as tmp:
        # a bar on a terminal; none in a log file, where each redraw would append to one long line
        _, history = train(config, run_dir=tmp, pause_at=args.steps,
                           progress_bar=sys.stderr.isatty())
    again = history[history["step"] <= args.steps].drop(columns=TIMING_COLUMNS).reset_index(drop=True)
    if again.equals(stored):
        print(f"{args.run_dir}: the {len(stored)} rows up to step {int(stored['step'].iloc[-1]):,} are identical")
        return 0
    differ = ~((again == stored) | (again.isna() & stored.isna()))
    row, column = np.argwhere(differ.to_numpy())[0]
    name = stored.columns[column]
    print(f"{args.run_dir}: first difference at step {int(stored['step'][row]):,}, column {name}: stored "
          f"{stored[name][row]!r}, retrained {again[name][row]!r} (another CPU, torch build or commit can change "
          f"the last bits of a float, and training amplifies them)")
    return 1


def cmd_plot(args) -> int:
    import matplotlib.figure

    from .plotting import plot_runs
    out = Path(args.out)
    formats = matplotlib.figure.Figure().canvas.get_supported_filetypes()
    if out.suffix.lstrip(".").lower() not in formats:
        raise ConfigError(f"--out {out}: the file name must end in an image format matplotlib writes: "
                          f"{', '.join('.' + f for f in sorted(formats))}")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: the directory {out.parent} does not exist; create it first")
    plot_runs(args.run_dirs, out=out)
    print(f"wrote {args.out}")
    return 0


def run_status(run_dir: Path, total_steps: int) -> dict:
    import pandas as pd
    if not (run_dir / "progress.csv").exists():
        return {"state": "missing", "step": 0, "test_return": float("nan"), "seconds_per_step": 0.0,
                "eta_h": float("nan")}
    progress = pd.read_csv(run_dir / "progress.csv")
    step = int(progress["step"].iloc[-1]) if len(progress) else 0
    finished = step >= total_steps
    # progress past the first checkpoint without checkpoint.pt (checkpoints are not committed): train's rule
    checkpoint_every = read_meta(run_dir)["config"]["checkpoint_every"]
    resumable = finished or not checkpoint_lost(run_dir, checkpoint_every)
    seconds_per_step = progress["wall_time_s"].iloc[-1] / step if step else 0.0
    return {"state": "finished" if finished else "partial" if resumable else "stopped", "step": step,
            "test_return": float(progress["test_return"].iloc[-1]) if len(progress) else float("nan"),
            "seconds_per_step": seconds_per_step,
            "eta_h": 0.0 if finished else ((total_steps - step) * seconds_per_step / 3600 if step and resumable
                                           else float("nan"))}


def print_status(runs: list[tuple[str, int, Path]], total_steps: int) -> list[dict]:
    rows = []
    print(f"{'algo':10} {'seed':>4} {'state':9} {'steps':>9} {'test return':>11} {'ETA h':>6}")
    for algo, seed, d in runs:
        s = run_status(d, total_steps)
        rows.append({"algo": algo, "seed": seed, **s})
        print(f"{algo:10} {seed:>4} {s['state']:9} {s['step']:>9} {s['test_return']:>11.1f} {s['eta_h']:>6.1f}")
    if any(r["state"] == "stopped" for r in rows):
        print("stopped: progress but no checkpoint.pt to resume from (checkpoints are not committed to git)")
    return rows


RUN_SETTINGS = ["threads=1"]
"""The --set values every reproduce run starts with, before the user's: one thread each, as --jobs runs share the
cores (threads=1 is also Config's default; written here, it stays so if that default changes)."""


def cmd_reproduce(args) -> int:
    out = Path(args.out)
    runs = [(algo, seed, out / algo / f"seed{seed}") for algo in args.algos for seed in args.seeds]
    # fail before starting anything: each run's config as its train command will build it
    overrides = parse_overrides(RUN_SETTINGS + args.overrides)
    for field, flag in [("seed", "--seeds"), ("total_steps", "--steps")]:
        if field in overrides:
            raise ConfigError(f"--set {field}: reproduce sets {field} of each run from {flag}; use {flag}")
    if args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs}: at least one run must train at a time, e.g. --jobs 2")
    _check_pause_at(args.pause_at)
    make_env(args.env).close()  # an unknown id fails here, not in every run's process
    if args.every is not None and args.every < 1:
        raise ConfigError(f"--every {args.every}: a round needs a positive number of steps, e.g. --every 100000")
    for algo in args.algos:
        for seed in args.seeds:
            config = make_config(algo, args.env, "paper", **overrides, seed=seed, total_steps=args.steps)
            if args.every is not None and args.every % config.eval_every:
                raise ConfigError(f"--every {args.every}: a round must end on a progress row, which runs write "
                                  f"every eval_every={config.eval_every} steps; use a multiple of it")
    rows = print_status(runs, args.steps)
    if args.status:
        return 0
    stopped = [f"{a} seed {s}" for (a, s, _), r in zip(runs, rows) if r["state"] == "stopped"]
    if stopped:
        raise CheckpointError(f"{out}: {', '.join(stopped)} cannot continue, having no checkpoint.pt; train into a "
                              "new --out (or move those run directories away to retrain them from step 0)")
    end = min(args.steps, args.pause_at or args.steps)
    rounds = list(range(args.every, end, args.every)) + [end] if args.every else [end]
    failures = 0
    for target in rounds:
        todo = [(a, s, d) for (a, s, d), r in zip(runs, rows) if r["state"] != "finished" and r["step"] < target]
        if not todo:  # a round that every run has already passed
            continue
        if args.every:  # longest first, so that the round's last minutes keep every worker busy
            slowness = {d: r["seconds_per_step"] for (_, _, d), r in zip(runs, rows)}
            todo.sort(key=lambda run: -slowness[run[2]])
        failures += _advance(todo, args, pause_at=target if target < args.steps else None)
        rows = print_status(runs, args.steps)
        if failures:
            break
    if all(r["state"] == "finished" for r in rows):
        print(f"nothing left to train: all {len(rows)} runs have reached {args.steps:,} steps")
    return 1 if failures else 0


def _advance(todo: list[tuple[str, int, Path]], args, pause_at: int | None) -> int:
    """Train the runs in todo, args.jobs at a time, each as its own resumable process; returns the failures."""
    running: list[tuple[subprocess.Popen, str, object]] = []
    failures = 0
    while todo or running:
        while todo and len(running) < args.jobs:
            algo, seed, d = todo.pop(0)
            cmd = [sys.executable, "-m", "ddpg_sac_lite", "train", "--algo", algo, "--env", args.env,
                   "--preset", "paper", "--steps", str(args.steps), "--seed", str(seed), "--run-dir", str(d),
                   "--resume", "--no-progress"]
            for pair in RUN_SETTINGS + args.overrides:
                cmd += ["--set", pair]
            if pause_at:
                cmd += ["--pause-at", str(pause_at)]
            try:  # a run that another process trains: leave it, and its log, alone
                unlock_run_dir(lock_run_dir(d))
            except CheckpointError as e:
                print(f"skip {algo} seed {seed}: {e}", flush=True)
                failures += 1
                continue
            log = open(d / "train.log", "a")
            print(f"start {algo} seed {seed}: {' '.join(cmd)}", flush=True)
            running.append((subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), f"{algo} seed {seed}", log))
        time.sleep(5)
        for proc, name, log in list(running):
            if proc.poll() is not None:
                running.remove((proc, name, log))
                log.close()
                failures += proc.returncode != 0
                print(f"{name}: exit {proc.returncode}", flush=True)
                if proc.returncode != 0:
                    print(f"  its log, {log.name}, ends: {_last_line(Path(log.name))}", flush=True)
    return failures


def _last_line(path: Path) -> str:
    lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    return lines[-1] if lines else "(empty)"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return {"train": cmd_train, "evaluate": cmd_evaluate, "plot": cmd_plot, "verify": cmd_verify,
                "reproduce": cmd_reproduce}[args.command](args)
    except (ConfigError, EnvError, CheckpointError, TrainingDiverged) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        hint = ("; continue the run with the same command and --resume"
                if args.command == "train" and args.run_dir
                else "; the same command continues every run" if args.command == "reproduce" else "")
        print(f"interrupted{hint}", file=sys.stderr)
        return 130

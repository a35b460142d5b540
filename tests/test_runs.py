"""Run directories: determinism, exact resume after kill -9, clear errors that lose nothing, the NaN stop, the CLI."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import torch

from ddpg_sac_lite import CheckpointError, TrainingDiverged, make_config, train
from ddpg_sac_lite.agent import ActorCritic
from ddpg_sac_lite.cli import main
from ddpg_sac_lite.rundir import TIMING_COLUMNS, RunDir, fcntl

SMALL = dict(total_steps=3000, warmup_steps=500, eval_every=500, eval_episodes=2, checkpoint_every=400,
             hidden_sizes=(32, 32), batch_size=64)
QUICK = ["--env", "Pendulum-v1", "--preset", "quick", "--no-progress"]


def progress(run_dir) -> pd.DataFrame:
    return pd.read_csv(Path(run_dir) / "progress.csv").drop(columns=TIMING_COLUMNS)


def files(run_dir) -> dict:
    return {p.name: p.read_bytes() for p in Path(run_dir).iterdir()}


def small_args(**changes) -> list[str]:
    return [f"--set={k}={','.join(map(str, v)) if isinstance(v, tuple) else v}" for k, v in {**SMALL, **changes}.items()]


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_same_seed_same_progress_another_seed_another(tmp_path, algo):
    for name, seed in [("a", 0), ("b", 0), ("c", 1)]:
        train(make_config(algo, "Pendulum-v1", "quick", seed=seed, **SMALL), run_dir=tmp_path / name)
    a, b, c = (progress(tmp_path / n) for n in "abc")
    assert len(a) == 6 and a.equals(b) and not a.equals(c)
    meta = json.loads((tmp_path / "a" / "config.json").read_text())
    assert meta["format"] == 2 and {"config", "git_commit", "torch_version"} <= set(meta)


def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    """A CLI run killed with SIGKILL mid-way, then resumed, writes the same progress file as a run never stopped."""
    cmd = [sys.executable, "-m", "ddpg_sac_lite", "train", "--algo", "td3", *QUICK, "--seed", "3", *small_args()]
    subprocess.run(cmd + ["--run-dir", str(tmp_path / "full")], check=True, capture_output=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(cmd + ["--run-dir", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for a checkpoint past the first one, then kill hard
        if (killed / "progress.csv").exists() and len(progress(killed)) >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(progress(killed)) < 6, "the run finished before it was killed; the test proves nothing"
    resumed = subprocess.run(cmd + ["--run-dir", str(killed), "--resume"], check=True, capture_output=True, text=True)
    assert "resuming from step " in resumed.stdout
    assert progress(killed).equals(progress(tmp_path / "full"))
    before = files(killed)  # resuming a finished run changes nothing
    subprocess.run(cmd + ["--run-dir", str(killed), "--resume"], check=True, capture_output=True)
    assert files(killed) == before


def test_pause_then_resume_equals_uninterrupted(tmp_path):
    cfg = make_config("sac", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path / "full")
    train(cfg, run_dir=tmp_path / "part", pause_at=1300)
    assert progress(tmp_path / "part")["step"].max() < 3000
    train(cfg, run_dir=tmp_path / "part", resume=True)
    assert progress(tmp_path / "part").equals(progress(tmp_path / "full"))


def test_a_run_without_its_checkpoint_retrains_from_step_0_to_the_same_rows(tmp_path, capsys):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path / "full")
    train(cfg, run_dir=tmp_path / "part", pause_at=1300)
    (tmp_path / "part" / "checkpoint.pt").unlink()
    train(cfg, run_dir=tmp_path / "part", resume=True)
    assert "retraining it from step 0" in capsys.readouterr().out
    assert progress(tmp_path / "part").equals(progress(tmp_path / "full"))
    (tmp_path / "full" / "checkpoint.pt").unlink()  # a finished run without it: nothing to train
    before = files(tmp_path / "full")
    train(cfg, run_dir=tmp_path / "full", resume=True)
    assert files(tmp_path / "full") == before


@pytest.mark.parametrize("argv,message", [
    (["--env", "CartPole-v1"], "need continuous (Box) actions"),
    (["--env", "NoSuchEnv-v0"], "unknown or unavailable environment id 'NoSuchEnv-v0'"),
    (["--set", "nosuchfield=1"], "unknown field"),
    (["--set", "tau=0"], "tau=0.0 must lie in (0, 1]"),
    (["--set", "actor_lr=-1e-3"], "actor_lr=-0.001 must be positive"),
    (["--set", "batch_size=1000", "--set", "buffer_size=500"], "lower batch_size or raise buffer_size"),
    (["--set", "tau"], "not of the form field=value"),
    (["--set", "algo=ddpg"], "chosen by --algo and --env"),
    (["--set", "total_steps=1.5"], "expected a value of type int"),
    (["--set", "autotune_alpha=maybe"], "expected true, false, 1 or 0"),
    (["--seed", "3", "--set", "seed=7"], "--seed 3 and --set seed=7 disagree"),
    (["--set", "hidden_sizes=8-16"], "comma-separated widths"),
    (["--set", "policy_delay=0"], "policy_delay=0 must be >= 1"),
    (["--set", "target_noise=-0.1"], "target_noise=-0.1 must be >= 0"),
    (["--set", "n_critics=1"], "does not fit algo='td3'"),
    (["--pause-at", "0"], "--pause-at 0: give a step"),
    pytest.param(["--device", "cuda"], "sees no CUDA device; use --device cpu or auto",
                 marks=pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")),
])
def test_bad_input_clear_error_nothing_written(tmp_path, capsys, argv, message):
    run_dir = tmp_path / "run"
    code = main(["train", "--algo", "td3", *QUICK, "--steps", "100", "--run-dir", str(run_dir), *argv])
    assert code == 2 and message in capsys.readouterr().err
    assert not run_dir.exists()


def test_resume_refuses_another_config_or_budget_and_changes_nothing(tmp_path, capsys):
    run = tmp_path / "run"
    base = ["train", "--algo", "ddpg", *QUICK, "--run-dir", str(run), "--set", "eval_every=200", "--set",
            "warmup_steps=100", "--set", "checkpoint_every=200"]
    common = [*base, "--steps", "800"]
    assert main([*common, "--pause-at", "400"]) == 0
    before = files(run)
    for extra, message in [(["--set", "tau=0.01"], "tau: run has 0.005, asked 0.01"),
                           (["--steps", "600"], "trains 800 steps, not 600; resume with --steps 800")]:
        assert main([*common, *extra, "--resume"]) == 2
        assert message in capsys.readouterr().err
        assert files(run) == before
    assert main(["train", "--algo", "sac", *QUICK, "--run-dir", str(run), "--resume"]) == 2
    assert "holds a ddpg run on Pendulum-v1, not sac on Pendulum-v1" in capsys.readouterr().err
    assert main([*common]) == 2 and "already holds a run; pass --resume" in capsys.readouterr().err
    assert main([*base, "--resume"]) == 0  # to its own budget, not the preset's 10000 steps
    assert progress(run)["step"].max() == 800


def test_a_run_of_earlier_code_is_read_but_not_resumed_or_verified(tmp_path, capsys):
    run = tmp_path / "run"
    train(make_config("sac", "Pendulum-v1", "quick", **dict(SMALL, total_steps=1000)), run_dir=run)
    meta = json.loads((run / "config.json").read_text())
    del meta["format"]
    meta["config"]["precision"] = "bf16"  # a field the package no longer has
    (run / "config.json").write_text(json.dumps(meta))
    before = files(run)
    assert main(["train", "--algo", "sac", *QUICK, "--run-dir", str(run), "--resume"]) == 2
    assert "trained by an earlier version of this package" in capsys.readouterr().err
    assert main(["verify", str(run)]) == 2 and "cannot be verified" in capsys.readouterr().err
    assert main(["evaluate", str(run)]) == 0  # reading it still works
    assert files(run) == before


@pytest.mark.skipif(fcntl is None, reason="no flock on this system")
def test_a_run_directory_in_use_is_refused(tmp_path):
    held = RunDir(tmp_path / "run")
    with pytest.raises(CheckpointError, match="is in use"):
        train(make_config("ddpg", "Pendulum-v1", "quick", **SMALL), run_dir=tmp_path / "run")
    held.close()
    assert not (tmp_path / "run" / "config.json").exists()
    train(make_config("ddpg", "Pendulum-v1", "quick", **dict(SMALL, total_steps=600)), run_dir=tmp_path / "run")


@pytest.mark.parametrize("damage", ["truncate", "drop_part"])
def test_a_corrupt_checkpoint_is_reported_and_kept(tmp_path, damage):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path, pause_at=900)
    ckpt = tmp_path / "checkpoint.pt"
    if damage == "truncate":
        ckpt.write_bytes(ckpt.read_bytes()[:1000])
    else:
        payload = torch.load(ckpt, weights_only=False)
        del payload["buffer"]
        torch.save(payload, ckpt)
    before = files(tmp_path)
    with pytest.raises(CheckpointError, match="is corrupt"):
        train(cfg, run_dir=tmp_path, resume=True)
    assert files(tmp_path) == before


def test_resume_refuses_a_progress_file_that_lost_rows(tmp_path):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path, pause_at=1300)
    lines = (tmp_path / "progress.csv").read_text().splitlines(keepends=True)
    (tmp_path / "progress.csv").write_text("".join(lines[:2]))
    with pytest.raises(CheckpointError, match="the file lost rows"):
        train(cfg, run_dir=tmp_path, resume=True)


def test_a_failed_checkpoint_write_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path, pause_at=500)
    good = (tmp_path / "checkpoint.pt").read_bytes()

    def failing_save(obj, f):
        f.write(b"partial")
        raise OSError("disk full")
    monkeypatch.setattr(torch, "save", failing_save)
    with pytest.raises(OSError, match="disk full"):
        train(cfg, run_dir=tmp_path, resume=True)
    assert (tmp_path / "checkpoint.pt").read_bytes() == good
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize("poison,message", [
    ("loss", r"critic_loss became NaN/Inf by step \d+; training stopped and the last good checkpoint \(step \d+\)"),
    ("weight", r"critic\.weights\.0[^;]* became NaN/Inf by step \d+; training stopped and the last good checkpoint"),
])
def test_nan_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch, poison, message):
    real_update, calls = ActorCritic.update, []

    def update(self, batch):
        stats = real_update(self, batch)
        calls.append(1)
        if len(calls) >= 900:
            if poison == "loss":
                stats["critic_loss"] = torch.tensor(float("nan"))
            else:
                with torch.no_grad():
                    self.critic.weights[0][0, 0, 0] = float("nan")
        return stats
    monkeypatch.setattr(ActorCritic, "update", update)
    with pytest.raises(TrainingDiverged, match=message):
        train(make_config("sac", "Pendulum-v1", "quick", **SMALL), run_dir=tmp_path)
    payload = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert all(torch.isfinite(v).all() for k, v in payload["agent"].items() if isinstance(v, torch.Tensor))


def test_cli_evaluate_plot_and_verify(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--algo", "sac", *QUICK, "--run-dir", str(run), *small_args(total_steps=1000)]) == 0
    assert main(["evaluate", str(run), "--episodes", "2"]) == 0
    assert "critic estimate" in capsys.readouterr().out
    assert main(["plot", str(run), "--out", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").stat().st_size > 1000
    for argv, message in [(["plot", str(run), "--out", str(tmp_path / "c.nosuchformat")], "image format"),
                          (["plot", str(run), "--out", str(tmp_path / "no" / "c.png")], "does not exist"),
                          (["evaluate", str(run), "--episodes", "0"], "at least one test episode"),
                          (["evaluate", str(tmp_path)], "holds no run"),
                          (["verify", str(run), "--steps", "5000"], "trains 1000 steps")]:
        assert main(argv) == 2 and message in capsys.readouterr().err
    assert main(["verify", str(run)]) == 0 and "are identical" in capsys.readouterr().out
    stored = pd.read_csv(run / "progress.csv")
    stored.loc[1, "critic_loss"] += 1e-3
    stored.to_csv(run / "progress.csv", index=False)
    assert main(["verify", str(run)]) == 1 and "first difference at step 1,000, column critic_loss" in \
        capsys.readouterr().out


def test_reproduce_trains_every_run_and_again_trains_nothing(tmp_path, capsys):
    out = tmp_path / "set"
    argv = ["reproduce", "--out", str(out), "--env", "Pendulum-v1", "--algos", "ddpg", "td3", "--seeds", "0",
            "--steps", "600", "--set", "warmup_steps=200", "--set", "eval_every=300", "--set", "eval_episodes=1",
            "--set", "hidden_sizes=16,16"]
    assert main(argv) == 0
    assert sorted(str(p.relative_to(out)) for p in out.glob("*/seed*/actor.pt")) == \
        ["ddpg/seed0/actor.pt", "td3/seed0/actor.pt"]
    before = {p: p.read_bytes() for p in out.glob("*/seed*/*") if p.name != "train.log"}
    capsys.readouterr()
    assert main(argv) == 0
    assert "nothing left to train: all 2 runs" in capsys.readouterr().out
    assert {p: p.read_bytes() for p in out.glob("*/seed*/*") if p.name != "train.log"} == before


@pytest.mark.parametrize("argv,message", [
    (["--set", "seed=3"], "use --seeds"),
    (["--jobs", "0"], "at least one run"),
    (["--env", "CartPole-v1"], "need continuous (Box) actions"),
    (["--set", "tau=2"], "must lie in (0, 1]"),
])
def test_reproduce_bad_input_fails_before_anything_starts(tmp_path, capsys, argv, message):
    assert main(["reproduce", "--out", str(tmp_path / "set"), "--algos", "ddpg", "--steps", "100", *argv]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "set").exists()


def test_committed_actor_is_the_trained_actor(tmp_path):
    from ddpg_sac_lite.evaluate import load_committed_actor
    agent, _ = train(make_config("td3", "Pendulum-v1", "quick", **dict(SMALL, total_steps=1000)), run_dir=tmp_path)
    loaded, step = load_committed_actor(tmp_path)
    assert step == 1000
    assert all(torch.equal(p, q) for p, q in zip(agent.actor.parameters(), loaded.actor.parameters()))


def test_a_run_on_device_auto_pauses_and_resumes(tmp_path):
    # "auto" names no torch device: the checkpoint must be read onto the device it resolves to
    cfg = make_config("ddpg", "Pendulum-v1", "quick", device="auto", **SMALL)
    train(cfg, run_dir=tmp_path / "full")
    train(cfg, run_dir=tmp_path / "part", pause_at=1300)
    train(cfg, run_dir=tmp_path / "part", resume=True)
    assert progress(tmp_path / "part").equals(progress(tmp_path / "full"))
    (tmp_path / "full" / "checkpoint.pt").unlink()  # finished without it: the committed actor comes back
    _, history = train(cfg, run_dir=tmp_path / "full", resume=True)
    assert history.equals(pd.read_csv(tmp_path / "full" / "progress.csv"))

"""Run directories: determinism, exact resume after kill -9, finished-run no-op, bad input, NaN guard, CLI."""
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pandas as pd
import pytest
import torch

from ddpg_sac_lite import CheckpointError, ConfigError, EnvError, TrainingDiverged, make_config, train
from ddpg_sac_lite.cli import main
from ddpg_sac_lite.config import Config
from ddpg_sac_lite.train import CHECKPOINT_PARTS, TIMING_COLUMNS, fcntl, lock_run_dir, unlock_run_dir

SMALL = dict(total_steps=3000, warmup_steps=500, eval_every=500, eval_episodes=2, checkpoint_every=400,
             hidden_sizes=(32, 32), batch_size=64)


def progress(run_dir) -> pd.DataFrame:
    return pd.read_csv(Path(run_dir) / "progress.csv").drop(columns=TIMING_COLUMNS)


@pytest.mark.parametrize("algo", ["ddpg", "sac"])
def test_same_seed_same_progress(tmp_path, algo):
    for name in "ab":
        train(make_config(algo, "Pendulum-v1", "quick", **SMALL), run_dir=tmp_path / name)
    a, b = progress(tmp_path / "a"), progress(tmp_path / "b")
    assert len(a) == 6 and a.equals(b)
    meta = json.loads((tmp_path / "a" / "config.json").read_text())
    assert {"package_version", "git_commit", "torch_version", "machine", "command"} <= set(meta)


def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    """A CLI run killed with SIGKILL mid-way, then resumed, writes the same progress file as a run never stopped."""
    args = ["--algo", "twin-ddpg", "--env", "Pendulum-v1", "--preset", "quick", "--seed", "3", "--no-progress"]
    args += [f"--set={k}={','.join(map(str, v)) if isinstance(v, tuple) else v}" for k, v in SMALL.items()]
    cmd = [sys.executable, "-m", "ddpg_sac_lite", "train", *args]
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
    subprocess.run(cmd + ["--run-dir", str(killed), "--resume"], check=True, capture_output=True)
    assert progress(killed).equals(progress(tmp_path / "full"))
    # resuming a finished run changes nothing, not even its record of segments
    before = {p.name: p.read_bytes() for p in killed.iterdir()}
    subprocess.run(cmd + ["--run-dir", str(killed), "--resume"], check=True, capture_output=True)
    assert {p.name: p.read_bytes() for p in killed.iterdir()} == before


def test_extending_a_finished_run_matches_a_longer_run(tmp_path):
    """A run of 2000 steps (an episode end) extended to 3000 equals a 3000-step run."""
    cfg = make_config("sac", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path / "full")
    train(cfg.replace(total_steps=2000), run_dir=tmp_path / "part")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an episode end on the eval_every grid: nothing to warn about
        train(cfg, run_dir=tmp_path / "part", resume=True)
    assert progress(tmp_path / "part").equals(progress(tmp_path / "full"))


@pytest.mark.parametrize("argv,message", [
    (["--env", "CartPole-v1"], "need continuous (Box) actions; choose a continuous-control environment such as "
                               "Pendulum-v1"),
    (["--env", "NoSuchEnv-v0"], "unknown or unavailable environment id 'NoSuchEnv-v0'"),
    (["--env", "NoSuchEnv-v0"], "use a registered gymnasium id with continuous actions, such as Walker2d-v4"),
    (["--set", "nosuchfield=1"], "unknown field"),
    (["--set", "tau=0"], "tau=0.0 must lie in (0, 1]"),
    (["--set", "tau=1.5"], "must lie in (0, 1]"),
    (["--set", "actor_lr=-1e-3"], "actor_lr=-0.001 must be positive"),
    (["--set", "batch_size=1000", "--set", "buffer_size=500"],
     "larger than buffer_size=500; lower batch_size or raise buffer_size"),
    (["--set", "tau"], "not of the form field=value"),
    (["--set", "algo=ddpg"], "chosen by --algo and --env"),
    (["--set", "env_id=Hopper-v4"], "chosen by --algo and --env"),
    (["--seed", "3", "--set", "seed=7"], "--seed 3 and --set seed=7 disagree; give only one of them"),
    (["--set", "hidden_sizes=-8,16"], "needs one or more positive widths"),
    (["--set", "hidden_sizes=8-16"], "comma-separated widths"),
    (["--seed", str(2**64 - 3)], "must be below 2**64 - 3: torch takes seeds below 2**64"),
    (["--pause-at", "0"], "--pause-at 0: give a step the runs should reach"),
    pytest.param(["--device", "cuda"], "sees no CUDA device; use --device cpu or auto",
                 marks=pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")),
])
def test_bad_input_clear_error_nothing_written(tmp_path, capsys, argv, message):
    run_dir = tmp_path / "run"
    code = main(["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--steps", "100",
                 "--run-dir", str(run_dir), "--no-progress", *argv])
    assert code != 0 and message in capsys.readouterr().err
    assert not run_dir.exists()


def test_the_largest_seed_allowed_trains(tmp_path):
    """The limit is torch's own, less the streams' offsets: the seed just below it is accepted and trains, well
    past the 2**32 that numpy's legacy seeding would stop at."""
    assert main(["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--steps", "100",
                 "--seed", str(2**64 - 4), "--run-dir", str(tmp_path / "run"), "--no-progress",
                 "--set", "eval_every=100", "--set", "warmup_steps=50", "--set", "eval_episodes=1"]) == 0
    assert progress(tmp_path / "run")["step"].max() == 100


def test_set_seed_is_the_run_seed(tmp_path):
    """--set seed=7 is the run's seed, as --seed 7 is: the command line's own default does not overwrite it."""
    common = ["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--steps", "200",
              "--no-progress", "--set", "eval_every=200", "--set", "warmup_steps=100"]
    assert main([*common, "--run-dir", str(tmp_path / "set"), "--set", "seed=7"]) == 0
    assert main([*common, "--run-dir", str(tmp_path / "flag"), "--seed", "7"]) == 0
    for name in ["set", "flag"]:
        assert json.loads((tmp_path / name / "config.json").read_text())["config"]["seed"] == 7
    assert progress(tmp_path / "set").equals(progress(tmp_path / "flag"))


def test_resume_keeps_the_runs_own_length_and_refuses_to_cut_it(tmp_path, capsys):
    """--resume without --steps continues a run to its own total_steps, not to the preset's; a smaller --steps
    on an unfinished run is refused and leaves the run as it was."""
    run = tmp_path / "run"
    common = ["train", "--algo", "ddpg", "--env", "Pendulum-v1", "--preset", "quick", "--run-dir", str(run),
              "--no-progress", "--set", "eval_every=200", "--set", "warmup_steps=100",
              "--set", "checkpoint_every=200"]
    assert main([*common, "--steps", "800", "--pause-at", "400", "--resume"]) == 0
    assert f"--resume: {run} holds no run yet; starting a new one there" in capsys.readouterr().err
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    assert main([*common, "--resume", "--steps", "600"]) == 2
    assert ("is at step 400 of its 800 steps, and --steps 600 would cut that budget short; resume with --steps 800, "
            "and use --pause-at STEP to stop earlier") in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    assert main([*common, "--resume"]) == 0  # the quick preset's total_steps is far longer than 800
    assert progress(run)["step"].max() == 800
    assert json.loads((run / "config.json").read_text())["config"]["total_steps"] == 800


@pytest.mark.skipif(fcntl is None, reason="no flock here (Windows): run directories go unlocked")
def test_a_run_directory_in_use_is_refused_and_free_again_after_a_failed_run(tmp_path, capsys):
    """One trainer per run directory: a second one stops with a clear error and changes nothing, and reproduce
    skips the run without touching its log; the lock is released when a run ends, even by an error, so that the
    run can then be resumed in the same process."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    run = tmp_path / "ddpg" / "seed0"
    train(cfg, run_dir=run, pause_at=400)
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    holder = lock_run_dir(run)  # as another process training in it would
    with pytest.raises(CheckpointError, match="is in use: another process is training in it. Wait for that one"):
        train(cfg, run_dir=run, resume=True)
    assert main(["reproduce", "--out", str(tmp_path), "--env", "Pendulum-v1", "--algos", "ddpg", "--seeds", "0",
                 "--steps", "3000"]) == 1
    assert f"skip ddpg seed 0: {run} is in use" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before  # no file written, no train.log either
    unlock_run_dir(holder)
    # a refusal inside the run directory releases it too, although its traceback keeps that trainer alive
    with pytest.raises(CheckpointError, match="already holds a run; pass --resume") as refused:
        train(cfg, run_dir=run)
    _, history = train(cfg, run_dir=run, resume=True)
    assert history["step"].max() == cfg.total_steps and refused.traceback


def test_a_checkpoint_without_a_part_is_reported_as_corrupt(tmp_path):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 800})
    train(cfg, run_dir=tmp_path / "run", pause_at=400)
    path = tmp_path / "run" / "checkpoint.pt"
    payload = torch.load(path, weights_only=False)
    # the list read_checkpoint checks is what _save_checkpoint writes, less the two flags read with .get
    assert set(payload) == set(CHECKPOINT_PARTS) | {"finished", "mid_episode"}
    torch.save({"agent": payload["agent"]}, path)
    with pytest.raises(CheckpointError, match="cannot be read .KeyError: .it has no step, optimizers, noise, "
                                              "buffer, loop, rng"):
        train(cfg, run_dir=tmp_path / "run", resume=True)


def test_pause_without_a_run_dir_is_refused(capsys):
    """A pause writes the checkpoint that a resume continues from: without a run directory there is none."""
    cfg = make_config("sac", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 400})
    with pytest.raises(ConfigError, match="pause_at needs a run_dir"):
        train(cfg, pause_at=200)


@pytest.mark.parametrize("argv,message", [
    (["--jobs", "0"], "--jobs 0: at least one run"),
    (["--set", "tau=5"], "tau=5.0 must lie in (0, 1]"),
    (["--set", "seed=3"], "reproduce sets seed of each run from --seeds"),
    (["--set", "total_steps=3"], "reproduce sets total_steps of each run from --steps"),
    (["--pause-at", "-5"], "--pause-at -5: give a step the runs should reach"),
    (["--env", "NoSuchEnv-v0"], "NoSuchEnv-v0"),
])
def test_reproduce_bad_input_fails_before_anything_starts(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    code = main(["reproduce", "--out", str(out), "--env", "Pendulum-v1", "--seeds", "0", "--steps", "600", *argv])
    assert code == 2 and message in capsys.readouterr().err
    assert not out.exists()


def test_plot_and_evaluate_bad_input(tmp_path, capsys):
    """An output the plot cannot write, a corrupt checkpoint and a broken config.json each get a clear error."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 900})
    train(cfg, run_dir=tmp_path / "run")
    run = str(tmp_path / "run")
    assert main(["plot", run, "--out", str(tmp_path / "no" / "x.png")]) == 2
    assert "does not exist; create it first" in capsys.readouterr().err
    assert main(["plot", run, "--out", str(tmp_path / "x.foo")]) == 2
    assert "must end in an image format" in capsys.readouterr().err
    assert main(["evaluate", run, "--episodes", "1", "--seed", "-1"]) == 2
    assert "--seed -1: the environment takes seeds >= 0" in capsys.readouterr().err
    ckpt = tmp_path / "run" / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    assert main(["evaluate", run, "--episodes", "1"]) == 2
    assert "is corrupt" in capsys.readouterr().err
    (tmp_path / "run" / "config.json").write_text("{not json")
    assert main(["evaluate", run]) == 2
    assert "is not a run's config.json (JSONDecodeError" in capsys.readouterr().err
    (tmp_path / "run" / "config.json").write_text('{"machine": {}}')  # valid JSON, no config in it
    for argv in (["evaluate", run], ["train", "--algo", "ddpg", "--run-dir", run, "--resume"]):
        assert main(argv) == 2
        assert "is not a run's config.json (KeyError" in capsys.readouterr().err


def test_resume_refuses_a_progress_file_that_lost_rows(tmp_path):
    """A progress.csv shorter than its checkpoint says (an older copy restored) would leave a gap: refused, and
    nothing in the run directory changes."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 800})
    train(cfg, run_dir=tmp_path / "run", pause_at=600)
    progress = tmp_path / "run" / "progress.csv"
    lines = progress.read_text().splitlines(keepends=True)
    progress.write_text("".join(lines[:-1]))
    before = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()}
    with pytest.raises(CheckpointError, match=f"has {len(lines) - 2} progress rows, but the checkpoint at step"):
        train(cfg, run_dir=tmp_path / "run", resume=True)
    assert {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()} == before


def test_extending_a_finished_run_records_its_new_length(tmp_path, capsys):
    """--resume with a larger --steps extends a finished run, and config.json then says how far it trains, so that
    verify can check the extension's rows."""
    # 400 and 800 are episode ends and progress rows, where an extension continues exactly
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 400, "eval_every": 200})
    train(cfg, run_dir=tmp_path / "run")
    train(cfg.replace(total_steps=800), run_dir=tmp_path / "run", resume=True)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["config"]["total_steps"] == 800
    train(cfg, run_dir=tmp_path / "run", resume=True)  # a shorter --steps leaves the finished run as it is
    assert json.loads((tmp_path / "run" / "config.json").read_text())["config"]["total_steps"] == 800
    assert main(["verify", str(tmp_path / "run"), "--steps", "800"]) == 0
    assert "rows up to step 800 are identical" in capsys.readouterr().out


def test_verify_of_a_partial_run_stops_at_its_last_row(tmp_path, capsys):
    """A paused run has rows only up to its pause: verify checks those by default and refuses to compare beyond."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 800, "eval_every": 200})
    train(cfg, run_dir=tmp_path / "run", pause_at=400)
    assert main(["verify", str(tmp_path / "run")]) == 0
    assert "the 2 rows up to step 400 are identical" in capsys.readouterr().out
    assert main(["verify", str(tmp_path / "run"), "--steps", "600"]) == 2
    assert "has progress rows only up to step 400" in capsys.readouterr().err


def test_cli_refuses_inputs_that_could_not_run(tmp_path, capsys):
    """Each of these once ran into a traceback, a nan or a silently ignored flag."""
    cases = [
        (["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--resume"],
         "resume needs a run_dir (--run-dir)"),
        (["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--seed", "-1"],
         "seed=-1 must be >= 0"),
        (["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--set", "alpha=0"],
         "alpha=0.0: SAC keeps its temperature as log(alpha), so alpha must be positive"),
        (["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--set", "actor_lr=nan"],
         "actor_lr=nan: every number must be finite"),
        (["reproduce", "--out", str(tmp_path / "x"), "--env", "Pendulum-v1", "--seeds", "-1"],
         "seed=-1 must be >= 0"),
        (["reproduce", "--out", str(tmp_path / "x"), "--env", "Pendulum-v1", "--steps", "0"],
         "total_steps=0 must be positive"),
        (["reproduce", "--out", str(tmp_path / "x"), "--env", "Pendulum-v1", "--every", "15000"],
         "--every 15000: a round must end on a progress row"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("override,message", [
    ({"hidden_sizes": 256}, "hidden_sizes=256: expected a list of layer widths"),
    ({"batch_size": "256"}, "batch_size='256': expected a value of type int"),
    ({"batch_size": 2.5}, "batch_size=2.5: expected a value of type int"),
    ({"tau": True}, "tau=True: expected a value of type float"),
    ({"autotune_alpha": 1}, "autotune_alpha=1: expected a value of type bool"),
])
def test_a_value_of_the_wrong_type_is_a_config_error(override, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace(".", r"\.")):
        make_config("sac", "Pendulum-v1", "quick", **override)


def test_verify_and_a_corrupt_actor(tmp_path, capsys):
    """verify retrains no further than the run's config says; a corrupt actor.pt is a CheckpointError."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 900})
    train(cfg, run_dir=tmp_path)
    assert main(["verify", str(tmp_path), "--steps", "5000"]) == 2
    assert "trains 900 steps, and verify retrains at most those; pass --steps 900 or less" in capsys.readouterr().err
    (tmp_path / "checkpoint.pt").unlink()
    (tmp_path / "actor.pt").write_bytes(b"not a checkpoint")
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "actor.pt cannot be read" in capsys.readouterr().err


def test_unknown_algo_is_rejected(capsys):
    with pytest.raises(SystemExit) as e:
        main(["train", "--algo", "ppo"])
    assert e.value.code != 0 and "invalid choice: 'ppo'" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="unknown algorithm"):
        make_config("ppo")


def test_resume_with_other_config_refused_and_run_untouched(tmp_path):
    cfg = make_config("sac", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 900})
    train(cfg, run_dir=tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(CheckpointError, match="another config .*tau"):
        train(cfg.replace(tau=0.01), run_dir=tmp_path, resume=True)
    ddpg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 900})
    with pytest.raises(CheckpointError, match="holds a sac run on Pendulum-v1, not ddpg on Pendulum-v1; resume it "
                                              "with its own --algo and --env"):
        train(ddpg, run_dir=tmp_path, resume=True)
    with pytest.raises(CheckpointError, match="already holds a run"):
        train(cfg, run_dir=tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_run_stored_before_flush_denormals_existed_resumes_without_the_flush(tmp_path):
    """Its config.json has no flush_denormals: it trained without the flush, and only that retrains it exactly."""
    assert make_config("sac").flush_denormals and not Config.from_run(make_config("sac").to_dict()
                                                                     | {"flush_denormals": False}).flush_denormals
    cfg = make_config("sac", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 1000, "flush_denormals": False})
    train(cfg, run_dir=tmp_path)
    meta = json.loads((tmp_path / "config.json").read_text())
    del meta["config"]["flush_denormals"]
    (tmp_path / "config.json").write_text(json.dumps(meta))
    assert Config.from_run(meta["config"]) == cfg
    with pytest.raises(CheckpointError, match="another config .flush_denormals: run has False, asked True"):
        train(cfg.replace(flush_denormals=True, total_steps=1500), run_dir=tmp_path, resume=True)
    train(cfg.replace(total_steps=1500), run_dir=tmp_path, resume=True)
    assert progress(tmp_path)["step"].max() == 1500


def test_corrupt_checkpoint_is_reported(tmp_path):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 900})
    train(cfg, run_dir=tmp_path)
    ckpt = tmp_path / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="corrupt"):
        train(cfg.replace(total_steps=1800), run_dir=tmp_path, resume=True)


def test_a_failed_checkpoint_write_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    """A write that fails halfway (disk full, a kill) leaves the previous checkpoint.pt as it was, and no
    temporary file; the run then resumes from that checkpoint as if nothing had happened."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 1800})
    train(cfg, run_dir=tmp_path, pause_at=600)
    before = (tmp_path / "checkpoint.pt").read_bytes()
    real_save = torch.save

    def save_half_then_fail(obj, f, *args, **kwargs):
        f.write(b"half a checkpoint")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(torch, "save", save_half_then_fail)
    with pytest.raises(OSError, match="No space left"):
        train(cfg, run_dir=tmp_path, resume=True)
    assert (tmp_path / "checkpoint.pt").read_bytes() == before
    assert not list(tmp_path.glob("*.tmp"))
    monkeypatch.setattr(torch, "save", real_save)
    train(cfg, run_dir=tmp_path, resume=True)
    train(cfg, run_dir=tmp_path / "whole")
    assert progress(tmp_path).equals(progress(tmp_path / "whole"))


def train_poisoned_sac(tmp_path, monkeypatch, poison, message):
    """Train SAC with poison(agent, stats, n) applied after its n-th update; it must stop with `message` and keep
    the checkpoint of step 1200, finite (updates start after the 500 warm-up steps, one per step, and checkpoints
    follow every 400 steps)."""
    from ddpg_sac_lite.sac import SAC
    cfg = make_config("sac", "Pendulum-v1", "quick", **SMALL)
    real_update, calls = SAC.update, {"n": 0}

    def poisoned(self, batch):
        calls["n"] += 1
        stats = real_update(self, batch)
        poison(self, stats, calls["n"])
        return stats
    monkeypatch.setattr(SAC, "update", poisoned)
    with pytest.raises(TrainingDiverged, match=message):
        train(cfg, run_dir=tmp_path)
    payload = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert payload["step"] == 1200
    assert all(torch.isfinite(v).all() for v in payload["agent"].values())


def test_nan_stops_run_and_keeps_last_good_checkpoint(tmp_path, monkeypatch):
    def nan_loss(agent, stats, n):
        if n >= 1000:  # update 1000 happens at step 1500, after the checkpoints at 400, 800 and 1200
            stats["critic_loss"] = torch.tensor(float("nan"))
    train_poisoned_sac(tmp_path, monkeypatch, nan_loss, r"critic_loss became NaN/Inf between step \d+ and step \d+")


def test_nan_weights_are_never_checkpointed(tmp_path, monkeypatch):
    """A step can write NaN into the weights while the logged loss, computed before it, is finite."""
    def nan_weight(agent, stats, n):
        if n == 1100:  # the last update before the checkpoint at step 1600
            with torch.no_grad():
                agent.critic.weights[0][0, 0, 0] = float("nan")
    train_poisoned_sac(tmp_path, monkeypatch, nan_weight,
                       r"critic\.weights\.0 became NaN/Inf at step 1600; .*step 1200")


@pytest.mark.parametrize("steps,reasons", [
    (2100, ["ended mid-episode", "off the eval_every grid"]),  # Pendulum's episodes last 200 steps
    (2200, ["off the eval_every grid"]),                       # an episode end; eval_every is 500
])
def test_extending_a_run_that_cannot_continue_exactly_warns(tmp_path, steps, reasons):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": steps})
    train(cfg, run_dir=tmp_path)
    with pytest.warns(UserWarning, match=f"finished at step {steps}") as caught:
        train(cfg.replace(total_steps=2500), run_dir=tmp_path, resume=True)
    message = str(caught[0].message)
    assert all(r in message for r in reasons) and ("mid-episode" in message) == ("ended mid-episode" in reasons)
    # resuming the finished run without extending it is silent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        train(cfg.replace(total_steps=2500), run_dir=tmp_path, resume=True)


def test_cli_plot_and_evaluate(tmp_path, capsys):
    assert main(["train", "--algo", "sac", "--env", "Pendulum-v1", "--preset", "quick", "--steps", "1000",
                 "--run-dir", str(tmp_path / "r"), "--no-progress", "--set", "eval_every=500"]) == 0
    assert main(["plot", str(tmp_path / "r"), "--out", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.png").stat().st_size > 10_000
    from ddpg_sac_lite.plotting import plot_runs
    fig = plot_runs([tmp_path / "r"])  # the figure itself: the return panels draw the run's curve
    train_panel, test_panel, *loss_panels = fig.axes
    assert len(train_panel.get_lines()) == len(test_panel.get_lines()) == 1
    assert not any(ax.has_data() for ax in loss_panels)  # the quick preset's 1000-step warm-up: no update yet
    assert main(["evaluate", str(tmp_path / "r"), "--episodes", "2"]) == 0
    assert "test return" in capsys.readouterr().out
    # by default with the run's own test episodes: a finished run's last test_return, to the printed digit
    last = pd.read_csv(tmp_path / "r" / "progress.csv").iloc[-1]
    episodes = json.loads((tmp_path / "r" / "config.json").read_text())["config"]["eval_episodes"]
    assert main(["evaluate", str(tmp_path / "r")]) == 0
    assert (f"test return {last['test_return']:.1f} ± {last['test_return_std']:.1f} over {episodes} episodes"
            in capsys.readouterr().out)
    assert main(["evaluate", str(tmp_path / "r"), "--episodes", "0"]) == 2
    assert "needs at least one test episode" in capsys.readouterr().err


def test_reproduce_is_idempotent(tmp_path, capsys):
    """reproduce starts what is missing; run again on finished results, it reports them finished and trains nothing."""
    argv = ["reproduce", "--out", str(tmp_path), "--env", "Pendulum-v1", "--algos", "sac", "ddpg", "--seeds", "0",
            "--steps", "400", "--jobs", "2", "--set", "hidden_sizes=16,16", "--set", "warmup_steps=200",
            "--set", "eval_every=200", "--set", "eval_episodes=1", "--set", "batch_size=32"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert first.count("start ") == 2 and first.count("finished") == 2
    before = {p: p.read_bytes() for p in tmp_path.rglob("progress.csv")}
    assert main(argv) == 0
    second = capsys.readouterr().out
    assert "start " not in second and second.count(" finished ") == 2  # the table, once: nothing to advance
    assert "nothing left to train: all 2 runs have reached 400 steps" in second
    assert main([*argv, "--every", "200"]) == 0  # rounds that every run has passed are skipped, silently
    third = capsys.readouterr().out
    assert "start " not in third and third.count(" finished ") == 2
    assert {p: p.read_bytes() for p in tmp_path.rglob("progress.csv")} == before


def test_reproduce_names_the_log_of_a_failed_run(tmp_path, capsys):
    """A run that fails in its own process is reported with its log file and the log's last line, the reason."""
    run_dir = tmp_path / "sac" / "seed0"
    run_dir.mkdir(parents=True)
    other = make_config("sac", "Pendulum-v1", "paper", tau=0.01, threads=1, total_steps=400)
    (run_dir / "config.json").write_text(json.dumps({"config": other.to_dict()}))
    assert main(["reproduce", "--out", str(tmp_path), "--env", "Pendulum-v1", "--algos", "sac", "--seeds", "0",
                 "--steps", "400"]) == 1
    out = capsys.readouterr().out
    assert f"its log, {run_dir / 'train.log'}, ends: error: --resume:" in out
    assert "another config (tau: run has 0.01, asked 0.005)" in out


def test_reproduce_refuses_runs_without_checkpoint(tmp_path, capsys):
    """A partial run past its first checkpoint whose checkpoint.pt is missing (as in a clone: checkpoints are not
    committed) is reported as stopped, with no ETA, and reproduce refuses to start before touching anything."""
    common = ["--out", str(tmp_path), "--env", "Pendulum-v1", "--algos", "ddpg", "--seeds", "0", "--steps", "800",
              "--set", "hidden_sizes=16,16", "--set", "warmup_steps=200", "--set", "eval_every=200",
              "--set", "eval_episodes=1", "--set", "batch_size=32", "--set", "checkpoint_every=200"]
    assert main(["reproduce", *common, "--pause-at", "400"]) == 0
    run = tmp_path / "ddpg" / "seed0"
    (run / "checkpoint.pt").unlink()
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    capsys.readouterr()
    assert main(["reproduce", *common, "--status"]) == 0
    status = capsys.readouterr().out
    assert " stopped " in status and "nan" in status.splitlines()[1] and "no checkpoint.pt" in status
    assert main(["reproduce", *common]) == 2
    err = capsys.readouterr().err
    assert "ddpg seed 0 cannot continue" in err and "new --out" in err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_reproduce_in_rounds_advances_all_runs_together(tmp_path, capsys):
    """--every: every run reaches each round's step before any goes further; the result is an uninterrupted run's."""
    common = ["--env", "Pendulum-v1", "--algos", "sac", "ddpg", "--seeds", "0", "--steps", "1200", "--jobs", "1",
              "--set", "hidden_sizes=16,16", "--set", "warmup_steps=200", "--set", "eval_every=200",
              "--set", "eval_episodes=1", "--set", "batch_size=32"]
    assert main(["reproduce", "--out", str(tmp_path / "whole"), *common]) == 0
    capsys.readouterr()
    assert main(["reproduce", "--out", str(tmp_path / "rounds"), "--every", "600", *common]) == 0
    out = capsys.readouterr().out
    assert out.count("start ") == 4  # two runs, two rounds
    order = [line.split(":")[0] for line in out.splitlines() if line.startswith("start ")]
    assert order[:2] == ["start sac seed 0", "start ddpg seed 0"]  # round 1: no timings yet, the given order
    at_600 = {a: pd.read_csv(tmp_path / "rounds" / a / "seed0" / "progress.csv").set_index("step").loc[600, "wall_time_s"]
              for a in ["sac", "ddpg"]}
    assert order[2] == f"start {max(at_600, key=at_600.get)} seed 0"  # round 2: the slower run first
    for algo in ["sac", "ddpg"]:
        assert progress(tmp_path / "rounds" / algo / "seed0").equals(progress(tmp_path / "whole" / algo / "seed0"))
    assert main(["reproduce", "--out", str(tmp_path / "x"), "--every", "0", *common]) == 2


def test_pause_then_resume_equals_uninterrupted(tmp_path):
    """--pause-at, which `reproduce` uses to advance runs in turns, stops at an episode end and resumes exactly."""
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **SMALL)
    train(cfg, run_dir=tmp_path / "full")
    _, paused = train(cfg, run_dir=tmp_path / "part", pause_at=1100)
    assert paused["step"].max() == 1000 and not (tmp_path / "part" / "actor.pt").read_bytes() == b""
    train(cfg, run_dir=tmp_path / "part", resume=True)
    assert progress(tmp_path / "part").equals(progress(tmp_path / "full"))
    segments = (tmp_path / "part" / "segments.jsonl").read_text().splitlines()
    assert [json.loads(s)["from_step"] for s in segments] == [0, 1200]


def test_resume_without_checkpoint_refuses_to_overwrite_progress(tmp_path):
    """A committed run directory (progress.csv, no checkpoint.pt) is never silently restarted over its data."""
    cfg = make_config("sac", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 1000})
    train(cfg, run_dir=tmp_path)
    (tmp_path / "checkpoint.pt").unlink()
    before = (tmp_path / "progress.csv").read_bytes()
    with pytest.raises(CheckpointError, match="no checkpoint.pt"):
        train(cfg.replace(total_steps=2000), run_dir=tmp_path, resume=True)
    assert (tmp_path / "progress.csv").read_bytes() == before


def test_committed_actor_is_the_trained_actor(tmp_path):
    """What a clone gets (actor.pt alone) acts like the finished run's agent; load_agent falls back to it."""
    from ddpg_sac_lite.train import load_agent, load_committed_actor
    cfg = make_config("sac", "Pendulum-v1", "quick", **dict(SMALL, total_steps=1000))
    trained, _ = train(cfg, run_dir=tmp_path)
    (tmp_path / "checkpoint.pt").unlink()  # checkpoints stay out of git
    agent, step = load_committed_actor(tmp_path)
    obs = torch.randn(4, 3)
    assert step == 1000 and torch.equal(agent.act(obs), trained.act(obs))
    assert torch.equal(load_agent(tmp_path).act(obs), trained.act(obs))
    (tmp_path / "actor.pt").unlink()
    with pytest.raises(CheckpointError, match="train it first"):
        load_committed_actor(tmp_path)


def test_verify_retrains_a_prefix_and_finds_a_changed_number(tmp_path, capsys):
    train(make_config("ddpg", "Pendulum-v1", "quick", **SMALL), run_dir=tmp_path)
    assert main(["verify", str(tmp_path), "--steps", "1000"]) == 0
    assert "the 2 rows up to step 1,000 are identical" in capsys.readouterr().out
    rows = pd.read_csv(tmp_path / "progress.csv")
    rows.loc[rows["step"] == 1000, "test_return"] += 1.0  # a hand-edited number
    rows.to_csv(tmp_path / "progress.csv", index=False)
    assert main(["verify", str(tmp_path), "--steps", "1000"]) == 1
    assert "first difference at step 1,000, column test_return" in capsys.readouterr().out
    assert main(["verify", str(tmp_path), "--steps", "100"]) == 2  # no row to compare: a clear error


def test_render_frames_shows_one_episode_the_same_on_every_call():
    """The book's frame strips: one episode (no reset mid-strip), reproducible for the random policy, and an actor
    that requires gradients is run without autograd."""
    from ddpg_sac_lite import make_env
    from ddpg_sac_lite.evaluate import render_frames
    from ddpg_sac_lite.train import make_agent
    os.environ.setdefault("MUJOCO_GL", "egl")
    a, b = (render_frames(None, "Walker2d-v4", n_frames=3, every=2, seed=1) for _ in range(2))
    assert len(a) == 3 and all((x == y).all() for x, y in zip(a, b))
    env = make_env("Walker2d-v4")  # the same seeded random episode, without rendering: how long it lasts
    env.reset(seed=1)
    env.action_space.seed(1)
    length, done = 0, False
    while not done:
        length, done = length + 1, any(env.step(env.action_space.sample())[2:4])
    assert len(render_frames(None, "Walker2d-v4", n_frames=length + 50, every=1, seed=1)) == length
    agent = make_agent(make_config("ddpg", "Walker2d-v4", "quick"), 17, 6)
    assert len(render_frames(agent, "Walker2d-v4", n_frames=2, every=5)) == 2


def test_make_config_warns_of_settings_the_algorithm_ignores():
    """SAC has no exploration noise and DDPG no temperature: a value given to such a field is stored and changes
    nothing, so make_config says so; the presets themselves set none."""
    with pytest.warns(UserWarning, match=r"^sac does not use noise_sigma=0.3 here: stored in the config, it changes"):
        make_config("sac", "Pendulum-v1", "quick", noise_sigma=0.3)
    with pytest.warns(UserWarning, match=r"^ddpg does not use alpha=0.2, actor_q='q1' here:"):
        make_config("ddpg", "Pendulum-v1", "quick", actor_q="q1", alpha=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for algo in ["ddpg", "twin-ddpg", "sac"]:
            for preset in ["paper", "quick"]:
                make_config(algo, "Walker2d-v4", preset)
        make_config("twin-ddpg", "Walker2d-v4", actor_q="q1")  # twin DDPG's actor does use it
        make_config("sac", "Walker2d-v4", autotune_alpha=True, target_entropy=-3.0)  # a learned alpha reads it
    # what a setting reads can depend on another: a fixed alpha needs no target, Gaussian noise no OU rate
    with pytest.warns(UserWarning, match=r"^sac does not use target_entropy=-3.0 here"):
        make_config("sac", "Walker2d-v4", target_entropy=-3.0)
    with pytest.warns(UserWarning, match=r"^ddpg does not use noise_theta=0.3 here"):
        make_config("ddpg", "Pendulum-v1", "quick", noise_theta=0.3)


def test_reproduce_rounds_start_the_slowest_run_first(tmp_path, capsys, monkeypatch):
    """In a round, runs start in the order of their logged seconds per step, slowest first, whatever order
    --algos lists them in (here the second-listed run is the slower one)."""
    from ddpg_sac_lite import cli
    for algo, wall in [("sac", 10.0), ("ddpg", 30.0)]:
        d = tmp_path / algo / "seed0"
        d.mkdir(parents=True)
        (d / "config.json").write_text(json.dumps({"config": make_config(algo, "Pendulum-v1", "paper").to_dict()}))
        row = {c: 0.0 for c in cli.TIMING_COLUMNS} | {"step": 200, "test_return": -1000.0, "wall_time_s": wall}
        pd.DataFrame([row]).to_csv(d / "progress.csv", index=False)
        (d / "checkpoint.pt").write_bytes(b"")  # resumable: the state that run_status reads, not trained
    started = []
    monkeypatch.setattr(cli, "_advance", lambda todo, args, pause_at: started.append([a for a, _, _ in todo]) or 0)
    assert main(["reproduce", "--out", str(tmp_path), "--env", "Pendulum-v1", "--algos", "sac", "ddpg",
                 "--seeds", "0", "--steps", "20000", "--every", "10000"]) == 0
    assert started[0] == ["ddpg", "sac"]


def test_a_run_stopped_before_its_first_checkpoint_is_not_called_lost(tmp_path):
    """The first checkpoint comes at the first episode end at or after checkpoint_every; a progress row past
    checkpoint_every written before that episode ended does not mean a checkpoint existed."""
    from ddpg_sac_lite.train import checkpoint_lost

    def rows(*pairs):
        (tmp_path / "progress.csv").write_text("step,episode\n" + "".join(f"{s},{e}\n" for s, e in pairs))
    rows((50, 0), (100, 0), (150, 0))  # checkpoint_every=120, the first episode ends at 200
    assert not checkpoint_lost(tmp_path, 120)
    rows((50, 0), (100, 0), (150, 0), (250, 1))  # an episode ended after the row at 150: checkpointed
    assert checkpoint_lost(tmp_path, 120)
    # checkpoint_every=150: the episode counted at 200 ended after 100, before or after 150; the rows cannot
    # tell, and the run is refused either way (the safe side)
    rows((100, 0), (200, 1), (300, 1))
    assert checkpoint_lost(tmp_path, 150)
    (tmp_path / "checkpoint.pt").write_bytes(b"")
    assert not checkpoint_lost(tmp_path, 120)


def test_resuming_a_run_stopped_before_its_first_checkpoint_restarts_it_and_says_so(tmp_path):
    cfg = make_config("ddpg", "Pendulum-v1", "quick", **{**SMALL, "total_steps": 600, "checkpoint_every": 550})
    train(cfg, run_dir=tmp_path)
    whole = progress(tmp_path)
    (tmp_path / "checkpoint.pt").unlink()
    rows = (tmp_path / "progress.csv").read_text().splitlines(keepends=True)
    (tmp_path / "progress.csv").write_text("".join(rows[:2]))  # stopped at its first row, step 500 < 600
    # the first checkpoint comes at the episode end at 600, after the only row left (step 500)
    with pytest.warns(UserWarning, match="stopped before its first checkpoint, so it restarts from step 0"):
        train(cfg, run_dir=tmp_path, resume=True)
    assert progress(tmp_path).equals(whole)

"""The training loop shared by all three algorithms, with its run directory, checkpoints and exact resume.

A run directory holds config.json (the config and where it ran), segments.jsonl (the commit and machine of every
start and resume), progress.csv (one row every eval_every steps),
checkpoint.pt (everything needed to continue bit for bit) and, when finished, actor.pt (final actor weights). One
trainer at a time holds a lock on the directory itself.
Checkpoints are taken at episode ends, so the environment's only state to save is its random generator. The one
exception is the last checkpoint of a run that reaches total_steps mid-episode. Extending a finished run (--resume
with more --steps) repeats a run trained that long at once only if it ended at an episode end on the eval_every
grid (its last progress row restarts the averaging window); otherwise the extension warns. Checkpoints written
before these two facts were recorded extend silently.
"""
from __future__ import annotations

import io
import json
try:
    import fcntl
except ImportError:  # Windows: run directories go unlocked
    fcntl = None
import math
import os
import platform
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import torch

from . import __version__
from .agent import UpdateSettingWarning
from .numerics import has_amx
from .buffer import ReplayBuffer
from .config import Config, ConfigError, resolve_device
from .ddpg import DDPG
from .envs import ActionScaler, make_env
from .evaluate import evaluate
from .sac import SAC

COLUMNS = ["step", "episode", "train_return", "test_return", "test_return_std", "critic_loss", "actor_loss",
           "q_mean", "alpha", "entropy", "q_pred", "mc_return", "updates", "updates_per_s", "wall_time_s"]
TIMING_COLUMNS = ["updates_per_s", "wall_time_s"]
"""Wall-clock columns: the only ones that differ between two runs of the same seed."""


class TrainingDiverged(RuntimeError):
    """A loss or a weight became NaN or infinite; the last good checkpoint is kept."""


class CheckpointError(RuntimeError):
    """A checkpoint or run directory that cannot be used; the message says what to do."""


def make_agent(config: Config, obs_dim: int, act_dim: int):
    return (SAC if config.algo == "sac" else DDPG)(config, obs_dim, act_dim)


def agent_optimizers(agent) -> dict:
    """{name: optimizer} of an agent, as a checkpoint stores them (SAC's temperature has one only when learned)."""
    names = ["actor_optimizer", "critic_optimizer", "alpha_optimizer"]
    return {n: getattr(agent, n) for n in names if hasattr(agent, n)}


def machine_info() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"hostname": platform.node(), "cpu": cpu, "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "torch": torch.__version__,
            "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
            "amx": has_amx()}  # whether precision='bf32' rounds anything here


def git_commit() -> str | None:
    root = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        # results/ holds run data that changes while runs go on; only code makes a commit "dirty"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!results"], cwd=root,
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if sha.returncode != 0:
        return None
    return sha.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)


def atomic_write(path: Path, write: Callable[[io.BufferedWriter], None]) -> None:
    """Write to a temporary file beside `path`, then rename it over `path`: readers never see a partial file."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)  # what a failed write left, if anything


def lock_run_dir(run_dir: Path) -> int | None:
    """Lock run_dir until unlock_run_dir(the returned descriptor): a second trainer on the same run directory stops
    with a clear error instead of interleaving its rows and checkpoints with the first one's. The lock is on the
    directory itself, so it writes no file; a process that dies lets go of it. None where there is no flock."""
    run_dir.mkdir(parents=True, exist_ok=True)
    if fcntl is None:
        return None
    fd = os.open(run_dir, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        if isinstance(e, BlockingIOError):
            raise CheckpointError(f"{run_dir} is in use: another process is training in it. Wait for that one "
                                  "to end, or choose another --run-dir") from None
        raise
    return fd


def unlock_run_dir(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)


@dataclass
class LoopState:
    """The loop's counters and the sums of the current logging window (all small, all checkpointed)."""
    step: int = 0
    episode: int = 0
    updates: int = 0
    wall_time_s: float = 0.0
    last_checkpoint_step: int = 0
    rows: int = 0
    window_returns: list = field(default_factory=list)
    window_stats: dict = field(default_factory=dict)
    window_updates: int = 0
    window_update_time: float = 0.0


def checkpoint_lost(run_dir: Path, checkpoint_every: int) -> bool:
    """No checkpoint.pt, although the run may have written one: it cannot continue exactly. The first checkpoint is
    written at the first episode end at or after checkpoint_every, so the run counts as checkpointed once a row at
    or beyond that step counts more episodes than the last row before it (an episode that ended in between may
    have ended before checkpoint_every: then the run is refused, the safe side). A run whose rows past
    checkpoint_every count no new episode was never checkpointed, and --resume restarts it from step 0, which
    retrains its rows exactly."""
    progress = run_dir / "progress.csv"
    if (run_dir / "checkpoint.pt").exists() or not progress.exists():
        return False
    rows = pd.read_csv(progress, usecols=["step", "episode"])
    before = rows.loc[rows["step"] < checkpoint_every, "episode"]
    episodes_before = before.iloc[-1] if len(before) else 0
    return bool((rows.loc[rows["step"] >= checkpoint_every, "episode"] > episodes_before).any())


class Trainer:
    """Owns the environment, agent, buffer and run directory of one run. `train()` below is the usual entry."""

    def __init__(self, config: Config, run_dir: str | Path | None = None,
                 resume: bool = False, callback: Callable[[dict], None] | None = None,
                 progress_bar: bool = False):
        self.config = config.validate()
        if resume and run_dir is None:
            raise ConfigError("resume needs a run_dir (--run-dir): it continues the run stored there")
        self.device = resolve_device(config.device)
        self.env = make_env(config.env_id)  # raises before anything is written
        self.eval_env = make_env(config.env_id)
        self.callback, self.progress_bar = callback, progress_bar
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.history: list[dict] = []
        torch.set_num_threads(config.threads)
        seeds = config.stream_seeds()
        torch.manual_seed(seeds["torch"])
        obs_dim = self.env.observation_space.shape[0]
        act_dim = self.env.action_space.shape[0]
        self.scaler = ActionScaler(self.env.action_space)
        self.agent = make_agent(config, obs_dim, act_dim).to(self.device)
        self.buffer = ReplayBuffer(obs_dim, act_dim, config.buffer_size,
                                   seed=seeds["replay"], device=self.device)
        self.action_rng = np.random.default_rng(seeds["warmup"])
        self.state = LoopState()
        self.obs, _ = self.env.reset(seed=seeds["env"])
        self.episode_return = 0.0
        self._lock = None
        if self.run_dir is not None:
            self._lock = lock_run_dir(self.run_dir)
            try:
                self._open_run_dir(resume)
            except BaseException:
                self.close()
                raise

    def close(self) -> None:
        """Let go of the run directory, for another trainer to continue it."""
        unlock_run_dir(self._lock)
        self._lock = None

    # ---- run directory ----
    @property
    def checkpoint_path(self) -> Path:
        return self.run_dir / "checkpoint.pt"

    def _open_run_dir(self, resume: bool) -> None:
        config_path = self.run_dir / "config.json"
        if config_path.exists():
            if not resume:
                raise CheckpointError(f"{self.run_dir} already holds a run; pass --resume to continue it, "
                                      "or choose another --run-dir")
            meta = read_meta(self.run_dir)
            stored = Config.from_run(meta["config"]).to_dict()
            mine = self.config.to_dict()
            differ = sorted(k for k in set(stored) | set(mine)
                            if k != "total_steps" and stored.get(k) != mine.get(k))
            if "algo" in differ or "env_id" in differ:  # another experiment: its other fields say nothing
                raise CheckpointError(f"--resume: {self.run_dir} holds a {stored.get('algo')} run on "
                                      f"{stored.get('env_id')}, not {mine.get('algo')} on {mine.get('env_id')}; "
                                      "resume it with its own --algo and --env, or choose another --run-dir")
            if differ:
                detail = ", ".join(f"{k}: run has {stored.get(k)!r}, asked {mine.get(k)!r}" for k in differ)
                raise CheckpointError(f"--resume: {self.run_dir} holds a run with another config ({detail}); "
                                      "resume with the run's own settings or choose another --run-dir")
            if self.checkpoint_path.exists():
                self._load_checkpoint(stored["total_steps"])
                if self.config.total_steps > stored["total_steps"]:  # an extension
                    meta["config"]["total_steps"] = self.config.total_steps
                    atomic_write(config_path, lambda f: f.write(json.dumps(meta, indent=2).encode()))
                if self.state.step < self.config.total_steps:  # a finished run trains no segment
                    self._log_segment()
                return
            if checkpoint_lost(self.run_dir, self.config.checkpoint_every):
                logged = pd.read_csv(self.run_dir / "progress.csv")["step"].max()
                raise CheckpointError(f"--resume: {self.run_dir} has progress up to step {int(logged)} but no "
                                      "checkpoint.pt (checkpoints are not committed to git), so it cannot continue "
                                      "exactly. To retrain it from step 0 with the same seed, move the directory "
                                      "away and rerun")
            if (self.run_dir / "progress.csv").exists():
                warnings.warn(f"--resume: {self.run_dir} stopped before its first checkpoint, so it restarts from "
                              "step 0 (the same seed retrains its rows exactly)", stacklevel=3)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        meta = {"config": self.config.to_dict(), "package_version": __version__, "git_commit": git_commit(),
                "torch_version": torch.__version__, "machine": machine_info(), "command": sys.argv,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write(config_path, lambda f: f.write(json.dumps(meta, indent=2).encode()))
        atomic_write(self.run_dir / "progress.csv", lambda f: f.write((",".join(COLUMNS) + "\n").encode()))
        (self.run_dir / "segments.jsonl").unlink(missing_ok=True)
        self._log_segment()

    def _log_segment(self) -> None:
        """segments.jsonl: one line per start or resume, with the code and machine that ran from that step on."""
        line = {"from_step": self.state.step, "git_commit": git_commit(), "package_version": __version__,
                "machine": machine_info(), "command": sys.argv, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        with open(self.run_dir / "segments.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")

    def _save_checkpoint(self, mid_episode: bool = False) -> None:
        # a finite loss can still be followed by an optimizer step that writes NaN into the weights
        bad = [name for name, p in self.agent.named_parameters() if not torch.isfinite(p).all()]
        if bad:
            raise TrainingDiverged(self._diverged(bad, f"at step {self.state.step}"))
        self._update_wall_time()
        self.state.last_checkpoint_step = self.state.step
        agent = self.agent
        payload = {
            "step": self.state.step,
            "finished": self.state.step >= self.config.total_steps,
            "mid_episode": mid_episode,
            "agent": agent.state_dict(),
            "optimizers": {name: opt.state_dict() for name, opt in agent_optimizers(self.agent).items()},
            "noise": agent.noise.state_dict() if hasattr(agent, "noise") else None,
            "buffer": self.buffer.state_dict(),
            "loop": self.state.__dict__,
            "rng": {"torch": torch.get_rng_state(), "action": self.action_rng.bit_generator.state,
                    "env": self.env.unwrapped.np_random.bit_generator.state,
                    "cuda": torch.cuda.get_rng_state_all() if self.device.type == "cuda" else None},
        }
        atomic_write(self.checkpoint_path, lambda f: torch.save(payload, f))

    def _load_checkpoint(self, budget: int) -> None:
        """budget: the run's own total_steps, which a resume of an unfinished run may keep or grow, not cut."""
        payload = read_checkpoint(self.checkpoint_path, self.agent, self.device)
        if not payload.get("finished") and self.config.total_steps < budget:
            raise ConfigError(f"--resume: {self.run_dir} is at step {payload['step']} of its {budget:,} steps, and "
                              f"--steps {self.config.total_steps} would cut that budget short; resume with --steps "
                              f"{budget}, and use --pause-at STEP to stop earlier")
        for name, opt in agent_optimizers(self.agent).items():
            opt.load_state_dict(payload["optimizers"][name])
        if payload["noise"] is not None:
            self.agent.noise.load_state_dict(payload["noise"])
        self.buffer.load_state_dict(payload["buffer"])
        self.state = LoopState(**payload["loop"])
        step = self.state.step
        if payload.get("finished") and self.config.total_steps > step:
            reasons = ((["it ended mid-episode, and the extension starts a fresh episode"]
                        if payload.get("mid_episode") else [])
                       + (["its last progress row, off the eval_every grid, restarted the averaging window"]
                          if step % self.config.eval_every else []))
            if reasons:
                warnings.warn(f"{self.run_dir} finished at step {step}, and {' and '.join(reasons)}: its rows "
                              f"from here on differ from those of a run trained to {self.config.total_steps} "
                              "steps at once", stacklevel=2)
        torch.set_rng_state(payload["rng"]["torch"])
        if payload["rng"]["cuda"] is not None:
            torch.cuda.set_rng_state_all(payload["rng"]["cuda"])
        self.action_rng.bit_generator.state = payload["rng"]["action"]
        self.env.unwrapped.np_random.bit_generator.state = payload["rng"]["env"]
        self._start_episode()
        # progress rows written after the checkpoint are dropped: the resumed run writes them again
        progress = self.run_dir / "progress.csv"
        lines = progress.read_text().splitlines(keepends=True)
        if len(lines) < 1 + self.state.rows:
            raise CheckpointError(f"--resume: {progress} has {max(len(lines) - 1, 0)} progress rows, but the "
                                  f"checkpoint at step {step} follows {self.state.rows}; the file lost rows (an "
                                  "older copy restored, or writes lost in a crash), and resuming would leave a gap. "
                                  "Restore the full progress.csv, or move the run directory away and retrain it")
        lines = lines[: 1 + self.state.rows]
        atomic_write(progress, lambda f: f.write("".join(lines).encode()))
        self.history = pd.read_csv(io.StringIO("".join(lines))).to_dict("records")

    def _save_actor(self) -> None:
        """actor.pt: the latest actor weights and their step, small enough to commit (for rendering)."""
        payload = {"step": self.state.step, "actor": self.agent.actor.state_dict()}
        atomic_write(self.run_dir / "actor.pt", lambda f: torch.save(payload, f))

    # ---- the loop ----
    def _start_episode(self) -> None:
        self.obs, _ = self.env.reset()
        self.agent.reset_noise()
        self.episode_return = 0.0

    def run(self, pause_at: int | None = None):
        """Train until config.total_steps; returns (agent, history as a DataFrame).

        pause_at: stop early at the first episode end at or after this step, with a
        checkpoint, so that a later resume continues exactly (used to advance many
        long runs in turns).
        """
        cfg, st = self.config, self.state
        if pause_at is not None and self.run_dir is None:
            raise ConfigError("pause_at needs a run_dir (--run-dir): a pause writes "
                              "the checkpoint that a resume continues from")
        self._session_start, self._wall_at_start, self._last_check = (
            time.perf_counter(), st.wall_time_s, st.step)
        bar = self._progress_bar()
        while st.step < cfg.total_steps:
            episode_over = self._collect_step()
            if (st.step > cfg.warmup_steps and st.step % cfg.update_every == 0
                    and len(self.buffer) >= cfg.batch_size):
                self._update()
            # episode end, progress row, checkpoint: in this order, so that a resumed
            # run repeats exactly
            if episode_over:
                self._end_episode(bar)
            if st.step % cfg.eval_every == 0 or st.step == cfg.total_steps:
                self._check_finite()
                self._log_row()
            if episode_over:
                pause = pause_at is not None and st.step >= pause_at
                due = (st.step - st.last_checkpoint_step >= cfg.checkpoint_every
                       or st.step == cfg.total_steps)
                if self.run_dir is not None and (due or pause):
                    self._save_checkpoint()
                self._start_episode()
                if pause:
                    self._save_actor()
                    break
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        if self.run_dir is not None and st.step >= cfg.total_steps:
            if st.last_checkpoint_step != st.step:  # the run ended mid-episode
                self._save_checkpoint(mid_episode=True)
            self._save_actor()
        return self.agent, pd.DataFrame(self.history, columns=COLUMNS)

    def _collect_step(self) -> bool:
        """One environment step with the behaviour policy; the transition goes to the
        buffer. True at an episode end.
        """
        if self.state.step < self.config.warmup_steps:
            action = self.action_rng.uniform(-1.0, 1.0, self.agent.act_dim)
        else:
            with torch.inference_mode():  # no autograd bookkeeping for acting
                obs = torch.as_tensor(self.obs, dtype=torch.float32,
                                      device=self.device)
                action = self.agent.explore(obs).cpu().numpy()
        next_obs, reward, terminated, truncated, _ = self.env.step(
            self.scaler.to_env(action))
        # d = terminated, never truncated
        self.buffer.add(self.obs, action, reward, next_obs, float(terminated))
        self.obs = next_obs
        self.episode_return += float(reward)
        self.state.step += 1
        return terminated or truncated

    def _update(self) -> None:
        """One agent update on a sampled batch; its statistics are summed on the device, without a host sync."""
        st = self.state
        start = time.perf_counter()
        stats = self.agent.update(self.buffer.sample(self.config.batch_size))
        st.window_update_time += time.perf_counter() - start
        for k, v in stats.items():
            st.window_stats[k] = st.window_stats.get(k, 0.0) + v.float()  # a sum of thousands needs fp32
        st.window_updates += 1
        st.updates += 1

    def _end_episode(self, bar) -> None:
        st = self.state
        st.episode += 1
        st.window_returns.append(self.episode_return)
        self._check_finite()
        if bar is not None:
            rate = self._updates_per_s()  # NaN before the first update
            bar.set_postfix(episode_return=f"{self.episode_return:.0f}",
                            updates_per_s="-" if np.isnan(rate) else f"{rate:.0f}", refresh=False)

    def _progress_bar(self):
        if not self.progress_bar:
            return None
        from tqdm.auto import tqdm
        return tqdm(total=self.config.total_steps, initial=self.state.step, unit="step", dynamic_ncols=True)

    def _update_wall_time(self) -> None:
        self.state.wall_time_s = self._wall_at_start + time.perf_counter() - self._session_start

    def _updates_per_s(self) -> float:
        """Gradient updates per second of update time in the current logging window (NaN before the first)."""
        st = self.state
        return st.window_updates / st.window_update_time if st.window_update_time > 0 else float("nan")

    def _check_finite(self) -> None:
        """Stop on a NaN/Inf loss: one host sync per episode end and per progress row, not per update."""
        since_step, self._last_check = self._last_check, self.state.step
        bad = [k for k, v in self.state.window_stats.items() if not torch.isfinite(torch.as_tensor(v)).all()]
        if bad:
            raise TrainingDiverged(self._diverged(bad, f"between step {since_step} and step {self.state.step}"))

    def _diverged(self, bad: list[str], when: str) -> str:
        kept = (f"the last good checkpoint (step {self.state.last_checkpoint_step}) is kept in "
                f"{self.checkpoint_path}" if self.run_dir is not None and self.checkpoint_path.exists()
                else "no checkpoint had been written yet")
        return (f"{', '.join(bad)} became NaN/Inf {when}; training stopped and {kept}. To try lower learning rates, "
                "start a new --run-dir (a --resume keeps the run's config and would diverge again); or check the "
                "rewards for NaN")

    def _log_row(self) -> None:
        self._update_wall_time()
        st, cfg = self.state, self.config
        ev = evaluate(self.agent, self.eval_env, cfg.eval_episodes, seed=cfg.stream_seeds()["eval"],
                      gamma=cfg.gamma)
        n = max(st.window_updates, 1)
        stats = {k: float(v) / n for k, v in st.window_stats.items()}
        row = {"step": st.step, "episode": st.episode,
               "train_return": float(np.mean(st.window_returns)) if st.window_returns else float("nan"),
               **ev, "critic_loss": stats.get("critic_loss", float("nan")),
               "actor_loss": stats.get("actor_loss", float("nan")), "q_mean": stats.get("q_mean", float("nan")),
               "alpha": stats.get("alpha", float("nan")), "entropy": stats.get("entropy", float("nan")),
               "updates": st.updates,
               "updates_per_s": self._updates_per_s(),
               "wall_time_s": st.wall_time_s}
        self.history.append(row)
        st.rows += 1
        st.window_returns, st.window_stats, st.window_updates, st.window_update_time = [], {}, 0, 0.0
        if self.run_dir is not None:
            with open(self.run_dir / "progress.csv", "a", newline="") as f:
                f.write(",".join(_fmt(row[c]) for c in COLUMNS) + "\n")
                # on disk before any checkpoint that counts this row is written
                f.flush()
                os.fsync(f.fileno())
        if self.callback is not None:
            self.callback(row)


CHECKPOINT_PARTS = ("step", "agent", "optimizers", "noise", "buffer", "loop", "rng")
"""What Trainer._save_checkpoint writes; a file without one of them cannot resume a run."""


def read_checkpoint(path: Path, agent: torch.nn.Module, device) -> dict:
    """The payload of a checkpoint file, its agent weights loaded into `agent`; a clear error if it is corrupt."""
    try:
        payload = torch.load(path, map_location=device, weights_only=False)
        missing = [k for k in CHECKPOINT_PARTS if k not in payload]
        if missing:
            raise KeyError(f"it has no {', '.join(missing)}")
        agent.load_state_dict(payload["agent"])
    except Exception as e:  # a truncated or foreign file
        raise CheckpointError(f"checkpoint {path} cannot be read ({type(e).__name__}: {e}); it is corrupt. Restore "
                              "it from a backup, or move the whole run directory away and rerun to retrain the run "
                              "from step 0 with the same seed") from None
    return payload


def train(config: Config, run_dir: str | Path | None = None, callback: Callable[[dict], None] | None = None,
          resume: bool = False, progress_bar: bool = False, pause_at: int | None = None):
    """Train one agent. Returns (agent, history): the trained agent and a DataFrame of the progress rows.

    With run_dir, writes config.json, progress.csv and checkpoints there; resume=True continues the run found there
    (a finished run is returned as it is, unless config.total_steps is larger: then the run is extended).
    callback(row) is called after every progress row, e.g. to plot live.
    pause_at: see Trainer.run.
    """
    trainer = Trainer(config, run_dir, resume, callback, progress_bar)
    try:
        return trainer.run(pause_at)
    finally:
        trainer.close()


def read_meta(run_dir: str | Path) -> dict:
    """The stored metadata of a run directory (its config.json), or a clear error."""
    run_dir = Path(run_dir)
    if not (run_dir / "config.json").exists():
        raise CheckpointError(f"{run_dir} holds no run (no config.json); pass a directory made by "
                              "`python -m ddpg_sac_lite train --run-dir DIR`")
    try:
        meta = json.loads((run_dir / "config.json").read_text())
        if not isinstance(meta["config"], dict):
            raise TypeError("its 'config' is not a mapping of Config fields")
    except (ValueError, KeyError, TypeError) as e:
        raise CheckpointError(f"{run_dir / 'config.json'} is not a run's config.json ({type(e).__name__}: {e}); "
                              "restore it, or retrain the run into a new --run-dir") from None
    return meta


def load_run(run_dir: str | Path) -> tuple[dict, pd.DataFrame]:
    """The stored metadata (config.json) and progress (DataFrame) of a run directory."""
    run_dir = Path(run_dir)
    meta = read_meta(run_dir)
    if not (run_dir / "progress.csv").exists():
        raise CheckpointError(f"{run_dir} holds config.json but no progress.csv, which a run writes when it "
                              "starts: it was deleted or not committed. Restore it, or retrain the run")
    return meta, pd.read_csv(run_dir / "progress.csv")


def _untrained_agent(run_dir: Path, device: str):
    meta, _ = load_run(run_dir)
    config = Config.from_run(meta["config"]).replace(device=device)
    env = make_env(config.env_id)
    with warnings.catch_warnings():
        # a loaded agent is for acting and evaluation, which no update setting touches
        warnings.simplefilter("ignore", UpdateSettingWarning)
        agent = make_agent(config, env.observation_space.shape[0], env.action_space.shape[0])
    env.close()
    return agent.to(resolve_device(device))


def load_committed_actor(run_dir: str | Path, device: str = "cpu"):
    """(agent, step): the run's agent with the actor weights of actor.pt (critics untrained), and their step.

    Reads only the files a run commits, so that every clone renders the same agent.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "actor.pt").exists():
        raise CheckpointError(f"{run_dir} holds no actor.pt; train it first (it is written when a run pauses or ends)")
    agent = _untrained_agent(run_dir, device)
    try:
        payload = torch.load(run_dir / "actor.pt", map_location="cpu")
        agent.actor.load_state_dict(payload["actor"])
    except Exception as e:  # a truncated or foreign file
        raise CheckpointError(f"{run_dir / 'actor.pt'} cannot be read ({type(e).__name__}: {e}); it is corrupt. "
                              "Restore it (git checkout) or retrain the run") from None
    return agent, int(payload["step"])


def load_agent(run_dir: str | Path, device: str = "cpu"):
    """The agent of a run directory: the whole checkpointed agent if checkpoint.pt is here, else the committed actor."""
    run_dir = Path(run_dir)
    if (run_dir / "checkpoint.pt").exists():
        agent = _untrained_agent(run_dir, device)
        read_checkpoint(run_dir / "checkpoint.pt", agent, "cpu")
        return agent
    if (run_dir / "actor.pt").exists():
        return load_committed_actor(run_dir, device)[0]
    raise CheckpointError(f"{run_dir} holds neither checkpoint.pt nor actor.pt; train it first")

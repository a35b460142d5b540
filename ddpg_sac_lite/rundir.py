"""A run directory: config.json (the config, the commit and the format it was written in), progress.csv (one row
every eval_every steps), checkpoint.pt (everything needed to continue bit for bit; not committed to git), actor.pt
(the final actor, small enough to commit) and, where the run stopped at a NaN, diverged.txt. Every file is written
atomically, and one trainer at a time holds a lock on the directory itself."""
from __future__ import annotations

import io
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Callable

import pandas as pd
import torch

try:
    import fcntl
except ImportError:  # Windows: run directories go unlocked
    fcntl = None

from . import __version__
from .config import Config, ConfigError

RUN_FORMAT = 2
"""config.json's "format": 2 since each random stream is spawned from numpy's SeedSequence. Runs of earlier code
(no "format") can be read, not resumed or verified: their random streams differ."""

COLUMNS = ["step", "episode", "train_return", "test_return", "test_return_std", "critic_loss", "actor_loss",
           "q_mean", "alpha", "entropy", "q_pred", "mc_return", "updates", "updates_per_s", "wall_time_s"]
TIMING_COLUMNS = ["updates_per_s", "wall_time_s"]
"""Wall-clock columns: the only ones that differ between two runs of the same seed."""


DIVERGED = "diverged.txt"  # the message of a run that stopped at a NaN or Inf
CHECKPOINT_PARTS = ("agent", "optimizers", "buffer", "loop", "rng")
"""What train() writes into checkpoint.pt; a file without one of them cannot resume a run."""


class CheckpointError(RuntimeError):
    """A checkpoint or run directory that cannot be used; the message says what to do."""


class RunDirInUse(CheckpointError):
    """Another process holds the run directory's lock."""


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


def git_commit() -> str | None:
    root = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return sha.stdout.strip() if sha.returncode == 0 else None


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
    """The stored metadata (config.json) and progress (DataFrame) of a run directory, of any format."""
    run_dir = Path(run_dir)
    meta = read_meta(run_dir)
    if not (run_dir / "progress.csv").exists():
        raise CheckpointError(f"{run_dir} holds config.json but no progress.csv, which a run writes when it "
                              "starts: it was deleted or not committed. Restore it, or retrain the run")
    return meta, pd.read_csv(run_dir / "progress.csv")


def stored_config(run_dir: str | Path) -> Config:
    """A run's Config as its config.json stores it, of any format: fields of earlier versions are ignored."""
    stored = read_meta(run_dir)["config"]
    return Config.from_dict({k: v for k, v in stored.items() if k in Config.__dataclass_fields__})


def current_config(run_dir: str | Path, action: str) -> Config:
    """The Config of a run written by this package's format, for `action` (resume, verify); a clear error for a
    run of earlier code."""
    meta = read_meta(run_dir)
    if meta.get("format") != RUN_FORMAT:
        raise CheckpointError(f"{run_dir} was trained by an earlier version of this package, whose random streams "
                              f"differ, so it cannot {action}; read it with load_run, or retrain it into a new "
                              "--run-dir")
    return Config.from_dict(meta["config"])


def last_step(run_dir: Path) -> int:
    progress = run_dir / "progress.csv"
    steps = pd.read_csv(progress, usecols=["step"])["step"] if progress.exists() else []
    return int(steps.iloc[-1]) if len(steps) else 0


def run_state(run_dir: Path, total_steps: int) -> str:
    """missing, finished, diverged (stopped at a NaN; DIVERGED says where), partial (resumes from its checkpoint)
    or restart (no checkpoint: from step 0)."""
    if not (run_dir / "config.json").exists():
        return "missing"
    if last_step(run_dir) >= total_steps:
        return "finished"
    if (run_dir / DIVERGED).exists():
        return "diverged"
    return "partial" if (run_dir / "checkpoint.pt").exists() else "restart"


def read_checkpoint(path: Path, device) -> dict:
    """A checkpoint's payload, or a clear error if it is corrupt."""
    try:
        payload = torch.load(path, map_location=device, weights_only=False)
        missing = [k for k in CHECKPOINT_PARTS if k not in payload]
        if missing:
            raise KeyError(f"it has no {', '.join(missing)}")
        return payload
    except Exception as e:  # a truncated or foreign file
        raise CheckpointError(f"checkpoint {path} cannot be read ({type(e).__name__}: {e}); it is corrupt. "
                              "Restore it from a backup, or delete it and resume to retrain the run from step 0 "
                              "with the same seed") from None


class RunDir:
    """The files of one run, locked for one trainer from __init__ until close()."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.checkpoint = self.path / "checkpoint.pt"
        self._lock = None
        if fcntl is not None:  # a lock on the directory itself writes no file, and dies with its process
            self._lock = os.open(self.path, os.O_RDONLY)
            try:
                fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                self.close()
                if isinstance(e, BlockingIOError):
                    raise RunDirInUse(f"{self.path} is in use: another process is training in it. Wait for "
                                          "that one to end, or choose another --run-dir") from None
                raise

    def close(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def open(self, config: Config, resume: bool, device: torch.device) -> dict | None:
        """Start a new run here, or (resume) find the one stored: its checkpoint's payload, read onto `device`
        (config.device resolved), or None where it starts from step 0."""
        if (self.path / "config.json").exists():
            if not resume:
                raise CheckpointError(f"{self.path} already holds a run; pass --resume to continue it, "
                                      "or choose another --run-dir")
            stored = current_config(self.path, "be resumed")
            if (stored.algo, stored.env_id) != (config.algo, config.env_id):
                raise CheckpointError(f"--resume: {self.path} holds a {stored.algo} run on {stored.env_id}, not "
                                      f"{config.algo} on {config.env_id}; resume it with its own --algo and --env")
            if stored.total_steps != config.total_steps:
                raise ConfigError(f"--resume: {self.path} trains {stored.total_steps} steps, not "
                                  f"{config.total_steps}; resume with --steps {stored.total_steps} (or without "
                                  "--steps), or train a new --run-dir for another budget")
            differ = [f"{k}: run has {v!r}, asked {config.to_dict()[k]!r}"
                      for k, v in stored.to_dict().items() if config.to_dict()[k] != v]
            if differ:
                raise CheckpointError(f"--resume: {self.path} holds a run with another config ({', '.join(differ)}"
                                      "); resume with the run's own settings or choose another --run-dir")
            (self.path / DIVERGED).unlink(missing_ok=True)  # this try may end otherwise
            if self.checkpoint.exists():
                return read_checkpoint(self.checkpoint, device)
            if last_step(self.path) >= config.total_steps:  # finished; its checkpoint was not kept
                return None
            if last_step(self.path):
                print(f"{self.path} has no checkpoint.pt: retraining it from step 0 (the same seed retrains the "
                      "same rows on the same CPU type and torch build)", flush=True)
        meta = {"config": config.to_dict(), "format": RUN_FORMAT, "package_version": __version__,
                "git_commit": git_commit(), "torch_version": torch.__version__,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write(self.path / "config.json", lambda f: f.write(json.dumps(meta, indent=2).encode()))
        atomic_write(self.path / "progress.csv", lambda f: f.write((",".join(COLUMNS) + "\n").encode()))
        return None

    def mark_diverged(self, message: str) -> None:
        atomic_write(self.path / DIVERGED, lambda f: f.write((message + "\n").encode()))

    def save_checkpoint(self, payload: dict) -> None:
        atomic_write(self.checkpoint, lambda f: torch.save(payload, f))

    def save_actor(self, step: int, actor: torch.nn.Module) -> None:
        atomic_write(self.path / "actor.pt", lambda f: torch.save({"step": step, "actor": actor.state_dict()}, f))

    def append_row(self, row: dict) -> None:
        with open(self.path / "progress.csv", "a", newline="") as f:
            f.write(",".join(_fmt(row[c]) for c in COLUMNS) + "\n")
            f.flush()
            os.fsync(f.fileno())  # on disk before any checkpoint that counts this row is written

    def rows_until(self, n_rows: int) -> list[dict]:
        """The first n_rows progress rows, the file cut back to them: the rows after a checkpoint are trained
        again by the run that resumes from it."""
        progress = self.path / "progress.csv"
        lines = progress.read_text().splitlines(keepends=True)
        if len(lines) < 1 + n_rows:
            raise CheckpointError(f"--resume: {progress} has {len(lines) - 1} progress rows, but the checkpoint "
                                  f"follows {n_rows}; the file lost rows. Restore the full progress.csv, or delete "
                                  "checkpoint.pt and resume to retrain the run from step 0")
        lines = lines[: 1 + n_rows]
        atomic_write(progress, lambda f: f.write("".join(lines).encode()))
        return pd.read_csv(io.StringIO("".join(lines))).to_dict("records")


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and value != value):
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)

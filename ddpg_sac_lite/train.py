"""The training loop shared by all four algorithms: warm up, act, step, store, update, evaluate, checkpoint.

Checkpoints are taken at episode ends, so that the environment's only state to save is its random generator; a run
resumed from one (kill -9 included) writes the same progress rows as one that never stopped. The last checkpoint,
at the end of the budget, may fall mid-episode: no run resumes from it.
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import torch

from .agent import make_agent
from .buffer import ReplayBuffer
from .config import Config, ConfigError, evaluation_seeds, resolve_device, stream_seeds
from .envs import ActionScaler, make_env
from .evaluate import evaluate, load_agent
from .rundir import COLUMNS, RunDir, last_step, load_run


class TrainingDiverged(RuntimeError):
    """A loss or a weight became NaN or infinite; the last good checkpoint is kept."""


@dataclass
class Loop:
    """The loop's counters and the sums of the current logging window: all small, all checkpointed."""
    step: int = 0
    episode: int = 0
    updates: int = 0
    rows: int = 0
    last_checkpoint_step: int = 0
    wall_time_s: float = 0.0
    window_returns: list = field(default_factory=list)
    window_sums: dict = field(default_factory=dict)  # statistic: [sum, count] over the window's updates
    window_updates: int = 0
    window_update_time: float = 0.0


@contextlib.contextmanager
def denormals_flushed():
    """Denormal floats (|x| < 1.2e-38) read and written as zero while a run trains, then the setting as it was.

    The critics' weight decay drives the weights of dead units down there, and some CPUs multiply denormals in
    microcode: DDPG's updates ran 5x slower on one (the Performance appendix). torch sets the flag for the calling
    thread and threads created after it, which at threads=1 is all of them."""
    was_on = torch.tensor([1e-39]).mul(1.0).item() == 0.0
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(was_on)


def train(config: Config, run_dir: str | Path | None = None, resume: bool = False,
          callback: Callable[[dict], None] | None = None, progress_bar: bool = False,
          pause_at: int | None = None):
    """Train one agent; returns (agent, history), the trained agent and a DataFrame of the progress rows.

    run_dir: where config.json, progress.csv and the checkpoints go; resume=True continues the run stored there.
    callback(row) is called after every progress row. pause_at: stop at the first episode end at or after this
    step, checkpointed, so that a later resume continues exactly."""
    cfg = config.validate()
    if (resume or pause_at is not None) and run_dir is None:
        raise ConfigError("resume and pause_at need a run_dir (--run-dir): it holds the checkpoint they continue")
    device = resolve_device(cfg.device)
    env, eval_env = make_env(cfg.env_id), make_env(cfg.env_id)  # they fail before anything is written
    run = RunDir(run_dir) if run_dir is not None else None
    try:
        checkpoint = run.open(cfg, resume, device) if run is not None else None
        with denormals_flushed():
            return _train(cfg, device, env, eval_env, run, checkpoint, callback, progress_bar, pause_at)
    except TrainingDiverged as e:
        if run is not None:
            run.mark_diverged(str(e))  # so that reproduce and sweep count the run as ended
        raise
    finally:
        if run is not None:
            run.close()
        env.close()
        eval_env.close()


def _train(cfg, device, env, eval_env, run, checkpoint, callback, progress_bar, pause_at):
    seeds = stream_seeds(cfg.seed)
    torch.set_num_threads(cfg.threads)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    scaler = ActionScaler(env.action_space)
    torch.manual_seed(seeds["weights"])  # the initial weights: the only draws from torch's global generator
    agent = make_agent(cfg, obs_dim, act_dim, device)
    optimizers = {name: opt for name, opt in [("actor", agent.actor_optimizer), ("critic", agent.critic_optimizer),
                                              ("alpha", agent.alpha_optimizer)] if opt is not None}
    buffer = ReplayBuffer(obs_dim, act_dim, cfg.buffer_size, seeds["replay"], device)
    warmup_rng = np.random.default_rng(seeds["warmup"])
    eval_seeds = evaluation_seeds(cfg)
    loop, history = Loop(), []
    obs, _ = env.reset(seed=seeds["env"])
    if checkpoint is not None:
        agent.load_state_dict(checkpoint["agent"])
        for name, opt in optimizers.items():
            opt.load_state_dict(checkpoint["optimizers"][name])
        buffer.load_state_dict(checkpoint["buffer"])
        loop = Loop(**checkpoint["loop"])
        warmup_rng.bit_generator.state = checkpoint["rng"]["warmup"]
        env.unwrapped.np_random.bit_generator.state = checkpoint["rng"]["env"]
        history = run.rows_until(loop.rows)
        obs, _ = env.reset()  # the checkpoint was taken at an episode end
        agent.reset_noise()
        if loop.step < cfg.total_steps:
            print(f"resuming from step {loop.step}", flush=True)
    elif run is not None and last_step(run.path) >= cfg.total_steps:  # finished, and its checkpoint not kept
        return load_agent(run.path, str(device)), load_run(run.path)[1]  # the committed actor; its critics untrained

    def check_finite(when: str) -> None:
        bad = [k for k, (total, _) in loop.window_sums.items() if not torch.isfinite(total)]
        bad += [name for name, p in agent.named_parameters() if not torch.isfinite(p).all()]
        if bad:
            kept = (f"the last good checkpoint (step {loop.last_checkpoint_step}) is kept in {run.checkpoint}"
                    if run is not None and run.checkpoint.exists() else "no checkpoint had been written yet")
            raise TrainingDiverged(f"{', '.join(bad)} became NaN/Inf {when}; training stopped and {kept}. For lower "
                                   "learning rates, start a new --run-dir (a --resume keeps the run's config and "
                                   "would diverge again); or check the rewards for NaN")

    def save_checkpoint() -> None:
        check_finite(f"by step {loop.step}")
        loop.last_checkpoint_step = loop.step
        loop.wall_time_s = wall_at_start + time.perf_counter() - started
        run.save_checkpoint({
            "agent": agent.state_dict(), "buffer": buffer.state_dict(), "loop": asdict(loop),
            "optimizers": {name: opt.state_dict() for name, opt in optimizers.items()},
            "rng": {"warmup": warmup_rng.bit_generator.state, "env": env.unwrapped.np_random.bit_generator.state}})

    started, wall_at_start, start_step = time.perf_counter(), loop.wall_time_s, loop.step
    bar = _progress_bar(cfg.total_steps, loop.step) if progress_bar else None
    episode_return = 0.0
    while loop.step < cfg.total_steps:
        # act: uniformly at random during the warm-up, then the behaviour policy
        if loop.step < cfg.warmup_steps:
            action = warmup_rng.uniform(-1.0, 1.0, act_dim)
        else:
            with torch.inference_mode():
                action = agent.explore(torch.as_tensor(obs, dtype=torch.float32, device=device)).cpu().numpy()
        # step and store: d = terminated, never truncated, so that a time-limit cut still bootstraps
        next_obs, reward, terminated, truncated, _ = env.step(scaler.to_env(action))
        buffer.add(obs, action, reward, next_obs, float(terminated))
        obs = next_obs
        episode_return += float(reward)
        loop.step += 1
        if bar is not None:
            bar.update(1)

        # update: one every update_every steps after the warm-up
        if loop.step > cfg.warmup_steps and loop.step % cfg.update_every == 0 and len(buffer) >= cfg.batch_size:
            update_start = time.perf_counter()
            stats = agent.update(buffer.sample(cfg.batch_size))
            loop.window_update_time += time.perf_counter() - update_start
            loop.window_updates += 1
            loop.updates += 1
            for k, v in stats.items():  # summed on the device, without a host sync
                total, count = loop.window_sums.get(k, (0.0, 0))
                loop.window_sums[k] = (total + v.float(), count + 1)

        episode_over = terminated or truncated
        if episode_over:
            loop.episode += 1
            loop.window_returns.append(episode_return)
            episode_return = 0.0

        # evaluate: a progress row every eval_every steps
        if loop.step % cfg.eval_every == 0 or loop.step == cfg.total_steps:
            check_finite(f"by step {loop.step}")
            loop.wall_time_s = wall_at_start + time.perf_counter() - started
            row = _progress_row(loop, evaluate(agent, eval_env, eval_seeds, gamma=cfg.gamma))
            history.append(row)
            loop.rows += 1
            loop.window_returns, loop.window_sums, loop.window_updates, loop.window_update_time = [], {}, 0, 0.0
            if run is not None:
                run.append_row(row)
            if callback is not None:
                callback(row)

        # checkpoint, at episode ends only
        if episode_over:
            pause = pause_at is not None and loop.step >= pause_at
            if run is not None and (pause or loop.step - loop.last_checkpoint_step >= cfg.checkpoint_every):
                save_checkpoint()
            obs, _ = env.reset()
            agent.reset_noise()
            if pause:
                break
    if bar is not None:
        bar.close()
    if run is not None and loop.step > start_step:
        if loop.last_checkpoint_step != loop.step:  # no checkpoint at the last step yet
            save_checkpoint()
        run.save_actor(loop.step, agent.actor)
    return agent, pd.DataFrame(history, columns=COLUMNS)


def _progress_row(loop: Loop, evaluation: dict) -> dict:
    means = {k: float(total) / count for k, (total, count) in loop.window_sums.items()}
    nan = float("nan")
    return {"step": loop.step, "episode": loop.episode,
            "train_return": float(np.mean(loop.window_returns)) if loop.window_returns else nan,
            **evaluation, **{k: means.get(k, nan) for k in ("critic_loss", "actor_loss", "q_mean", "alpha",
                                                              "entropy")},
            "updates": loop.updates,
            "updates_per_s": loop.window_updates / loop.window_update_time if loop.window_update_time else nan,
            "wall_time_s": loop.wall_time_s}


def _progress_bar(total: int, initial: int):
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=initial, unit="step", dynamic_ncols=True)

"""Test-time evaluation: the deterministic policy (no noise, SAC's mean action), and the critic's accuracy."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .agent import make_agent
from .config import Config
from .envs import ActionScaler, make_env
from .rundir import CheckpointError, load_run, read_checkpoint, stored_config

TAIL_MARGIN = 500
"""The last steps before a time-limit cut, whose Monte Carlo return is cut short, are left out of mc_return: 500
for Walker2d's 1000-step episodes (gamma^500 < 0.7% for gamma = 0.99); at most half of a shorter episode."""


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = sum_k gamma^k r_{t+k} for every t of one episode."""
    g, out = 0.0, np.empty(len(rewards))
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        out[t] = g
    return out


@torch.inference_mode()
def evaluate(agent, env, seeds: list[int], gamma: float) -> dict:
    """Run one deterministic episode per environment seed in `seeds`.

    Returns the mean and std of the undiscounted returns, the critic's mean estimate
    q_pred = min_i Q_i(s_t, mu(s_t)) and the mean discounted Monte Carlo return mc_return over the same states
    (states within TAIL_MARGIN steps of a time-limit truncation are left out: their return is cut short).
    """
    device = next(agent.parameters()).device
    scaler = ActionScaler(env.action_space)
    returns, q_pred, mc = [], [], []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        done, rewards, qs = False, [], []
        while not done:
            o = torch.as_tensor(obs, dtype=torch.float32, device=device).unsqueeze(0)
            a = agent.act(o)
            qs.append(agent.critic(o, a).min(dim=0).values)  # as the targets reduce theirs
            obs, r, terminated, truncated, _ = env.step(scaler.to_env(a.squeeze(0).cpu().numpy()))
            rewards.append(float(r))
            done = terminated or truncated
        returns.append(sum(rewards))
        keep = len(rewards) - (min(TAIL_MARGIN, len(rewards) // 2) if truncated else 0)
        if keep > 0:
            q_pred.append(torch.cat(qs[:keep]).cpu().numpy())
            mc.append(discounted_returns(np.array(rewards), gamma)[:keep])
    return {"test_return": float(np.mean(returns)), "test_return_std": float(np.std(returns)),
            "q_pred": float(np.concatenate(q_pred).mean()) if q_pred else float("nan"),
            "mc_return": float(np.concatenate(mc).mean()) if mc else float("nan")}


def random_policy_episodes(env_id: str, episodes: int = 5, seed: int = 0) -> tuple[list[float], list[int]]:
    """The undiscounted return and the length of each of `episodes` episodes of uniformly random actions."""
    env = make_env(env_id)
    env.action_space.seed(seed)
    returns, lengths = [], []
    for i in range(episodes):
        env.reset(seed=seed + i)
        ret, n, done = 0.0, 0, False
        while not done:
            _, r, terminated, truncated, _ = env.step(env.action_space.sample())
            ret, n, done = ret + float(r), n + 1, terminated or truncated
        returns.append(ret)
        lengths.append(n)
    env.close()
    return returns, lengths


def random_policy_return(env_id: str, episodes: int = 5, seed: int = 0) -> float:
    """The mean undiscounted return of uniformly random actions: the baseline a learning agent must beat."""
    return float(np.mean(random_policy_episodes(env_id, episodes, seed)[0]))


@torch.inference_mode()
def render_frames(agent, env_id: str, n_frames: int = 6, every: int = 25, seed: int = 0) -> list[np.ndarray]:
    """RGB frames of one episode, one every `every` steps from step 0: at most n_frames, fewer if the episode ends
    first, so that every frame shows the same walker. agent=None acts uniformly at random, seeded by `seed`, so that
    the frames are the same on every call. MuJoCo needs MUJOCO_GL=egl on a machine without a display."""
    env = make_env(env_id, render_mode="rgb_array")
    scaler = ActionScaler(env.action_space)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    renderer = getattr(env.unwrapped, "mujoco_renderer", None)
    if renderer is not None:  # the camera follows the body that the env's camera config tracks, e.g. the torso
        import mujoco
        env.render()
        renderer.camera_id = None  # else each render resets the camera to a free (fixed-position) one
        renderer.viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    frames, t, done = [], 0, False
    device = next(agent.parameters()).device if agent is not None else "cpu"
    while len(frames) < n_frames and not done:
        if t % every == 0:
            frames.append(env.render())
        if agent is None:
            a = env.action_space.sample()
        else:
            a = scaler.to_env(agent.act(torch.as_tensor(obs, dtype=torch.float32, device=device)).cpu().numpy())
        obs, _, terminated, truncated, _ = env.step(a)
        t += 1
        done = terminated or truncated
    env.close()
    return frames


def _untrained_agent(run_dir: Path, device: str):
    load_run(run_dir)  # a clear error if the run has no progress.csv
    config = stored_config(run_dir)
    env = make_env(config.env_id)
    agent = make_agent(config.replace(device=device), env.observation_space.shape[0], env.action_space.shape[0],
                       device)
    env.close()
    return agent


def load_committed_actor(run_dir: str | Path, device: str = "cpu"):
    """(agent, step): the run's agent with the actor weights of actor.pt (critics untrained), and their step.

    Reads only the files a run commits, so that every clone renders the same agent; runs of earlier code too."""
    run_dir = Path(run_dir)
    if not (run_dir / "actor.pt").exists():
        raise CheckpointError(f"{run_dir} holds no actor.pt; train it first (it is written when a run pauses or ends)")
    agent = _untrained_agent(run_dir, device)
    try:
        payload = torch.load(run_dir / "actor.pt", map_location=device)
        agent.actor.load_state_dict(payload["actor"])
    except Exception as e:  # a truncated or foreign file
        raise CheckpointError(f"{run_dir / 'actor.pt'} cannot be read ({type(e).__name__}: {e}); it is corrupt. "
                              "Restore it (git checkout) or retrain the run") from None
    return agent, int(payload["step"])


def load_agent(run_dir: str | Path, device: str = "cpu"):
    """The agent of a run directory: the whole checkpointed agent if checkpoint.pt is here, else the committed
    actor."""
    run_dir = Path(run_dir)
    if (run_dir / "checkpoint.pt").exists():
        agent = _untrained_agent(run_dir, device)
        agent.load_state_dict(read_checkpoint(run_dir / "checkpoint.pt", device)["agent"])
        return agent
    return load_committed_actor(run_dir, device)[0]

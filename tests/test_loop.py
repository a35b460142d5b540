"""The training loop: what it stores, how it acts, when it updates, and its random streams."""
import numpy as np
import pytest
import torch

import importlib
from ddpg_sac_lite import make_config, make_env, train
from ddpg_sac_lite.buffer import ReplayBuffer
from ddpg_sac_lite.config import STREAMS, stream_seeds
from ddpg_sac_lite.ddpg import DDPG
from ddpg_sac_lite.evaluate import evaluate

TINY = dict(total_steps=700, warmup_steps=300, eval_every=350, eval_episodes=1, hidden_sizes=(16, 16),
            batch_size=32)


@pytest.fixture
def stored(monkeypatch):
    """Every transition the loop stores, as (obs, action, reward, next_obs, terminated)."""
    transitions = []

    class Recording(ReplayBuffer):
        def add(self, *t):
            transitions.append([np.asarray(x, dtype=np.float64) for x in t])
            super().add(*t)
    monkeypatch.setattr(importlib.import_module("ddpg_sac_lite.train"), "ReplayBuffer", Recording)
    return transitions


def test_stored_transitions_chain_next_obs_into_obs(stored):
    train(make_config("ddpg", "Pendulum-v1", "quick", **TINY))
    for t, (prev, nxt) in enumerate(zip(stored, stored[1:])):
        if (t + 1) % 200:  # Pendulum's episodes end every 200 steps, where the next obs is a reset one
            assert np.allclose(prev[3], nxt[0]), t
    assert not np.allclose(stored[0][0], stored[0][3])


def test_warm_up_actions_are_the_uniform_stream(stored):
    config = make_config("sac", "Pendulum-v1", "quick", **TINY)
    train(config)
    expected = np.random.default_rng(stream_seeds(config.seed)["warmup"]).uniform(-1, 1, (config.warmup_steps, 1))
    assert np.array_equal(np.array([t[1] for t in stored[:config.warmup_steps]]), expected)


def test_the_noise_restarts_at_every_episode_start(monkeypatch):
    resets = []
    monkeypatch.setattr(DDPG, "reset_noise", lambda self: (resets.append(1), self.noise.reset()))
    train(make_config("ddpg", "Pendulum-v1", "quick", **TINY))
    assert len(resets) == 700 // 200  # after each of the 3 episode ends


def test_evaluation_acts_with_the_deterministic_policy():
    config = make_config("ddpg", "Pendulum-v1", "quick", hidden_sizes=(16, 16), noise_sigma=1.0)
    agent, env = DDPG(config, 3, 1), make_env("Pendulum-v1")

    def refuse(obs):
        raise AssertionError("evaluate called the exploration policy")
    agent.explore = refuse
    first, second = evaluate(agent, env, [0, 1], 0.99), evaluate(agent, env, [0, 1], 0.99)
    assert first == second  # deterministic: the same returns twice


def test_updates_start_after_the_warm_up_and_come_every_update_every_steps():
    _, history = train(make_config("td3", "Pendulum-v1", "quick", **dict(TINY, update_every=2)))
    assert history["updates"].tolist() == [(350 - 300) // 2, (700 - 300) // 2]


def test_truncation_is_not_termination(stored):
    train(make_config("ddpg", "Pendulum-v1", "quick", **TINY))  # Pendulum only truncates, at 200 steps
    assert not any(t[4] for t in stored)


def test_the_streams_of_different_seeds_never_share_a_seed_or_a_sequence():
    seeds = [stream_seeds(s) for s in range(10)]
    values = [v for s in seeds for v in s.values()]
    assert len(values) == len(set(values)) == 10 * len(STREAMS)
    firsts = {tuple(np.random.default_rng(v).integers(2**62, size=4)) for v in values}
    assert len(firsts) == len(values)


def test_a_run_flushes_denormals_and_leaves_the_setting_as_it_was(monkeypatch):
    seen = []
    real_update = DDPG.update

    def update(self, batch):
        seen.append(torch.tensor([1e-39]).mul(1.0).item() == 0.0)
        return real_update(self, batch)
    monkeypatch.setattr(DDPG, "update", update)
    torch.set_flush_denormal(False)
    train(make_config("ddpg", "Pendulum-v1", "quick", **TINY))
    assert seen and all(seen)
    assert torch.tensor([1e-39]).mul(1.0).item() != 0.0

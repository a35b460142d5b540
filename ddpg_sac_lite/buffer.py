"""The replay buffer R: preallocated tensors on the training device,
a ring of the latest `capacity` transitions.
"""
from __future__ import annotations

from typing import NamedTuple

import torch


class Batch(NamedTuple):
    obs: torch.Tensor         # s_t
    action: torch.Tensor      # a_t, in policy units [-1, 1]
    reward: torch.Tensor      # r_t
    next_obs: torch.Tensor    # s_{t+1}
    terminated: torch.Tensor  # d_t: 1.0 only for a true termination,
                              # never for a time-limit truncation


class ReplayBuffer:
    def __init__(self, obs_dim: int, act_dim: int, capacity: int, seed: int,
                 device="cpu"):
        self.capacity, self.device = capacity, torch.device(device)
        shapes = {"obs": (obs_dim,), "action": (act_dim,), "reward": (),
                  "next_obs": (obs_dim,), "terminated": ()}
        self.storage = {k: torch.zeros((capacity, *s), dtype=torch.float32,
                                       device=self.device)
                        for k, s in shapes.items()}
        self.size = 0
        self.pos = 0
        self.generator = torch.Generator(device=self.device).manual_seed(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward, next_obs, terminated) -> None:
        for key, value in zip(Batch._fields,
                              (obs, action, reward, next_obs, terminated)):
            self.storage[key][self.pos] = torch.as_tensor(value, dtype=torch.float32)
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        """N transitions drawn uniformly with replacement, in one gather per field."""
        if self.size == 0:
            raise ValueError("the replay buffer is empty: add transitions first")
        idx = torch.randint(0, self.size, (batch_size,), device=self.device,
                            generator=self.generator)
        return Batch(*(self.storage[k][idx] for k in Batch._fields))

    def state_dict(self) -> dict:
        return {"size": self.size, "pos": self.pos,
                "generator": self.generator.get_state(),
                "storage": {k: v[: self.size].cpu().clone()
                            for k, v in self.storage.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.pos = state["size"], state["pos"]
        self.generator.set_state(state["generator"].cpu())  # a checkpoint loaded onto CUDA moved it there
        for k, v in state["storage"].items():
            self.storage[k][: self.size] = v.to(self.device)

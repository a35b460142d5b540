"""What DDPG, twin DDPG, TD3 and SAC share: the critics and their targets, the optimizers, and one update step.

Every update is the same four steps: fit the critics to their target (eq. 2 for the DDPG family, eq. 7-10 for SAC);
every `policy_delay`-th time, also improve the actor against the frozen critics (eq. 4 or 13), step SAC's
temperature where it is learned, and let the target networks follow (eq. 5). Each algorithm supplies its
critic_loss(batch) and actor_loss(batch), and how it acts.
"""
from __future__ import annotations

import copy

import torch

from .buffer import Batch
from .config import Config, stream_seeds
from .networks import CriticEnsemble, frozen


@torch.no_grad()
def soft_update(target: torch.nn.Module, online: torch.nn.Module, tau: float) -> None:
    """theta_bar <- tau theta + (1 - tau) theta_bar for every parameter, eq. (5), in place."""
    for target_param, param in zip(target.parameters(), online.parameters()):
        target_param.lerp_(param, tau)


def adam(params, lr: float, weight_decay: float) -> torch.optim.Adam:
    # the fused kernel steps all parameters in one pass, on the CPU and on CUDA
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)


def gradient_step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()


def make_agent(config: Config, obs_dim: int, act_dim: int, device="cpu") -> "ActorCritic":
    from .ddpg import DDPG  # here, not at the top: both modules build on this one
    from .sac import SAC
    return (SAC if config.algo == "sac" else DDPG)(config, obs_dim, act_dim, device)


class ActorCritic(torch.nn.Module):
    def __init__(self, config: Config, obs_dim: int, act_dim: int, actor: torch.nn.Module, device="cpu"):
        super().__init__()
        self.config = config
        self.seeds = stream_seeds(config.seed)
        self.actor = actor
        self.critic = CriticEnsemble(obs_dim, act_dim, config.hidden_sizes, config.n_critics)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)  # starts as an exact copy
        self.targets = [(self.critic_target, self.critic)]  # (target, online) pairs that the soft update moves
        self.to(device)
        self.device = torch.device(device)
        self.actor_optimizer = adam(self.actor.parameters(), config.actor_lr, config.actor_weight_decay)
        self.critic_optimizer = adam(self.critic.parameters(), config.critic_lr, config.critic_weight_decay)
        self.alpha_optimizer = None  # SAC's, where the temperature is learned
        self.generators: dict[str, torch.Generator] = {}  # the agent's own random streams, by STREAMS name
        self.noise = None  # the DDPG family's exploration noise process
        self.critic_steps = 0

    def make_generator(self, stream: str) -> torch.Generator:
        """A new torch generator on the agent's device for one of config.STREAMS, seeded by stream_seeds and kept
        in self.generators, so that checkpoints save its state."""
        self.generators[stream] = torch.Generator(self.device).manual_seed(self.seeds[stream])
        return self.generators[stream]

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One critic step on a batch; every policy_delay-th time also the actor step, SAC's temperature step and
        the soft update of the targets. Returns the losses and estimates as detached tensors."""
        critic_loss, stats = self.critic_loss(batch)
        gradient_step(self.critic_optimizer, critic_loss)
        self.critic_steps += 1
        if self.critic_steps % self.config.policy_delay:  # the rest steps every policy_delay-th time (TD3: 2nd)
            return stats
        with frozen(self.critic):  # no gradients for the critics' weights: the actor step needs none
            actor_loss, actor_stats = self.actor_loss(batch)
        gradient_step(self.actor_optimizer, actor_loss)
        if self.alpha_optimizer is not None:
            gradient_step(self.alpha_optimizer, self.temperature_loss(actor_stats["entropy"]))
        for target, online in self.targets:
            soft_update(target, online, self.config.tau)
        return {**stats, **actor_stats}

    def reset_noise(self) -> None:
        """Called at each episode start: the DDPG family restarts its noise process."""

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """The test-time (deterministic) action in [-1, 1]^D."""
        return self.actor(obs)

    # a checkpoint of state_dict() then also holds the random streams and the critic step count, and resumes exactly
    def get_extra_state(self) -> dict:
        return {"critic_steps": self.critic_steps,
                "generators": {name: g.get_state() for name, g in self.generators.items()},
                "noise": self.noise.state_dict() if self.noise is not None else None}

    def set_extra_state(self, state: dict) -> None:
        self.critic_steps = state["critic_steps"]
        for name, g in self.generators.items():
            g.set_state(state["generators"][name].cpu())
        if self.noise is not None:
            self.noise.load_state_dict(state["noise"])

"""DDPG (Lillicrap et al. 2015) and twin DDPG: one class, varied by two fields.

n_critics=1 is the paper's DDPG (eq. 1-5). n_critics=2 is its twin DDPG: the target
takes the minimum of two target critics (the clipped double-Q of Fujimoto et al. 2018),
and the actor climbs min(Q1, Q2) (actor_q='min') or Q1 (actor_q='q1', as in TD3).
"""
from __future__ import annotations

import copy

import torch

from .agent import OffPolicyAgent
from .buffer import Batch
from .config import Config
from .losses import dpg_actor_loss, td_target
from .networks import DeterministicActor
from .noise import make_noise


class DDPG(OffPolicyAgent):
    def __init__(self, config: Config, obs_dim: int, act_dim: int):
        actor = DeterministicActor(obs_dim, act_dim, config.hidden_sizes)
        super().__init__(config, obs_dim, act_dim, actor)
        # mu_phi_bar starts equal to mu_phi
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.noise = make_noise(config.noise, act_dim, config.noise_theta,
                                config.noise_sigma, config.noise_dt,
                                seed=config.stream_seeds()["noise"])

    def td_target(self, b: Batch) -> torch.Tensor:
        """Eq. (2): y = r + gamma (1 - d) min_j Q_bar_j(s', mu_bar(s')).

        With one critic, the minimum is Q_bar itself.
        """
        next_action = self.actor_target(b.next_obs)
        next_q = self.critic_target.min_q(b.next_obs, next_action)
        return td_target(b.reward, b.terminated, next_q, self.config.gamma)

    def actor_loss(self, obs: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Eq. (4): ascend Q(s, mu_phi(s)); autograd applies the chain rule
        grad_a Q . grad_phi mu."""
        action = self.actor(obs)
        if self.config.actor_q == "q1":
            q = self.critic(obs, action, first=1)[0]
        else:
            q = self.critic.min_q(obs, action)
        return dpg_actor_loss(q), None

    def target_pairs(self):
        return [(self.critic_target, self.critic), (self.actor_target, self.actor)]

    def explore(self, obs: torch.Tensor) -> torch.Tensor:
        """Eq. (1): mu'(s) = mu(s) + N, clipped to the action box."""
        noise = torch.as_tensor(self.noise(), dtype=torch.float32, device=obs.device)
        return (self.actor(obs) + noise).clamp(-1.0, 1.0)

    def reset_noise(self) -> None:
        self.noise.reset()

"""The DDPG family as one class, varied by settings: DDPG (Lillicrap et al. 2015; eq. 1-5), the paper's twin DDPG
(n_critics=2: the target takes the minimum of two target critics, the clipped double-Q of Fujimoto et al. 2018)
and TD3 (Fujimoto et al. 2018: twin DDPG plus target policy smoothing, target_noise > 0, and delayed actor and
target updates, policy_delay=2, with the actor climbing Q1, actor_q='q1').
"""
from __future__ import annotations

import copy

import torch

from .agent import ActorCritic
from .buffer import Batch
from .config import Config
from .networks import DeterministicActor
from .noise import make_noise


class DDPG(ActorCritic):
    def __init__(self, config: Config, obs_dim: int, act_dim: int, device="cpu"):
        actor = DeterministicActor(obs_dim, act_dim, config.hidden_sizes)
        super().__init__(config, obs_dim, act_dim, actor, device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)  # mu_bar starts equal to mu_phi
        self.targets.append((self.actor_target, self.actor))
        self.noise = make_noise(config.noise, act_dim, config.noise_theta, config.noise_sigma, config.noise_dt,
                                seed=self.seeds["exploration"])
        self.target_noise_rng = self.make_generator("target_noise")

    def critic_loss(self, b: Batch) -> tuple[torch.Tensor, dict]:
        """Eq. (2), (1/N) sum_t [y_t - Q_i(s_t, a_t)]^2, summed over the critics i, with
        y = r + gamma (1 - d) min_j Q_bar_j(s', a_tilde), a_tilde = mu_bar(s') (+ TD3's clipped noise)."""
        cfg = self.config
        with torch.no_grad():
            mu_bar = self.actor_target(b.next_obs)
            # TD3's target policy smoothing, eps ~ N(0, sigma^2); target_noise = 0 (DDPG, twin DDPG) adds nothing
            eps = cfg.target_noise * torch.randn(mu_bar.shape, generator=self.target_noise_rng, device=mu_bar.device)
            a_tilde = (mu_bar + eps.clamp(-cfg.target_noise_clip, cfg.target_noise_clip)).clamp(-1.0, 1.0)
            next_q = self.critic_target(b.next_obs, a_tilde).min(dim=0).values  # one critic: Q_bar itself
            y = b.reward + cfg.gamma * (1.0 - b.terminated) * next_q
        q = self.critic(b.obs, b.action)  # (n_critics, N)
        mse = (q - y).pow(2).mean(dim=1)  # eq. (2)'s loss of each critic
        # logged: the mean over the critics, comparable across algorithms (SAC logs the same)
        return mse.sum(), {"critic_loss": mse.mean().detach(), "q_mean": q.mean().detach()}

    def actor_loss(self, b: Batch) -> tuple[torch.Tensor, dict]:
        """-J(phi) = -(1/N) sum_t Q(s_t, mu_phi(s_t)); its gradient by autograd is minus eq. (4), the chain rule
        grad_a Q . grad_phi mu. Q is min_i Q_i (actor_q='min') or Q_1 (actor_q='q1', TD3)."""
        action = self.actor(b.obs)
        if self.config.actor_q == "q1":
            q = self.critic(b.obs, action, first=1)[0]  # Q_1 alone, without computing Q_2
        else:
            q = self.critic(b.obs, action).min(dim=0).values
        loss = -q.mean()
        return loss, {"actor_loss": loss.detach()}

    def explore(self, obs: torch.Tensor) -> torch.Tensor:
        """Eq. (1): mu'(s) = mu(s) + N, clipped to the action box."""
        noise = torch.as_tensor(self.noise(), dtype=torch.float32, device=obs.device)
        return (self.actor(obs) + noise).clamp(-1.0, 1.0)

    def reset_noise(self) -> None:
        self.noise.reset()

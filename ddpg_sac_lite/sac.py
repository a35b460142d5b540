"""Soft Actor-Critic (Haarnoja et al. 2018a, b): eq. (6)-(13) and appendix A. The temperature alpha is either fixed
or learned."""
from __future__ import annotations

import torch

from .agent import ActorCritic, adam
from .buffer import Batch
from .config import Config
from .networks import SquashedGaussianActor


class SAC(ActorCritic):
    def __init__(self, config: Config, obs_dim: int, act_dim: int, device="cpu"):
        actor = SquashedGaussianActor(obs_dim, act_dim, config.hidden_sizes, config.log_std_min, config.log_std_max)
        super().__init__(config, obs_dim, act_dim, actor, device)
        self.log_alpha = torch.nn.Parameter(torch.tensor(float(config.alpha), device=self.device).log(),
                                            requires_grad=config.autotune_alpha)
        self.target_entropy = -float(act_dim) if config.target_entropy is None else config.target_entropy
        if config.autotune_alpha:
            self.alpha_optimizer = adam([self.log_alpha], config.alpha_lr, 0.0)
        self.update_rng = self.make_generator("policy_samples")
        self.exploration_rng = self.make_generator("exploration")

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()

    def critic_loss(self, b: Batch) -> tuple[torch.Tensor, dict]:
        """Eq. (7): J_Q = 1/2 (1/N) sum_t [y_t - Q_i(s_t, a_t)]^2 for each critic i, with eq. (10)'s target
        y = r + gamma (1 - d) [min_j Q_bar_j(s', a') - alpha log pi(a'|s')], a' ~ pi(.|s').

        The entropy term sits inside the bracket, as eq. (8) put into eq. (7) gives; the paper prints it outside."""
        cfg = self.config
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(b.next_obs, self.update_rng)
            next_q = self.critic_target(b.next_obs, next_action).min(dim=0).values
            next_value = next_q - self.alpha * next_log_prob  # eq. (8), one sample of a'
            y = b.reward + cfg.gamma * (1.0 - b.terminated) * next_value
        q = self.critic(b.obs, b.action)  # (n_critics, N)
        mse = (q - y).pow(2).mean(dim=1)  # each critic's mean squared residual; eq. (7) has half of it
        # logged: the mean over the critics of the squared residual, without eq. (7)'s 1/2, as the DDPG family logs
        return 0.5 * mse.sum(), {"critic_loss": mse.mean().detach(), "q_mean": q.mean().detach()}

    def actor_loss(self, b: Batch) -> tuple[torch.Tensor, dict]:
        """Eq. (11) on the batch, (1/N) sum_t [alpha log pi(f(eps; s)|s) - min_i Q_i(s, f(eps; s))], the action
        reparameterized by eq. (12); its gradient by autograd is eq. (13)."""
        action, log_prob = self.actor.sample(b.obs, self.update_rng)
        min_q = self.critic(b.obs, action).min(dim=0).values
        loss = (self.alpha * log_prob - min_q).mean()
        # -mean log pi, one sample per state: an estimate of the policy's entropy E_s[H(pi(.|s))]
        return loss, {"actor_loss": loss.detach(), "entropy": -log_prob.detach().mean(), "alpha": self.alpha}

    def temperature_loss(self, entropy: torch.Tensor) -> torch.Tensor:
        """J(alpha) = E[-alpha log pi(a|s) - alpha H_target] = alpha (H - H_target) (Haarnoja et al. 2018b,
        eq. 18), with the actor step's entropy estimate H: alpha falls while H is above the target."""
        return self.log_alpha.exp() * (entropy - self.target_entropy)

    def explore(self, obs: torch.Tensor) -> torch.Tensor:
        """An action sampled from pi(.|s): SAC explores through its own stochastic policy."""
        return self.actor.sample(obs, self.exploration_rng)[0]

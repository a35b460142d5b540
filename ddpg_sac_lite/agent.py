"""What DDPG, twin DDPG and SAC share: the critics and their targets, the optimizers,
and the shape of one update.

An update is always: fit the critics to a target (eq. 2 for DDPG, eq. 9-10 for SAC),
improve the actor against the frozen critics (eq. 4 or 13), then let the target
networks follow (eq. 5). Subclasses supply the target and the actor loss.
"""
from __future__ import annotations

import contextlib
import copy
import warnings

import torch

from .buffer import Batch
from .config import Config, resolve_device
from .losses import bellman_loss, soft_update
from .networks import CriticEnsemble, frozen
from .numerics import (bf16_matmul_inputs, denormals_flushed, has_amx, has_bf16_matmul,
                       reaches_intra_op_threads)


class UpdateSettingWarning(UserWarning):
    """A setting of the update (precision, flush_denormals) that does not do here what it
    is for; it concerns training only, since acting and evaluation run in plain fp32."""


class OffPolicyAgent(torch.nn.Module):
    critic_loss_scale = 1.0
    """Eq. (2) is a plain mean square; SAC's eq. (7) halves it."""

    def __init__(self, config: Config, obs_dim: int, act_dim: int,
                 actor: torch.nn.Module):
        super().__init__()
        self.config, self.act_dim = config, act_dim
        self.actor = actor
        self.critic = CriticEnsemble(obs_dim, act_dim, config.hidden_sizes,
                                     config.n_critics)
        # the targets start as exact copies
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optimizer = self._adam(self.actor.parameters(), config.actor_lr,
                                          config.actor_weight_decay)
        self.critic_optimizer = self._adam(self.critic.parameters(), config.critic_lr,
                                           config.critic_weight_decay)
        if config.precision == "bf32" and not has_amx():
            warnings.warn("precision='bf32' rounds matrix inputs to bf16 only on CPUs with AMX;"
                          " this CPU has none, so the updates run in plain fp32",
                          UpdateSettingWarning)
        on_cpu = resolve_device(config.device).type == "cpu"
        if config.precision == "bf16" and on_cpu and not has_bf16_matmul():
            warnings.warn("precision='bf16' on a CPU without bf16 matrix instructions (AMX or"
                          " AVX512-BF16): torch emulates the bf16 products, so the updates run"
                          " slower than in fp32 (on an AVX2-only CPU many times slower, see"
                          " benchmarks/RESULTS.md); choose precision='fp32' here",
                          UpdateSettingWarning)
        if config.flush_denormals and config.threads > 1 and not reaches_intra_op_threads():
            warnings.warn("flush_denormals reaches only the thread that calls update here:"
                          " torch's intra-op threads do not run on libgomp, so they keep"
                          " their own flags, and a trained DDPG can update faster with"
                          " threads=1", UpdateSettingWarning)

    @staticmethod
    def _adam(params, lr: float, weight_decay: float) -> torch.optim.Adam:
        # the fused kernel does all parameters in one pass; it exists for CPU and CUDA
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)

    # ---- to be supplied by each algorithm ----
    def td_target(self, batch: Batch) -> torch.Tensor:
        raise NotImplementedError

    def actor_loss(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The actor's loss and an auxiliary output, whatever after_actor_step needs from
        the same forward pass (SAC: log pi of the sampled actions; DDPG: None)."""
        raise NotImplementedError

    def target_pairs(self) -> list[tuple[torch.nn.Module, torch.nn.Module]]:
        """(target, online) network pairs moved by the soft update."""
        return [(self.critic_target, self.critic)]

    def explore(self, obs: torch.Tensor) -> torch.Tensor:
        """The behaviour policy's action in [-1, 1]^D for one observation."""
        raise NotImplementedError

    def reset_noise(self) -> None:
        """Called at each episode start: the DDPG family restarts its noise process."""

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """The test-time (deterministic) action in [-1, 1]^D."""
        return self.actor(obs)

    # ---- the shared update ----
    def autocast(self):
        """precision='bf16': the forward passes run under bf16 autocast."""
        if self.config.precision != "bf16":
            return contextlib.nullcontext()
        device = next(self.parameters()).device
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)

    def matmul_precision(self):
        """precision='bf32': every fp32 matrix product of the update, forward and
        backward, takes bf16-rounded inputs and accumulates in fp32 (oneDNN, AMX on
        the CPU); every other number stays fp32. Restored afterwards: nothing outside
        the update, such as acting or evaluation, changes."""
        if self.config.precision != "bf32":
            return contextlib.nullcontext()
        return bf16_matmul_inputs()

    def denormal_flush(self):
        """flush_denormals: the update reads and writes denormal floats as zero."""
        if not self.config.flush_denormals:
            return contextlib.nullcontext()
        return denormals_flushed()

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One gradient step of critics and actor and one soft update.

        Returns detached tensors, so that the update needs no host sync.
        """
        with self.matmul_precision(), self.denormal_flush():
            # critics: regress onto the target, eq. (2) for DDPG, eq. (9)-(10) for SAC
            with self.autocast():
                with torch.no_grad():
                    y = self.td_target(batch)
                q = self.critic(batch.obs, batch.action)
                critic_loss = self.critic_loss_scale * bellman_loss(q, y)
            self._step(self.critic_optimizer, critic_loss)

            # actor: climb the frozen critics, eq. (4) for DDPG, eq. (13) for SAC
            with self.autocast(), frozen(self.critic):
                actor_loss, aux = self.actor_loss(batch.obs)
            self._step(self.actor_optimizer, actor_loss)
            extra_stats = self.after_actor_step(aux)

            for target, online in self.target_pairs():  # targets follow, eq. (5)
                soft_update(target, online, self.config.tau)
        return {"critic_loss": critic_loss.detach(), "actor_loss": actor_loss.detach(),
                "q_mean": q.detach().mean(),
                **{k: v.detach() for k, v in extra_stats.items()}}

    def after_actor_step(self, aux) -> dict[str, torch.Tensor]:
        """Hook for SAC's temperature step, given actor_loss's auxiliary output; returns
        statistics to log beside the losses."""
        return {}

    @staticmethod
    def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    def value_estimate(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The online critics' Q(s, a), reduced as the targets reduce theirs: the minimum
        over critics (one critic: Q1)."""
        return self.critic.min_q(obs, action)

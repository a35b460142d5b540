"""What DDPG, twin DDPG and SAC share: the critics and their targets, the optimizers,
and the shape of one update.

An update is always: fit the critics to a target (eq. 2 or 10), improve the actor
against the frozen critics (eq. 4 or 13), then let the target networks follow (eq. 5).
Subclasses supply the target and the actor loss.
"""
from __future__ import annotations

import contextlib
import copy
import ctypes
import ctypes.util
import os
import warnings

import torch

from .buffer import Batch
from .config import Config
from .losses import bellman_loss, soft_update
from .networks import CriticEnsemble, frozen


def has_amx() -> bool:
    """Whether this CPU has AMX tiles: oneDNN rounds to bf16 in its bf32 mode only there,
    and computes plain fp32 products on other CPUs."""
    return bool(getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)())


@contextlib.contextmanager
def bf16_matmul_inputs():
    """oneDNN's bf32 mode for the fp32 matrix products run inside the block.

    The setting belongs to the process: not for threads that multiply matrices at the
    same time, nor for torch.compile, which refuses it. PyTorch leaves very small
    products (m n k up to 4096) to its own fp32 kernel."""
    flags = torch.backends.mkldnn.matmul
    before = flags.fp32_precision
    flags.fp32_precision = "bf16"
    try:
        yield
    finally:
        flags.fp32_precision = before


_DENORMAL, _ONE = 1e-310, 1.0
"""A denormal double and a factor: as two names, so that Python cannot fold their
product at compile time."""


def flushes_denormals() -> bool:
    """Whether this thread's CPU now flushes denormals to zero. torch has a setter for
    this mode but no getter, so this probes it with one product of Python floats: the
    same flags govern float64 and float32 arithmetic."""
    return _DENORMAL * _ONE == 0.0


def _team_calls():
    """libgomp's GOMP_parallel, which runs a C function once on every thread of an
    OpenMP team, and the C math library's fegetenv and fesetenv; None where torch does
    not use OpenMP or ctypes cannot reach them."""
    if not torch.backends.openmp.is_available():
        return None
    try:
        # RTLD_NOLOAD: the runtime torch already loaded, found by its name, never a
        # second copy with threads of its own
        openmp = ctypes.CDLL("libgomp.so.1", mode=os.RTLD_NOLOAD)
        libm = ctypes.CDLL(ctypes.util.find_library("m"))
        run_on_team = openmp.GOMP_parallel
        get_env, set_env = libm.fegetenv, libm.fesetenv
    except (OSError, AttributeError, TypeError):
        return None
    pointer, count = ctypes.c_void_p, ctypes.c_uint
    run_on_team.argtypes = [pointer, pointer, count, count]  # fn, data, threads, flags
    run_on_team.restype = None
    return run_on_team, get_env, set_env


_TEAM_CALLS = _team_calls()


def share_fp_environment(threads: int | None = None) -> None:
    """Give each of torch's intra-op threads (or of the first `threads` OpenMP
    threads) this thread's floating-point environment, the denormal flags with it.
    The environment belongs to each thread, and torch.set_flush_denormal sets the
    calling one's only. This runs fesetenv once on every thread of an OpenMP team: the
    same threads that torch's and oneDNN's parallel loops use, which keep it until it
    is set again. A no-op where torch's threads do not run on libgomp."""
    threads = threads or torch.get_num_threads()
    if threads == 1 or _TEAM_CALLS is None:
        return
    run_on_team, get_env, set_env = _TEAM_CALLS
    env = ctypes.create_string_buffer(256)  # larger than any platform's fenv_t
    get_env(env)
    # fesetenv(&env) on each thread; its int result is dropped
    run_on_team(ctypes.cast(set_env, ctypes.c_void_p), env, threads, 0)


@contextlib.contextmanager
def denormals_flushed():
    """Inside the block the CPU reads and writes every denormal float as zero, on this
    thread and on torch's intra-op threads (the DAZ and FTZ bits of x86's MXCSR;
    elsewhere torch cannot set them, and nothing changes; the intra-op threads only
    where they run on libgomp). Afterwards every one of those threads gets this
    thread's previous mode back.

    On many x86 cores an operation on denormals takes a slow microcode path, and a
    matrix product with denormal weights can take tens of times longer. DDPG's critic
    weight decay drives the weights of dead ReLU units into that range."""
    before, threads = flushes_denormals(), torch.get_num_threads()
    try:
        torch.set_flush_denormal(True)
        share_fp_environment()
        yield
    finally:
        torch.set_flush_denormal(before)
        # also the threads of a larger team, should the block have set more
        share_fp_environment(max(threads, torch.get_num_threads()))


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
                          " this CPU has none, so the updates run in plain fp32")
        if config.flush_denormals and config.threads > 1 and _TEAM_CALLS is None:
            warnings.warn("flush_denormals reaches only the thread that calls update here:"
                          " torch's intra-op threads do not run on libgomp, so they keep"
                          " their own flags, and a trained DDPG can update faster with"
                          " threads=1")

    @staticmethod
    def _adam(params, lr: float, weight_decay: float) -> torch.optim.Adam:
        # the fused kernel does all parameters in one pass; it exists for CPU and CUDA
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)

    # ---- to be supplied by each algorithm ----
    def td_target(self, batch: Batch) -> torch.Tensor:
        raise NotImplementedError

    def actor_loss(self, obs: torch.Tensor) -> tuple[torch.Tensor, dict]:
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
                actor_loss, info = self.actor_loss(batch.obs)
            self._step(self.actor_optimizer, actor_loss)
            self.after_actor_step(info)

            for target, online in self.target_pairs():  # targets follow, eq. (5)
                soft_update(target, online, self.config.tau)
        return {"critic_loss": critic_loss.detach(), "actor_loss": actor_loss.detach(),
                "q_mean": q.detach().mean(),
                **{k: v.detach() for k, v in info.items()}}

    def after_actor_step(self, info: dict) -> None:
        """Hook for SAC's temperature step."""

    @staticmethod
    def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    def value_estimate(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The online critics' Q(s, a), reduced as the targets reduce theirs: the minimum
        over critics (one critic: Q1)."""
        return self.critic.min_q(obs, action)

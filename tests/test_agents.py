"""Agent construction, the update's invariants, action scaling and time-limit handling."""
import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch

from ddpg_sac_lite import ConfigError, EnvError, make_config, make_env
from ddpg_sac_lite import numerics
from ddpg_sac_lite.numerics import denormals_flushed, flushes_denormals, has_amx
from ddpg_sac_lite.buffer import ReplayBuffer
from ddpg_sac_lite.envs import ActionScaler
from ddpg_sac_lite.train import Trainer, make_agent


def filled_buffer(obs_dim=3, act_dim=1, n=512):
    buf = ReplayBuffer(obs_dim, act_dim, n, seed=0)
    g = torch.Generator().manual_seed(0)
    for k, v in buf.storage.items():
        v.copy_(torch.randn(v.shape, generator=g))
    buf.storage["terminated"].copy_((buf.storage["terminated"] > 1).float())
    buf.storage["action"].clamp_(-1, 1)
    buf.size = n
    return buf


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_targets_start_as_exact_copies(algo):
    agent = make_agent(make_config(algo, "Pendulum-v1", "paper"), 3, 1)
    pairs = agent.target_pairs()
    assert len(pairs) == (2 if algo != "sac" else 1)
    for target, online in pairs:
        for t, p in zip(target.parameters(), online.parameters()):
            assert torch.equal(t, p) and t.data_ptr() != p.data_ptr() and not t.requires_grad


@pytest.mark.parametrize("algo,n", [("ddpg", 1), ("twin-ddpg", 2), ("sac", 2)])
def test_paper_preset_matches_table_1(algo, n):
    cfg = make_config(algo, "Walker2d-v4", "paper")
    assert (cfg.gamma, cfg.buffer_size, cfg.batch_size, cfg.warmup_steps, cfg.update_every) == \
        (0.99, 100_000, 256, 4096, 4)
    assert cfg.n_critics == n
    if algo == "sac":
        assert (cfg.hidden_sizes, cfg.tau, cfg.actor_lr, cfg.critic_lr, cfg.alpha) == ((256, 256), 5e-3, 3e-4, 3e-4, 0.5)
        assert (cfg.log_std_min, cfg.log_std_max, cfg.autotune_alpha) == (-10.0, 10.0, False)
    else:
        assert (cfg.hidden_sizes, cfg.tau, cfg.actor_lr, cfg.critic_lr) == ((400, 300), 1e-3, 1e-4, 1e-3)
        assert (cfg.actor_weight_decay, cfg.critic_weight_decay) == (1e-9, 1e-2)
        assert (cfg.noise, cfg.noise_theta, cfg.noise_sigma) == ("ou", 0.15, 0.2)


@pytest.mark.parametrize("algo,actor_q", [("ddpg", "min"), ("twin-ddpg", "min"), ("twin-ddpg", "q1"), ("sac", "min")])
def test_update_changes_actor_and_critic_only_through_their_own_losses(algo, actor_q):
    """The actor step leaves the critic as the critic step made it; targets move by exactly tau."""
    torch.manual_seed(0)
    cfg = make_config(algo, "Pendulum-v1", "quick", actor_q=actor_q, tau=0.25)
    agent = make_agent(cfg, 3, 1)
    buf = filled_buffer()
    before = {k: v.clone() for k, v in agent.state_dict().items()}
    seen = {}
    original = agent.actor_optimizer.step

    def record_then_step(*a, **kw):  # the critic must be final before the actor's step
        seen.update({k: v.clone() for k, v in agent.critic.state_dict().items()})
        return original(*a, **kw)
    agent.actor_optimizer.step = record_then_step
    stats = agent.update(buf.sample(64))
    after = agent.state_dict()
    for k, v in agent.critic.state_dict().items():
        assert torch.equal(v, seen[k])  # unchanged by the actor step
        assert not torch.equal(v, before["critic." + k])  # changed by the critic step
    for name, p in agent.actor.state_dict().items():
        assert not torch.equal(p, before["actor." + name])
    for k, v in agent.critic_target.state_dict().items():
        expected = 0.75 * before["critic_target." + k] + 0.25 * after["critic." + k]
        assert torch.allclose(v, expected, atol=1e-6)
    assert all(torch.isfinite(v) for v in stats.values())


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg"])
def test_actor_step_adds_no_gradient_to_the_critics(algo):
    """After an update the critics hold the gradient of the critic loss alone: the actor step, run on frozen critics,
    added nothing to it (without `frozen`, the actor loss's gradient would pile onto theirs)."""
    from ddpg_sac_lite.losses import bellman_loss
    torch.manual_seed(0)
    agent = make_agent(make_config(algo, "Pendulum-v1", "quick"), 3, 1)
    batch = filled_buffer().sample(64)
    reference = copy.deepcopy(agent)
    agent.update(batch)
    with torch.no_grad():
        y = reference.td_target(batch)  # deterministic for the DDPG family
    bellman_loss(reference.critic(batch.obs, batch.action), y).backward()
    for got, want in zip(agent.critic.parameters(), reference.critic.parameters()):
        assert torch.equal(got.grad, want.grad)


def test_sac_critic_loss_is_half_the_bellman_loss_of_eq_7():
    """SAC's critic loss is eq. (7)'s: half of eq. (2)'s sum of mean squares, on the target of eq. (10)."""
    from ddpg_sac_lite.losses import bellman_loss
    agent = make_agent(make_config("sac", "Pendulum-v1", "quick"), 3, 1)
    batch = filled_buffer().sample(64)
    torch.manual_seed(3)  # the same draw of a' ~ pi(.|s') in both
    with torch.no_grad():
        expected = 0.5 * bellman_loss(agent.critic(batch.obs, batch.action), agent.td_target(batch))
    torch.manual_seed(3)
    assert torch.allclose(agent.update(batch)["critic_loss"], expected)


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_td_target_reads_the_target_networks(algo):
    """Once an update has moved the online networks away from their targets, td_target is eq. (2) or (10) written
    out with the target critics (and DDPG's target actor), not with the online ones."""
    torch.manual_seed(0)
    agent = make_agent(make_config(algo, "Pendulum-v1", "quick", tau=0.5), 3, 1)
    buf = filled_buffer()
    agent.update(buf.sample(64))
    b = buf.sample(64)
    gamma = agent.config.gamma
    with torch.no_grad():
        assert not torch.allclose(agent.critic(b.next_obs, b.action), agent.critic_target(b.next_obs, b.action))
        torch.manual_seed(1)
        got = agent.td_target(b)
        torch.manual_seed(1)
        if algo == "sac":
            a_next, log_pi = agent.actor.sample(b.next_obs)
            value = agent.critic_target(b.next_obs, a_next).min(0).values - agent.alpha * log_pi
        else:
            value = agent.critic_target(b.next_obs, agent.actor_target(b.next_obs)).min(0).values
            assert not torch.allclose(agent.actor(b.next_obs), agent.actor_target(b.next_obs))
    assert torch.allclose(got, b.reward + gamma * (1 - b.terminated) * value)


def test_temperature_step_runs_only_when_alpha_is_learned():
    """With autotune_alpha, an update moves log alpha by the temperature loss; with a fixed alpha it stays put."""
    buf = filled_buffer()
    for autotune in (True, False):
        torch.manual_seed(0)
        agent = make_agent(make_config("sac", "Pendulum-v1", "quick", autotune_alpha=autotune), 3, 1)
        before = agent.log_alpha.item()
        stats = agent.update(buf.sample(64))
        if autotune:
            # one Adam step moves log alpha by about its learning rate, against the sign of the slope
            # -(log pi + H_target), whose batch mean is entropy - target
            slope = -(agent.target_entropy - stats["entropy"].item())
            assert agent.log_alpha.item() == pytest.approx(before - np.sign(slope) * agent.config.alpha_lr, abs=1e-6)
        else:
            assert agent.log_alpha.item() == before


def test_ddpg_explores_around_its_action_within_the_box():
    """Eq. (1): the behaviour action is the actor's plus noise, clipped to [-1, 1]; a new episode restarts OU."""
    torch.manual_seed(0)
    agent = make_agent(make_config("ddpg", "Pendulum-v1", "paper"), 3, 1)
    obs = torch.randn(3)
    actions = torch.stack([agent.explore(obs) for _ in range(200)])
    assert actions.abs().max() <= 1.0 and actions.std() > 0.05
    assert not torch.allclose(actions, agent.act(obs).expand_as(actions))
    agent.reset_noise()
    assert np.all(agent.noise.x == 0)


def test_bf16_update_runs_the_actor_in_bf16():
    """precision='bf16' reaches the update itself: the actor's first layer computes in bf16 inside update()."""
    torch.manual_seed(0)
    agent = make_agent(make_config("ddpg", "Pendulum-v1", "quick", precision="bf16"), 3, 1)
    dtypes = []
    hook = agent.actor.net[0].register_forward_hook(lambda m, i, out: dtypes.append(out.dtype))
    agent.update(filled_buffer().sample(64))
    hook.remove()
    assert dtypes and set(dtypes) == {torch.bfloat16}
    agent.actor(torch.randn(2, 3))  # outside the update: fp32 again
    assert agent.actor.net[0](torch.randn(2, 3)).dtype == torch.float32


def test_action_scaler_maps_box_bounds():
    scaler = ActionScaler(gym.spaces.Box(low=np.array([-2.0, 0.0]), high=np.array([2.0, 10.0])))
    assert np.allclose(scaler.to_env([-1, -1]), [-2, 0]) and np.allclose(scaler.to_env([1, 1]), [2, 10])
    assert np.allclose(scaler.to_env([0, 0]), [0, 5])
    assert np.allclose(scaler.to_policy(scaler.to_env([0.3, -0.7])), [0.3, -0.7])


def test_pendulum_actions_reach_its_bounds():
    """Pendulum-v1's torque lies in [-2, 2]; a saturated policy action must reach 2, not 1."""
    trainer = Trainer(make_config("ddpg", "Pendulum-v1", "quick", total_steps=5))
    assert np.allclose(trainer.scaler.to_env(np.array([1.0])), [2.0])


def test_truncation_is_not_termination():
    """Pendulum-v1 only ever truncates (200 steps): every stored d_t must be 0, so every target bootstraps."""
    trainer = Trainer(make_config("sac", "Pendulum-v1", "quick", total_steps=450, warmup_steps=450))
    trainer.run()
    assert trainer.state.episode == 2
    assert trainer.buffer.storage["terminated"][: len(trainer.buffer)].sum() == 0


def test_walker_falls_are_terminations():
    """Random actions make Walker2d-v4 fall: each fall is stored as d_t = 1, on the episode's last step only."""
    trainer = Trainer(make_config("sac", "Walker2d-v4", "paper", total_steps=600, warmup_steps=600,
                                  eval_every=10_000))
    trainer.run()
    d = trainer.buffer.storage["terminated"][: len(trainer.buffer)]
    assert d.sum() == trainer.state.episode >= 2  # every finished random episode ended by falling


def test_td3_actor_objective_uses_q1_only():
    torch.manual_seed(0)
    agent = make_agent(make_config("twin-ddpg", "Pendulum-v1", "quick", actor_q="q1"), 3, 1)
    obs = torch.randn(16, 3)
    loss, _ = agent.actor_loss(obs)
    with torch.no_grad():
        q = agent.critic(obs, agent.actor(obs))
    assert torch.allclose(loss, -q[0].mean()) and not torch.allclose(loss, -q.min(0).values.mean())
    agent.config = agent.config.replace(actor_q="min")  # the paper's code: the actor climbs min(Q1, Q2)
    loss, _ = agent.actor_loss(obs)
    assert torch.allclose(loss, -q.min(0).values.mean()) and not torch.allclose(loss, -q[0].mean())


def test_sac_acting_without_log_prob_draws_the_same_action():
    agent = make_agent(make_config("sac", "Pendulum-v1", "quick"), 3, 1)
    obs = torch.randn(5, 3)
    torch.manual_seed(1)
    full, log_prob = agent.actor.sample(obs)
    torch.manual_seed(1)
    action, none = agent.actor.sample(obs, with_log_prob=False)
    assert torch.equal(full, action) and none is None and log_prob.shape == (5,)
    torch.manual_seed(1)
    assert torch.equal(agent.explore(obs), full)  # the behaviour policy is this sample


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_bf16_update_keeps_values_losses_and_statistics_in_fp32(algo):
    """Under bf16 autocast the critic's output layer stays fp32: a Q near 300 keeps its fractional part."""
    torch.manual_seed(0)
    agent = make_agent(make_config(algo, "Pendulum-v1", "quick", precision="bf16"), 3, 1)
    stats = agent.update(filled_buffer().sample(64))
    assert all(v.dtype == torch.float32 for v in stats.values()), {k: v.dtype for k, v in stats.items()}
    obs, act = torch.randn(4, 3), torch.rand(4, 1)
    with torch.no_grad():
        agent.critic.biases[-1].fill_(300.123)
        exact = agent.critic(obs, act)
        with agent.autocast():
            q = agent.critic(obs, act)
    # bf16 spaces its numbers 2 apart between 256 and 512; the bf16 layers' rounding moves Q by far less
    assert q.dtype == torch.float32 and torch.allclose(q, exact, atol=0.1) and not torch.equal(q, exact)


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_bf32_rounds_the_update_matmuls_forward_and_backward_and_nothing_else(algo):
    """precision='bf32' switches oneDNN's fp32 matrix products to bf16 inputs for the update alone."""
    flags = torch.backends.mkldnn.matmul
    outside = flags.fp32_precision
    x, w = torch.randn(64, 64), torch.randn(64, 64)
    exact = x @ w
    agents = {}
    for precision in ["fp32", "bf32"]:
        torch.manual_seed(0)
        agents[precision] = make_agent(make_config(algo, "Pendulum-v1", "quick", precision=precision), 3, 1)
    seen = {name: [] for name in agents}
    for name, agent in agents.items():
        # during the critic step's backward and the actor step's backward
        agent.critic.weights[0].register_hook(lambda grad, name=name: seen[name].append(flags.fp32_precision))
        next(agent.actor.parameters()).register_hook(lambda grad, name=name: seen[name].append(flags.fp32_precision))
    batch = filled_buffer().sample(64)
    stats = {name: agent.update(batch) for name, agent in agents.items()}
    assert seen == {"fp32": [outside, outside], "bf32": ["bf16", "bf16"]}, seen
    assert flags.fp32_precision == outside, "the update left the process-wide setting changed"
    assert all(v.dtype == torch.float32 for v in stats["bf32"].values())
    assert all(p.dtype == torch.float32 for p in agents["bf32"].parameters())
    # a matrix product after the update is the plain fp32 one it was before
    assert torch.equal(x @ w, exact)
    if has_amx():
        # same weights and batch: the bf16 rounding of the inputs moves the loss by far more than the order
        # of fp32 sums would (about 1e-7 relative), and by far less than learning does
        loss = {name: s["critic_loss"] for name, s in stats.items()}
        assert 1e-5 < abs(loss["bf32"] / loss["fp32"] - 1) < 0.05, loss


def test_update_restores_the_process_settings_when_it_fails():
    flags = torch.backends.mkldnn.matmul
    outside = flags.fp32_precision
    agent = make_agent(make_config("sac", "Pendulum-v1", "quick", precision="bf32"), 3, 1)
    wrong = filled_buffer(obs_dim=4).sample(8)  # observations of the wrong size
    with pytest.raises(RuntimeError):
        agent.update(wrong)
    assert flags.fp32_precision == outside
    assert not flushes_denormals()


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_update_flushes_denormals_and_restores_the_mode(algo):
    agent = make_agent(make_config(algo, "Pendulum-v1", "quick"), 3, 1)
    seen = []
    # during the critic step's backward and the actor step's backward
    agent.critic.weights[0].register_hook(lambda grad: seen.append(flushes_denormals()))
    next(agent.actor.parameters()).register_hook(lambda grad: seen.append(flushes_denormals()))
    batch = filled_buffer().sample(64)
    assert not flushes_denormals()
    agent.update(batch)
    assert seen == [True, True] and not flushes_denormals()
    seen.clear()
    agent.config = agent.config.replace(flush_denormals=False)
    agent.update(batch)
    assert seen == [False, False]
    torch.set_flush_denormal(True)
    try:
        agent.update(batch)
        assert flushes_denormals(), "the update turned off a mode that was on before it"
    finally:
        torch.set_flush_denormal(False)


def share_flushed_by_intra_op_threads() -> float:
    """The share of a product, split over torch's intra-op threads, whose denormal results came out as zero:
    1.0 when every thread flushes, 0.0 when none does, 0.5 when one of two does."""
    # a denormal from its bits (1.5e-39): converting a number to float32 on a flushing thread would give 0
    denormals = torch.full((torch.get_num_threads() * 65536,), 1 << 20, dtype=torch.int32).view(torch.float32)
    return ((denormals * 1.0) == 0).double().mean().item()


@pytest.mark.skipif(not numerics.reaches_intra_op_threads(), reason="torch's intra-op threads do not run on libgomp")
def test_update_flushes_denormals_on_every_intra_op_thread():
    """The flags belong to each thread, so with threads > 1 the worker threads must get them too."""
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert share_flushed_by_intra_op_threads() == 0.0  # also starts the worker, unflushed
        if not torch.set_flush_denormal(True):
            pytest.skip("this CPU has no flush-to-zero mode that torch can set")
        # the caller alone: the worker computes its half unflushed, so the check sees two threads
        assert share_flushed_by_intra_op_threads() == 0.5
        torch.set_flush_denormal(False)
        agent = make_agent(make_config("ddpg", "Pendulum-v1", "quick"), 3, 1)
        seen = []
        agent.critic.weights[0].register_hook(lambda grad: seen.append(share_flushed_by_intra_op_threads()))
        agent.update(filled_buffer().sample(64))
        assert seen == [1.0] and share_flushed_by_intra_op_threads() == 0.0
    finally:
        torch.set_flush_denormal(False)
        torch.set_num_threads(threads)


@pytest.mark.skipif(not numerics.reaches_intra_op_threads(), reason="torch's intra-op threads do not run on libgomp")
def test_denormals_flushed_restores_threads_dropped_inside_the_block():
    """A block that lowers the thread count still leaves every worker unflushed afterwards."""
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with denormals_flushed():
            torch.set_num_threads(1)
        torch.set_num_threads(2)
        assert share_flushed_by_intra_op_threads() == 0.0
    finally:
        torch.set_num_threads(threads)


def dead_units_with_denormal_weights(agent, value: float) -> None:
    """Kill a third of the critics' first hidden units (their ReLU outputs 0 for every input) and set the
    weights leaving them to `value`: the state that L2 weight decay drives such weights into."""
    dead = torch.arange(agent.critic.weights[0].shape[-1]) % 3 == 0
    with torch.no_grad():
        agent.critic.weights[0][:, :, dead] = 0.0
        agent.critic.biases[0][:, :, dead] = -1.0
        agent.critic.weights[1][:, dead, :] = value


@pytest.mark.parametrize("algo", ["ddpg", "twin-ddpg", "sac"])
def test_denormal_weights_update_exactly_as_zeros(algo):
    """Inside the update a denormal reads as zero, so an agent whose dead units carry denormal weights and its
    copy with zeros there take the same step, bit for bit. Without the flush, Adam would lift those weights
    to normal floats near -1e-36 instead: weight decay alone moves them, by lr m / eps."""
    batch = filled_buffer().sample(64)
    final = {}
    for flush in [True, False]:
        torch.manual_seed(0)
        config = make_config(algo, "Pendulum-v1", "quick", critic_weight_decay=1e-2, flush_denormals=flush)
        agents = {"denormals": make_agent(config, 3, 1)}
        agents["zeros"] = copy.deepcopy(agents["denormals"])
        dead_units_with_denormal_weights(agents["denormals"], 1e-39)
        dead_units_with_denormal_weights(agents["zeros"], 0.0)
        stats = {}
        for name, agent in agents.items():
            torch.manual_seed(1)  # SAC's action samples
            for _ in range(3):
                stats[name] = agent.update(batch)
        final[flush] = [torch.equal(p, z) for p, z in zip(agents["denormals"].parameters(),
                                                           agents["zeros"].parameters())]
        if flush:
            assert all(final[flush]), final[flush]
            assert all(torch.equal(stats["denormals"][k], stats["zeros"][k]) for k in stats["zeros"])
    # the check has power: with flush_denormals=False, the dead units' weights differ
    assert not all(final[False])


def test_flush_warns_where_it_cannot_reach_the_intra_op_threads(monkeypatch):
    monkeypatch.setattr(numerics, "_TEAM_CALLS", None)
    with pytest.warns(UserWarning, match="flush_denormals reaches only the thread that calls update here"):
        make_agent(make_config("ddpg", "Pendulum-v1", "quick", threads=2), 3, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one thread: nothing to warn of
        make_agent(make_config("ddpg", "Pendulum-v1", "quick", threads=1), 3, 1)


def test_bf32_warns_where_it_would_compute_plain_fp32(monkeypatch):
    import ddpg_sac_lite.agent as agent_module
    monkeypatch.setattr(agent_module, "has_amx", lambda: False)
    with pytest.warns(UserWarning, match="only on CPUs with AMX; this CPU has none"):
        make_agent(make_config("sac", "Pendulum-v1", "quick", precision="bf32"), 3, 1)


def test_bf16_warns_on_a_cpu_that_emulates_it(monkeypatch):
    """Without AMX or AVX512-BF16, bf16 autocast ran at 0.07-0.10x SB3's speed on an AMD EPYC
    (benchmarks/throughput_amd_epyc.csv): the package says so when such an agent is built."""
    import ddpg_sac_lite.agent as agent_module
    monkeypatch.setattr(agent_module, "has_bf16_matmul", lambda: False)
    with pytest.warns(agent_module.UpdateSettingWarning,
                      match="precision='bf16' on a CPU without bf16 matrix instructions"):
        make_agent(make_config("sac", "Pendulum-v1", "quick", precision="bf16"), 3, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # fp32 is not emulated anywhere
        make_agent(make_config("sac", "Pendulum-v1", "quick", precision="fp32"), 3, 1)
    monkeypatch.setattr(agent_module, "has_bf16_matmul", lambda: True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_agent(make_config("ddpg", "Pendulum-v1", "quick", precision="bf16"), 3, 1)


def test_bf32_is_for_the_cpu():
    with pytest.raises(ConfigError, match="precision='bf32' is oneDNN's mode for CPU matrix products, so it needs "
                                          "device='cpu', not device='cuda'; on a GPU choose precision='bf16'"):
        make_config("sac", precision="bf32", device="cuda")
    with pytest.raises(ConfigError, match="precision='fp16': choose 'fp32', 'bf16' or 'bf32'"):
        make_config("sac", precision="fp16")


@pytest.mark.parametrize("algo,n,fits", [("ddpg", 1, True), ("ddpg", 2, False), ("twin-ddpg", 1, False),
                                         ("twin-ddpg", 3, True), ("sac", 1, True)])
def test_algo_name_must_match_its_critics(algo, n, fits):
    """Results are labelled by algo, so a 'ddpg' with two critics would be twin DDPG under DDPG's name."""
    if fits:
        assert make_config(algo, "Pendulum-v1", "quick", n_critics=n).n_critics == n
    else:
        fix = {"ddpg": "n_critics=1, or algo='twin-ddpg'", "twin-ddpg": "n_critics=2, or algo='ddpg'"}[algo]
        with pytest.raises(ConfigError, match=f"n_critics={n} does not fit algo='{algo}'; use {fix}"):
            make_config(algo, "Pendulum-v1", "quick", n_critics=n)


def test_unstable_ou_noise_and_unknown_noise_are_refused():
    with pytest.raises(ConfigError, match="noise_theta \\* noise_dt = 2 must be below 2"):
        make_config("ddpg", noise_theta=2.0, noise_dt=1.0)
    from ddpg_sac_lite.noise import make_noise
    with pytest.raises(ValueError, match="noise kind 'pink' is unknown"):
        make_noise("pink", 2, 0.15, 0.2, 0.01, seed=0)


def test_unbounded_actions_are_refused():
    gym.register("UnboundedActions-v0", entry_point=_UnboundedEnv)
    try:
        with pytest.raises(EnvError, match="unbounded actions"):
            make_env("UnboundedActions-v0")
    finally:
        gym.registry.pop("UnboundedActions-v0")


class _UnboundedEnv(gym.Env):
    def __init__(self, render_mode=None):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,))
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (1,))


def test_updates_start_after_the_warm_up_and_come_every_update_every_steps():
    """The loop's cadence: no update during the warm-up, then one at every update_every-th step."""
    from ddpg_sac_lite import train
    cfg = make_config("ddpg", "Pendulum-v1", "quick", total_steps=1000, warmup_steps=200, update_every=4,
                      eval_every=500, eval_episodes=1, hidden_sizes=(16, 16), batch_size=32)
    _, history = train(cfg)
    # steps 204, 208, ..., 500 and then on to 1000
    assert history["updates"].tolist() == [(500 - 204) // 4 + 1, (1000 - 204) // 4 + 1]


def test_a_loaded_agent_does_not_warn_about_its_update_settings(tmp_path, monkeypatch):
    """Loading a run's agent to act or evaluate (the book renders the committed actors) says nothing about
    settings that only the update uses, while building the same agent to train still warns."""
    import ddpg_sac_lite.agent as agent_module
    from ddpg_sac_lite import train
    from ddpg_sac_lite.train import load_committed_actor
    config = make_config("sac", "Pendulum-v1", "quick", precision="bf16", total_steps=300, warmup_steps=100,
                         eval_every=300, eval_episodes=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", agent_module.UpdateSettingWarning)  # training warns on such a CPU
        train(config, run_dir=tmp_path)
    monkeypatch.setattr(agent_module, "has_bf16_matmul", lambda: False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_committed_actor(tmp_path)
    with pytest.warns(agent_module.UpdateSettingWarning, match="precision='bf16' on a CPU without"):
        make_agent(config, 3, 1)

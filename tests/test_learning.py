"""Each algorithm learns Pendulum-v1 at a small budget (quick preset: 64-64 networks, one update per step).

Baseline: a uniformly random policy scores about -1200 on Pendulum-v1 (measured below, not assumed).
Seen on the 2-core development CPU at 6000 steps, seed 0 (final test return over 5 episodes): DDPG -149.3,
twin DDPG -150.1, SAC -148.5, in 25-33 s each with other jobs running beside. The pass mark, -400, is far above
the random baseline and well below a solved pendulum (-150). SAC also runs with precision='bf32' (bf16-rounded
matmul inputs, on CPUs with AMX) to the same pass mark.
"""
import pytest

from ddpg_sac_lite import make_config, train
from ddpg_sac_lite.numerics import has_amx
from ddpg_sac_lite.evaluate import random_policy_return


def test_random_baseline_is_poor():
    assert random_policy_return("Pendulum-v1") < -900


@pytest.mark.parametrize("algo,precision", [("ddpg", "fp32"), ("twin-ddpg", "fp32"), ("sac", "fp32"),
                                             ("sac", "bf32")])
def test_learns_pendulum(algo, precision):
    if precision == "bf32" and not has_amx():
        pytest.skip("without AMX, bf32 computes plain fp32: the fp32 case covers it")
    _, history = train(make_config(algo, "Pendulum-v1", "quick", total_steps=6000, seed=0, precision=precision))
    final = history["test_return"].iloc[-1]
    assert final > -400, f"{algo} {precision}: final test return {final:.0f} (random policy about -1200)"
    assert final > random_policy_return("Pendulum-v1") + 600


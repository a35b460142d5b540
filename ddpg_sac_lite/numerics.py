"""The numerics of an update, apart from its equations: bf16-rounded matrix inputs (bf32) and the flush of
denormal floats to zero, on the calling thread and on torch's intra-op threads.

Neither changes the equations an update computes, only how its floats are rounded; each is a setting of oneDNN or
of the CPU that OffPolicyAgent.update switches on for the update alone.
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os

import torch


def has_amx() -> bool:
    """Whether this CPU has AMX tiles: oneDNN rounds to bf16 in its bf32 mode only there,
    and computes plain fp32 products on other CPUs."""
    return bool(getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)())


def has_bf16_matmul() -> bool:
    """Whether this CPU multiplies bf16 matrices in hardware (AMX or AVX512-BF16);
    without either, torch emulates bf16 products, more slowly than fp32 ones."""
    avx512_bf16 = getattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)()
    return has_amx() or bool(avx512_bf16)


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


def reaches_intra_op_threads() -> bool:
    """Whether share_fp_environment can reach torch's intra-op threads here (they run on libgomp)."""
    return _TEAM_CALLS is not None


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

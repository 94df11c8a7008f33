"""Batched rebound sweeps split across devices (``core.sharding``, ``scenes.batch``).

XLA fixes the number of host (CPU) devices when JAX starts, so each check
runs in a fresh interpreter with ``XLA_FLAGS=--xla_force_host_platform_device_count``
set before ``jax`` is imported. Members are independent, so where a member
runs cannot change its arithmetic beyond the order of round-off of XLA's
kernels compiled for another per-device batch size.
"""

import os
import pathlib
import socket
import subprocess
import sys
import textwrap

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

# The cheap rebound set-up of tests/ibm/test_batch.py (D/dx = 6, (r, z) grid
# 14 x 42, 20 prescribed + 97 free steps, first contact at t ~ 0.0105 s), five
# members (not a multiple of four devices, so three padded ones) with
# falling restitution: more viscous fluid and lower dry restitution.
SETUP = textwrap.dedent(
    """
    import jax
    jax.config.update("jax_enable_x64", True)
    import numpy as np
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.batch import simulate_batch

    spec = registry.get("rebound")
    base = dict(geometry="axisymmetric", resolution=6, diameter=3e-3, rho_f=935.0,
                box=(12e-3, 12e-3, 21e-3), release_height=7.5e-3, release_velocity=0.585,
                approach_length=3e-3, t_end=T_END)
    MEMBERS = [(0.02, 0.97), (0.03, 0.9), (0.04, 0.8), (0.05, 0.7), (0.06, 0.6)]
    sets = [spec.resolve(**dict(base, mu=mu, e_max=e)) for mu, e in MEMBERS]
    """
)

FOUR_VS_ONE = textwrap.dedent(
    """
    import re
    from jax.sharding import PartitionSpec
    from ibmdem_jax.core.sharding import batch_map, shard_batch
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scenes.batch import _stack

    assert jax.device_count() == 4, jax.devices()
    s4, m4, i4 = simulate_batch("rebound", sets, progress=False)
    s1, m1, i1 = simulate_batch("rebound", sets, progress=False, devices=jax.devices()[:1])

    # the final state as the rollout left it: padded to 8, split 2 members a device
    assert (i4["layout"].size, i4["layout"].padded, i1["layout"].padded) == (5, 8, 5)
    for x in jax.tree_util.tree_leaves(i4["state"]):
        assert len(x.sharding.device_set) == 4 and x.sharding.spec == PartitionSpec("batch")
        assert {sh.data.shape[0] for sh in x.addressable_shards} == {2}
        host = np.asarray(x)  # padded members repeat the last one, same run
        np.testing.assert_array_equal(host[5:], np.broadcast_to(host[4], host[5:].shape))
    for x in jax.tree_util.tree_leaves(i1["state"]):
        assert len(x.sharding.device_set) == 1

    # every series of every member; padded members dropped
    assert len(s4) == len(s1) == len(m4) == 5
    for a, b in zip(s4, s1):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k].shape == b[k].shape and a[k].shape[0] == i1["n_steps"], k
            np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12, err_msg=k)
    for a, b in zip(m4, m1):
        for k in a:
            np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12, err_msg=k)
    e = [m["restitution"] for m in m4]
    assert all(m["rebounded"] for m in m4) and all(np.diff(e) < 0), e

    # the compiled chunk of the batched step: the members need no communication,
    # so no field-sized collective (only the per-step series are gathered)
    sims = [make_simulation(spec.build(p)) for p in sets]
    state, lay = shard_batch(_stack([s.state for s in sims]))
    params, _ = shard_batch(_stack([s.params for s in sims]), replicate=True)
    step = batch_map(sims[0].step, lay)
    hlo = jax.jit(lambda s: step(s, params)).lower(state).compile().as_text()
    coll = re.findall(r"(all-gather|all-reduce|all-to-all|collective-permute)\\(", hlo)
    assert not coll, coll
    print("OK", e)
    """
)


def _run(code: str, n_devices: int, timeout: float = 300, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu")
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n_devices}"
    env.update(env_extra or {})
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.slow
def test_four_devices_match_one_device():
    """Five rebound members (mu 0.02..0.06 Pa s, e_max 0.97..0.6) on 4 virtual
    CPU devices and on 1: the state stays split along the batch axis (2 members
    a device, 3 padded), and every series and metric agrees with the one-device
    run to 1e-12 relative and absolute in float64 (measured: 4e-16, the
    round-off of the vectorised kernels; a member's arithmetic is its own)."""
    proc = _run(SETUP.replace("T_END", "0.03") + FOUR_VS_ONE, 4)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "OK" in proc.stdout


TWO_PROCESSES = textwrap.dedent(
    """
    import sys
    pid, port, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    jax.distributed.initialize(f"127.0.0.1:{port}", num_processes=2, process_id=pid)
    assert (jax.process_count(), jax.local_device_count(), jax.device_count()) == (2, 2, 4)
    ser, met, info = simulate_batch("rebound", sets, progress=False)
    u = info["state"].fluid.u[0]
    assert not u.is_fully_addressable and len(u.sharding.device_set) == 4
    np.savez(out, **{f"{i}_{k}": v for i, s in enumerate(ser) for k, v in s.items()})
    """
)


@pytest.mark.slow
def test_two_processes_match_one_device(tmp_path):
    """The same sweep (shortened to the approach and a few free steps) on two
    processes of two virtual CPU devices each, joined by
    ``jax.distributed.initialize`` on localhost: each process reads back the
    whole series, equal (1e-12, float64) to a one-device run."""
    setup = SETUP.replace("T_END", "0.008")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = str(s.getsockname()[1])
    procs = []
    for pid in (0, 1):
        code = setup + TWO_PROCESSES
        args = [sys.executable, "-c", code, str(pid), port, str(tmp_path / f"p{pid}.npz")]
        env = dict(os.environ, PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu")
        env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
        procs.append(subprocess.Popen(args, env=env, stderr=subprocess.PIPE, text=True))
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs[0][-3000:] + errs[1][-3000:]
    ref = setup + textwrap.dedent(
        f"""
        ser, met, info = simulate_batch("rebound", sets, progress=False)
        for pid in (0, 1):
            got = np.load({str(tmp_path)!r} + f"/p{{pid}}.npz")
            for i, s in enumerate(ser):
                for k, v in s.items():
                    np.testing.assert_allclose(got[f"{{i}}_{{k}}"], v, rtol=1e-12, atol=1e-12)
        print("OK")
        """
    )
    proc = _run(ref, 1)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "OK" in proc.stdout

"""Host rollout loop: early stop (``until``) and reuse of compiled chunks."""

import jax.numpy as jnp
import numpy as np

from ibmdem_jax.dem import DEMParams, Effects, make_dem_step, make_particles, rollout_dem
from ibmdem_jax.dem.simulate import make_chunk_runner
from ibmdem_jax.dem.space import make_space
from ibmdem_jax.dem.walls import make_walls

F64 = jnp.float64
G = 9.81


def _falling_sphere():
    """One sphere of R = 1 mm at z = 5 mm above a floor, falling from rest."""
    space = make_space([1.0] * 3, dtype=F64)
    walls = make_walls([[0, 0, 0]], [[0, 0, 1.0]], dtype=F64)
    init_fn, step_fn = make_dem_step(Effects(pair_contacts=False), space, walls)
    p = make_particles([[0.0, 0.0, 5e-3]], 1e-3, 2500.0, dtype=F64)
    params = DEMParams(e_max=0.9, t_c=1e-4, mu_c=0.3, dtype=F64)
    f_g = jnp.array([[0.0, 0.0, -G]]) * p.mass[:, None]
    return init_fn(p, params), step_fn, params, f_g


def test_until_ends_after_the_chunk_that_returns_true():
    st, step_fn, params, f_g = _falling_sphere()
    dt, chunk = 5e-6, 50
    speeds = []

    def until(s):  # free fall over 0.75 ms: no contact (the gap is 4 mm)
        speeds.append(float(jnp.abs(s.particles.vel[0, 2])))
        return len(speeds) == 3

    out, obs = rollout_dem(
        step_fn,
        st,
        params,
        10 * chunk,
        dt,
        external_force=f_g,
        chunk=chunk,
        until=until,
        observe=lambda s: s.particles.vel[0, 2],
    )
    assert len(speeds) == 3
    assert obs.shape == (3 * chunk,)
    t = 3 * chunk * dt
    assert abs(float(out.time) - t) < 1e-15
    # velocity Verlet with a constant force is exact: v = -g t to round-off
    np.testing.assert_allclose(obs[-1], -G * t, rtol=1e-12)


def test_chunk_runner_is_reused_per_step_function():
    st, step_fn, params, f_g = _falling_sphere()
    assert make_chunk_runner(step_fn, 20) is make_chunk_runner(step_fn, 20)
    assert make_chunk_runner(step_fn, 20) is not make_chunk_runner(step_fn, 21)
    a, _ = rollout_dem(step_fn, st, params, 40, 5e-6, external_force=f_g, chunk=20)
    b, _ = rollout_dem(step_fn, st, params, 40, 5e-6, external_force=f_g, chunk=20)
    assert np.array_equal(np.asarray(a.particles.pos), np.asarray(b.particles.pos))

"""One run split across devices: the fluid grid in slabs (``core.grid_sharding``).

XLA fixes the number of host (CPU) devices when JAX starts, so each check runs
in a fresh interpreter with ``XLA_FLAGS=--xla_force_host_platform_device_count=4``
set before ``jax`` is imported; the one-device reference is the same step
jitted without shardings in that process (it runs on device 0).

Tolerance: the partitioned program performs the same floating-point
operations as the one-device program except that reductions over the grid
(the pressure's mean, the IBM force and torque integrals, FFT butterflies
regrouped around the gathers) are summed per slab and then across slabs, a
different association: velocities then differ by a few ulps (measured 1e-15
of their scale). The pressure is the projection's correction, computed from
the divergence of a nearly divergence-free ``u*``: its terms ``~U/h`` cancel
to ``|div u*|``, by a factor ``U / (h |div u*|)`` ~ 250 in the random fields
of the fluid check, which multiplies the round-off of the pressure relative to
its own scale (measured 1e-13 there, 5e-16 in the coupled check). 1e-12 of
each field's scale (its max abs) bounds both with a margin of 10 at least.
The angular velocity is compared on the scale
``U / R`` (the largest particle speed over the radius, the rotation whose
surface speed matches the translation): the spheres' torques nearly cancel,
so ``max|omega|`` is 1e-4 of that scale and its own max would amplify the
round-off of the torque sums by 1e4.
"""

import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

COMMON = textwrap.dedent(
    """
    import jax
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np
    from ibmdem_jax.core import grid_sharding as gs

    assert jax.device_count() == 4, jax.devices()
    MESH = gs.grid_mesh()

    def rel(a, b):
        scale = float(jnp.max(jnp.abs(b))) or 1.0
        return float(jnp.max(jnp.abs(a - b))) / scale

    def run_both(step, state, params, n_steps, **kw):
        # one device (plain jit) and 4 devices (slabs); the compiled sharded
        # step and its collectives
        ref = jax.jit(step)
        s1 = state
        for _ in range(n_steps):
            s1 = ref(s1, params)
        placed = gs.shard_tree(state, MESH, **gs.fluid_layout(state), **kw)
        prm = gs.replicate(params, MESH)
        compiled = gs.sharded_step(step, MESH, placed, params, **kw).lower(placed, prm).compile()
        s4 = placed
        for _ in range(n_steps):
            s4 = compiled(s4, prm)
        return s1, s4, gs.collectives(compiled.as_text(), 4)

    def check_slabs(x, grid_shape, axis):
        spec = [None] * x.ndim
        spec[axis] = "x"
        assert x.sharding.spec == jax.sharding.PartitionSpec(*spec), x.sharding.spec
        slab = list(x.shape)
        slab[axis] //= 4
        shards = x.addressable_shards
        assert len(shards) == 4 and {tuple(s.data.shape) for s in shards} == {tuple(slab)}
    """
)

SLAB = textwrap.dedent(
    """
    from ibmdem_jax.core.slab_spectral import slab_solvers
    from ibmdem_jax.fluid import StaggeredGrid
    from ibmdem_jax.fluid.poisson import HelmholtzSolver, PressureSolver, project

    rng = np.random.default_rng(1)
    for bc in ((("periodic",) * 2,) * 3,
               (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "free-slip"))):
        grid = StaggeredGrid((32, 32, 16), (1.0, 1.0, 0.5), bc)
        u = tuple(jnp.asarray(rng.standard_normal(grid.shape)) * grid.boundary_mask(a, jnp.float64)
                  for a in range(3))
        ps0, hs0 = PressureSolver(grid), HelmholtzSolver(grid)
        ps, hs = slab_solvers(PressureSolver(grid), HelmholtzSolver(grid), mesh=MESH, axis=0)

        def both(ps, hs):
            return lambda u: (project(u, grid, ps), hs.solve(u, 0.3))

        ref = jax.jit(both(ps0, hs0))(u)
        placed = gs.shard_tree(u, MESH, grid.shape)
        compiled = jax.jit(both(ps, hs)).lower(placed).compile()
        got = compiled(placed)
        leaves = jax.tree_util.tree_leaves
        errs = [rel(a, b) for a, b in zip(leaves(got), leaves(ref))]
        assert max(errs) < 1e-12, errs
        for x in jax.tree_util.tree_leaves(got):
            check_slabs(x, grid.shape, 0)
        coll = gs.collectives(compiled.as_text(), 4)
        # 1 pressure + 3 Helmholtz solves, two transposes each; nothing gathered
        assert coll["count"].get("all-to-all") == 8 and "all-gather" not in coll["count"], coll
        print("slab", bc[2][0], max(errs), coll["count"])

    # the stencils per slab with one halo exchange: the same numbers, only
    # 2 planes a component moved (collective-permutes), nothing gathered
    from ibmdem_jax.core.halo import halo_map
    from ibmdem_jax.fluid.operators import advection, laplacian

    for name, op, width in (("central", lambda u, g: advection(u, g, "central"), 1),
                            ("van_leer", lambda u, g: advection(u, g, "van_leer"), 2),
                            ("laplacian", laplacian, 1)):
        ref = jax.jit(lambda u: op(u, grid))(u)
        compiled = jax.jit(halo_map(op, grid, MESH, width=width)).lower(placed).compile()
        got = compiled(placed)
        errs = [rel(a, b) for a, b in zip(got, ref)]
        assert max(errs) < 1e-12, (name, errs)
        coll = gs.collectives(compiled.as_text(), 4)
        assert coll["count"] == {"collective-permute": 6}, coll["count"]
        assert coll["total_bytes"] == 6 * width * 32 * 16 * 8, coll
        for x in got:
            check_slabs(x, grid.shape, 0)

    # the placement rules: grid leaves (trailing axes too) cut along the axis;
    # particle leaves split when the devices divide N, else replicated
    PS = jax.sharding.PartitionSpec
    g3 = (32, 32, 16)
    spec = gs.leaf_sharding(jnp.zeros(g3 + (2,)), MESH, g3, axis=1).spec
    assert spec == PS(None, "x", None, None), spec
    assert gs.leaf_sharding(jnp.zeros((8, 3)), MESH, g3, n_particles=8).spec == PS("x")
    assert gs.leaf_sharding(jnp.zeros((6, 3)), MESH, g3, n_particles=6).spec == PS()
    kw = dict(n_particles=8, particles="replicate")
    assert gs.leaf_sharding(jnp.zeros((8, 3)), MESH, g3, **kw).spec == PS()
    assert gs.leaf_sharding(jnp.zeros(()), MESH, g3).spec == PS()

    # bad layouts are refused, naming the field and the allowed values
    import pytest

    grid = StaggeredGrid((30, 32, 16), (1.0,) * 3, (("periodic",) * 2,) * 3)
    with pytest.raises(ValueError, match="grid.shape.0. = 30"):
        gs.tree_shardings(jnp.zeros(grid.shape), MESH, grid.shape)
    with pytest.raises(ValueError, match="particles = 'spread'"):
        gs.tree_shardings(jnp.zeros((32, 32)), MESH, (32, 32), particles="spread")
    from ibmdem_jax.core.slab_spectral import SlabSpectralSolver

    grid = StaggeredGrid((32, 32, 16), (1.0,) * 3, (("periodic",) * 2,) * 3)
    with pytest.raises(ValueError, match="axis = 2"):
        SlabSpectralSolver(grid, None, MESH, axis=2)  # the rfft axis
    """
)

FLUID = textwrap.dedent(
    """
    import functools

    from ibmdem_jax.core.slab_spectral import slab_solvers
    from ibmdem_jax.fluid import FluidParams, StaggeredGrid, navier_stokes

    n = 32
    rng = np.random.default_rng(0)
    # (bc, slab axis, slab solvers): XLA partitions the periodic case and the
    # y-cut wall case itself; the x-cut wall case runs the slab transforms
    # (XLA:CPU's FFT thunk rejects the layout its own partitioning gives the
    # wall-axes-first spectrum there, a RET_CHECK in fft_thunk.cc)
    cases = {
        "periodic": ((("periodic",) * 2,) * 3, 0, False),
        "walls_z": ((("periodic",) * 2, ("periodic",) * 2, ("no-slip", "no-slip")), 0, True),
        "walls_z_slab_y": ((("periodic",) * 2, ("periodic",) * 2, ("no-slip", "free-slip")), 1,
                           False),
    }
    for name, (bc, axis, slab) in cases.items():
        grid = StaggeredGrid((n, n, n), (1e-2,) * 3, bc)
        spectral = functools.partial(slab_solvers, mesh=MESH, axis=axis) if slab else None
        init, step = navier_stokes(grid, 2e-4, diffusion="crank_nicolson", time_scheme="ab2",
                                   body_force=True, spectral=spectral)
        u0 = tuple(0.01 * jnp.asarray(rng.standard_normal(grid.shape))
                   * grid.boundary_mask(a, jnp.float64) for a in range(3))
        prm = FluidParams(jnp.asarray(1000.0), jnp.asarray(1e-3), jnp.asarray([0.1, 0.0, 0.0]))
        s1, s4, coll = run_both(step, init(u0), prm, 4, axis=axis)
        errs = [rel(a, b) for a, b in zip(s4.u + (s4.p,), s1.u + (s1.p,))]
        assert max(errs) < 1e-12, (name, errs)
        assert float(jnp.max(jnp.abs(s1.p))) > 0 and int(s4.step) == 4
        for x in s4.u + (s4.p,) + s4.rate_prev:
            check_slabs(x, grid.shape, axis)
        # distributed, not replicated: halo exchanges of the stencils' shifted
        # reads, and the spectral solve's gathers of the sharded axis
        assert coll["count"].get("collective-permute", 0) > 0, coll["count"]
        assert coll["count"].get("all-gather", 0) + coll["count"].get("all-to-all", 0) > 0
        print(name, max(errs), coll["count"])

    # both hooks (slab transforms + stencils per slab): the same numbers and
    # nothing gathered whole, only halos and spectral transposes
    from ibmdem_jax.core.halo import halo_map

    def halos(op, width):
        return lambda u, g: halo_map(op, g, MESH, width=width)(u)

    grid = StaggeredGrid((n, n, n), (1e-2,) * 3, cases["walls_z"][0])
    init, step = navier_stokes(grid, 2e-4, diffusion="crank_nicolson", time_scheme="ab2",
                               body_force=True, stencils=halos,
                               spectral=functools.partial(slab_solvers, mesh=MESH, axis=0))
    init0, step0 = navier_stokes(grid, 2e-4, diffusion="crank_nicolson", time_scheme="ab2",
                                 body_force=True)
    u0 = tuple(0.01 * jnp.asarray(rng.standard_normal(grid.shape))
               * grid.boundary_mask(a, jnp.float64) for a in range(3))
    prm = FluidParams(jnp.asarray(1000.0), jnp.asarray(1e-3), jnp.asarray([0.1, 0.0, 0.0]))
    s1 = init0(u0)
    for _ in range(4):
        s1 = jax.jit(step0)(s1, prm)
    _, s4, coll = run_both(step, init(u0), prm, 4)
    errs = [rel(a, b) for a, b in zip(s4.u + (s4.p,), s1.u + (s1.p,))]
    assert max(errs) < 1e-12, ("hooks", errs)
    assert "all-gather" not in coll["count"] and coll["count"].get("all-to-all", 0) > 0, coll
    print("hooks", max(errs), coll["count"])
    print("OK")
    """
)

COUPLED = textwrap.dedent(
    """
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scene import (Contact, Domain, Effects, Fluid, Gravity, Numerics,
                                  Particles, Scene, TimeControl, Wall)

    h = 1e-3
    cells = (32, 24, 16)
    L = tuple(c * h for c in cells)
    # four spheres D = 6 h: one 1 h above the bottom wall and falling, a pair
    # overlapping by 0.02 h and approaching (a DEM pair contact), one rising
    pos = np.array([[6, 8, 4.0], [14, 12, 8], [19.98, 12, 8], [26, 16, 10]]) * h
    vel = np.array([[0, 0, -0.02], [0.03, 0, 0], [-0.03, 0, 0], [0.0, 0.02, 0.01]])
    n = len(pos)
    ez = np.array([0.0, 0.0, 1.0])
    fx = {"fluid", "advection", "ibm", "gravity", "wall_contact", "pair_contact",
          "friction", "rotation", "lubrication"}
    scene = Scene(
        name="grains", effects=Effects(frozenset(fx)), time=TimeControl(t_end=3e-4, dt=1e-4),
        domain=Domain(L, cells, (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "no-slip"))),
        fluid=Fluid(rho=1000.0, mu=0.01),
        particles=Particles(position=pos, velocity=vel, omega=np.zeros((n, 3)),
                            radius=np.full(n, 3 * h), density=np.full(n, 2500.0),
                            fixed=(False,) * n),
        walls=(Wall(np.zeros(3), ez), Wall(L[2] * ez, -ez)),
        gravity=Gravity(np.array([0.0, 0.0, -9.81])), contact=Contact(),
        numerics=Numerics(dtype="float64"),
    )
    # 4 spheres: all pairs, no cell list; the slab transforms (the wall axis z
    # with slabs along x: XLA's own partitioning of that FFT fails on CPU)
    import functools

    from ibmdem_jax.core.slab_spectral import slab_solvers

    sim = make_simulation(scene, pairs=False,
                          spectral=functools.partial(slab_solvers, mesh=MESH, axis=0))
    s1, s4, coll = run_both(sim.step, sim.state, sim.params, 3, particles="shard")
    p1, p4 = s1.particles, s4.particles
    errs = {
        "u": max(rel(a, b) for a, b in zip(s4.fluid.u, s1.fluid.u)),
        "p": rel(s4.fluid.p, s1.fluid.p),
        "pos": rel(p4.pos - sim.state.particles.pos, p1.pos - sim.state.particles.pos),
        "vel": rel(p4.vel, p1.vel),
        # omega on the scale U / R (module doc): the torques nearly cancel here
        "omega": float(jnp.max(jnp.abs(p4.omega - p1.omega)))
        * 3 * h / float(jnp.max(jnp.abs(p1.vel))),
        "force": rel(s4.force, s1.force),
    }
    assert max(errs.values()) < 1e-12, errs
    # the pair collided (the DEM pair force reversed its approach) and the
    # spheres turn
    assert float(p1.vel[1, 0]) < 0.0 < float(p1.vel[2, 0]), p1.vel
    assert float(jnp.max(jnp.abs(p1.omega))) > 0.0
    for x in s4.fluid.u + (s4.fluid.p,):
        check_slabs(x, cells, 0)
    for x in (p4.pos, p4.vel, p4.omega, s4.force):
        assert x.sharding.spec == jax.sharding.PartitionSpec("x"), x.sharding.spec
        assert {s.data.shape[0] for s in x.addressable_shards} == {1}
    assert coll["count"].get("collective-permute", 0) > 0, coll["count"]
    assert coll["count"].get("all-reduce", 0) > 0, coll["count"]
    print(errs, coll["count"])
    print("OK")
    """
)


def _run(code: str, n_devices: int = 4, timeout: float = 300):
    env = dict(os.environ, PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu")
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n_devices}"
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout
    )


def test_sharded_fluid_step_matches_one_device():
    """32^3 Navier-Stokes (AB2, Crank-Nicolson, central advection, a body
    force), 4 steps from a random field, on 4 slabs and on one device: fully
    periodic cut along x; no-slip walls on z cut along x; no-slip/free-slip
    walls on z cut along y. Velocity and pressure agree to 1e-12 of their
    scale (module doc), every grid leaf stays in 4 slabs of n/4 planes, and
    the compiled step communicates (halo collective-permutes plus the
    gathers or all-to-alls of the spectral solve).

    The slab spectral solver (``core.slab_spectral``; grid 32 x 32 x 16,
    periodic and walled on z): the projection and the Helmholtz solves equal
    the one-device ``SpectralSolver`` ones to 1e-12 of their scale, stay in
    slabs, and communicate by all-to-all transposes only (two a solve, no
    all-gather). The advection (central, van Leer) and the Laplacian run per
    slab with one halo exchange (``core.halo``) equal the global operators to
    1e-12 (measured: bit for bit) and move exactly 2 x width planes a
    component."""
    proc = _run(COMMON + FLUID + SLAB)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "OK" in proc.stdout


@pytest.mark.slow
def test_sharded_coupled_step_matches_one_device():
    """Four free spheres (D/dx = 6, rho_p/rho = 2.5) in a 32 x 24 x 16 box
    between no-slip walls, with wall and pair contacts, friction and
    lubrication: 3 coupled steps (20 DEM substeps each) on 4 slabs with the
    particles split one a device, and on one device. Fluid velocity and
    pressure, particle displacement, velocity, angular velocity and the
    hydrodynamic force agree to 1e-12 of their scale (omega: of U / R); the compiled step
    exchanges halos and all-reduces (the per-particle force integrals are
    summed over the slabs)."""
    proc = _run(COMMON + COUPLED)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "OK" in proc.stdout


HLO = """
  %cp = f32[1,64,64]{2,1,0} collective-permute(f32[1,64,64]{2,1,0} %a), channel_id=1
  %ag = f64[32,32,32]{2,1,0} all-gather(f64[8,32,32]{2,1,0} %b), dimensions={0}
  %a2a = (c64[8,1,8,17]{3,2,1,0}, c64[8,1,8,17]{3,2,1,0}) all-to-all(%c, %d), dimensions={1}
  %ar = f32[4]{0} all-reduce(f32[4]{0} %e), to_apply=%sum
  %x = f32[4]{0} add(f32[4]{0} %ar, f32[4]{0} %ar)
  %ags = (f32[2,8]{1,0}, f32[8,8]{1,0}) all-gather-start(f32[2,8]{1,0} %y), dimensions={0}
  %agd = f32[8,8]{1,0} all-gather-done((f32[2,8]{1,0}, f32[8,8]{1,0}) %ags)
  %cps = (f32[64]{0}, f32[64]{0}, u32[], u32[]) collective-permute-start(f32[64]{0} %z)
"""


def test_collective_bytes_follow_the_per_device_formulas():
    """The HLO reader on a hand-written module of 4 devices: a halo plane of
    64^2 float32 (16384 B received), a gathered 32^3 float64 grid (3/4 of
    262144 B), a two-block all-to-all of complex64 (3/4 of 2 x 8704 B) and a
    4-float all-reduce (2 x 3/4 of 16 B); the add is not a collective. The
    asynchronous forms (GPU) count by their results: an all-gather-start
    to 8 x 8 float32 (3/4 of 256 B) and a collective-permute-start of 64
    float32 (256 B), their scalar contexts and the done halves left out."""
    from ibmdem_jax.core.grid_sharding import collectives

    c = collectives(HLO, 4)
    assert c["count"] == {
        "collective-permute": 2,
        "all-gather": 2,
        "all-to-all": 1,
        "all-reduce": 1,
    }
    assert c["bytes"]["collective-permute"] == 64 * 64 * 4 + 256
    assert c["bytes"]["all-gather"] == 0.75 * 32**3 * 8 + 0.75 * 256
    assert c["bytes"]["all-to-all"] == 0.75 * 2 * 8 * 8 * 17 * 8
    assert c["bytes"]["all-reduce"] == 1.5 * 16
    assert c["total_bytes"] == sum(c["bytes"].values())

"""Volume-fraction direct forcing and the integrated hydrodynamic force and torque.

Direct forcing (Yuki et al. 2006; Bigot et al. 2013; Izard et al. 2013, sec. 2.1):
at every staggered velocity node ``x`` and for every particle ``p``

    f = beta_p(x) (u_p(x) - u~(x)) / dt,    u_p = V_p + Omega_p x (x - X_p),

applied as ``u* <- u* + dt f`` just before the projection. The paper's choice
is ``beta = alpha`` (``kappa=None`` here). With it, a node of partial alpha
is relaxed towards u_p once per step, so the steady Stokes drag depends on
``nu dt / h^2`` (measured at D/h = 8, L/D = 3: drag ratio -18 % at
nu dt/h^2 = 1, +0.6 % at 0.1, +10 % at 0.02 against Hasimoto): there is no
converged limit as dt -> 0. The default here is the exactly integrated
*penalised* form of the same forcing,

    beta = 1 - exp(-kappa alpha / (1 - alpha)),
    kappa = dt (nu / h^2 + (|V| + R |Omega|) / h) / C0,   C0 = 0.3,

(the speed term weighted by ``a`` = 1, :func:`penalty_kappa`; a sphere at
rest, as in the calibration below, does not feel ``a``),
a relaxation at rate ``kappa/dt * alpha/(1 - alpha)`` (infinite inside,
zero outside, beta -> alpha-like for kappa ~ 1) that is consistent as
dt -> 0 and, being smooth in alpha, keeps the drag smooth in the particle
position. C0 = 0.3 and the indicator half-width 1.25 h were calibrated on
one case (Stokes drag of a periodic array, D/h = 8, L/D = 3: -1.3 %,
variation across the cell 0.25 %); D/h = 12 and 16 and L/D = 4 are
validation (tests/ibm/test_drag_periodic.py). ``u~`` is the
predicted velocity; with ``pressure_predictor`` it is ``u* - dt grad(p^n)/rho``,
i.e. the velocity the projection will produce if the pressure does not
change (as in Uhlmann 2005's use of the old pressure gradient). Without it the
projection removes ``dt grad p`` inside the body and the no-slip error is
O(nu dt / a^2) at steady state; with it the error vanishes at steady state.

The integrals returned are those of eq. (3) without the density factors:

    I_F = int f dV  (N, d) [m^4/s^2],     I_T = int (x - X) x f dV  (N, 3) [m^5/s^2],

(sums over the particle's window of the node volumes, ``volume.node_volumes``).
In 2D a disk stands for a sphere: the integrals are multiplied by the depth
``4R/3`` so that ``int alpha dV`` is the sphere volume (the DEM uses sphere
masses). On an axisymmetric ``(r, z)`` grid each node is the ring
``2 pi r dr dz``; only the axial force is returned (the radial ring forces
cancel) and the torque is zero.

Everything is vmapped over particles on fixed-size ``W^d`` windows, each one
contiguous block of a padded copy of the field (``volume.block_window``,
``pad_field``): read by one gather of whole blocks and added back by one
scatter of whole blocks, folded onto the periodic images; when the windows
hold fewer nodes than the grid (a few particles on a large grid) they are
read and added node by node instead, through flat indices, which makes no
full-grid temporary (``volume.use_blocks``). The windows
(indices, coordinates, volume fractions) depend on the positions only, so a
step that forces several times builds them once (:func:`particle_windows`).
The cost is O(N W^d + n^d), not O(N n^d).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .volume import (
    DEFAULT_WIDTH,
    block_fraction,
    flat_indices,
    gather_blocks,
    node_volumes,
    pad_field,
    scatter_blocks,
    use_blocks,
)


def rigid_velocity(component: int, rel, vel, omega):
    """Component ``component`` of ``V + Omega x r`` on a window.

    ``rel``: per-axis relative coordinates ``(W,)`` (see ``volume.window``);
    ``vel`` (d,) [m/s]; ``omega`` (3,) [rad/s] (2D: only ``omega[2]`` acts).
    Returns an array broadcastable to ``(W,)*d``.
    """
    d = len(rel)

    def axis(a):
        shape = [1] * d
        shape[a] = rel[a].shape[0]
        return rel[a].reshape(shape)

    if d == 2:
        wz = omega[2]
        rot = -wz * axis(1) if component == 0 else wz * axis(0)
        return vel[component] + rot
    b, c = (component + 1) % 3, (component + 2) % 3
    return vel[component] + omega[b] * axis(c) - omega[c] * axis(b)


def _torque_of(component: int, rel, fsum_x):
    """Torque contributions ``r x (e_component f)`` (3,), given window sums.

    ``fsum_x[a]`` = sum over the window of ``rel[a] * f_component``.
    """
    t = [0.0, 0.0, 0.0]
    d = len(rel)
    if d == 2:
        # r x (e_c f) = (r_x f_y - r_y f_x) e_z
        t[2] = fsum_x[0] if component == 1 else -fsum_x[1]
        return jnp.stack([jnp.zeros_like(fsum_x[0])] * 2 + [t[2]])
    b, c = (component + 1) % 3, (component + 2) % 3
    # r x e_a = r_c e_b - r_b e_c for cyclic (a, b, c)
    t[b] = fsum_x[c]
    t[c] = -fsum_x[b]
    t[component] = jnp.zeros_like(fsum_x[0])
    return jnp.stack(t)


class Windows(NamedTuple):
    """The block windows of all particles, one entry per velocity component
    (:func:`particle_windows`; positions fixed over a step, so built once).

    ``start[a]`` (N, d) int32 block starts (``volume.block_window``);
    ``rel[a]`` a tuple of d ``(N, W)`` relative coordinates [m]; ``alpha[a]``
    ``(N, W, ..., W)`` volume fractions (0 on invalid nodes).
    """

    start: tuple
    rel: tuple
    alpha: tuple
    flat: tuple | None = None


def particle_windows(
    grid, pos, radius, W: int, width: float = DEFAULT_WIDTH, blocks: bool | None = None
) -> Windows:
    """:class:`Windows` of the particles at ``pos`` (N, d) [m], ``radius`` (N,) [m].

    ``blocks`` (static; default ``volume.use_blocks``): access the windows as
    whole blocks of a padded field, or node by node through flat indices
    (``flat``: d arrays (N, W, ..., W) int32); the sums are the same."""
    blocks = use_blocks(grid, pos.shape[0], W) if blocks is None else blocks
    start, rel, alpha, flat = [], [], [], []
    for a in range(grid.ndim):
        s, r, al = jax.vmap(lambda c, rr, a=a: block_fraction(grid, a, c, rr, W, width))(
            pos, radius
        )
        start.append(s)
        rel.append(r)
        alpha.append(al)
        if not blocks:
            flat.append(jax.vmap(lambda st: flat_indices(grid, st, W))(s))
    return Windows(tuple(start), tuple(rel), tuple(alpha), None if blocks else tuple(flat))


def _gather(grid, windows: Windows, a: int, field, W: int):
    """``field`` on the windows of component ``a``: (N, W, ..., W)."""
    if windows.flat is None:
        return gather_blocks(pad_field(field, grid, W), windows.start[a], W)
    return field.reshape(-1)[windows.flat[a]]


def _scatter(grid, windows: Windows, a: int, field, values, W: int):
    """``field`` plus ``values`` (N, W, ..., W) added on the windows of ``a``."""
    if windows.flat is None:
        return scatter_blocks(field, grid, windows.start[a], values, W)
    flat = field.reshape(-1).at[windows.flat[a].reshape(-1)].add(values.reshape(-1))
    return flat.reshape(field.shape)


def _per_particle(x, d):
    return x.reshape((-1,) + (1,) * d)


def forcing_weights(grid, windows: Windows, W: int, kappa=None, active=None, limit_overlap=True):
    """Per-component weights ``beta`` (N, W, ..., W) of :func:`direct_forcing`:
    ``alpha`` or the penalised weight (``kappa`` (N,)), times the overlap
    factor ``1 / max(1, sum_p beta_p)`` when ``limit_overlap`` (static)."""
    d = grid.ndim
    out = []
    for a in range(d):
        al = windows.alpha[a]
        beta = al if kappa is None else penalised_weight(al, _per_particle(kappa, d))
        if limit_overlap:
            b_act = beta if active is None else beta * _per_particle(active, d)
            total = _scatter(grid, windows, a, jnp.zeros(grid.shape, beta.dtype), b_act, W)
            cover = _gather(grid, windows, a, total, W)
            beta = beta / jnp.maximum(cover, 1.0)
        out.append(beta)
    return tuple(out)


def apply_forcing(
    grid, windows, beta, u_star, dt, pos, vel, omega, radius, *, W, u_pred=None, active=None
):
    """``(u_new, I_F, I_T)`` of :func:`direct_forcing` from precomputed
    :class:`Windows` and weights (:func:`forcing_weights`)."""
    d = grid.ndim
    axi = grid.axisymmetric
    u_pred = u_star if u_pred is None else u_pred
    act = jnp.ones_like(radius) if active is None else active
    out, i_f, i_t = [], [], 0.0
    for a in range(d):
        rel = windows.rel[a]
        seen = _gather(grid, windows, a, u_pred[a], W)

        def one(rl, v, w, c, r, b, g, a=a):
            up = rigid_velocity(a, rl, v, jnp.zeros_like(w) if axi else w)
            du = b * (up - g)  # = dt f
            dvol = du * node_volumes(grid, rl, c, r)
            fx = []
            for k in range(d):
                shape = [1] * d
                shape[k] = W
                fx.append(jnp.sum(dvol * rl[k].reshape(shape)) / dt)
            return du, jnp.sum(dvol) / dt, _torque_of(a, rl, fx)

        du, fsum, tq = jax.vmap(one)(rel, vel, omega, pos, radius, beta[a], seen)
        out.append(_scatter(grid, windows, a, u_star[a], du * _per_particle(act, d), W))
        # (r, z): the rings' radial forces cancel and there is no torque
        i_f.append(fsum * act * (0.0 if axi and a == 0 else 1.0))
        i_t = i_t + tq * act[:, None] * (0.0 if axi else 1.0)
    return tuple(out), jnp.stack(i_f, axis=-1), i_t


def direct_forcing(
    grid,
    u_star: tuple,
    dt,
    pos,
    vel,
    omega,
    radius,
    *,
    W: int,
    width: float = DEFAULT_WIDTH,
    u_pred: tuple | None = None,
    active=None,
    kappa=None,
    limit_overlap: bool = True,
    windows: Windows | None = None,
):
    """Apply the direct forcing of all particles to ``u_star``.

    Args:
        grid: the staggered grid (static).
        u_star: tuple of ``d`` velocity arrays [m/s] (``grid.shape``).
        dt: time step of the stage [s] (may be traced).
        pos, vel: ``(N, d)`` [m], [m/s]; ``omega`` ``(N, 3)`` [rad/s];
        radius: ``(N,)`` [m].
        W: static window length (``volume.window_size``).
        width: indicator half-width in cells (static).
        u_pred: the velocity compared with ``u_p`` (default ``u_star``), see
            module doc.
        active: optional ``(N,)`` 0/1 weights (0 switches a particle off).
        kappa: ``None`` (the paper's beta = alpha) or ``(N,)`` penalisation
            numbers (module doc, :func:`penalty_kappa`).
        limit_overlap: (static; N > 1 only) where the indicators of several
            particles overlap (grains in contact, their smoothed surfaces
            within ~w of each other), scale each weight by
            ``1 / max(1, sum_p beta_p)`` so the combined relaxation
            ``sum_p beta_p`` of a node never exceeds 1: the node is set to the
            weighted mean of the particles' rigid velocities instead of being
            over-corrected (``sum beta > 2`` amplifies ``u~`` at every step).
            Nodes covered by one particle are unchanged.
        windows: the particles' :class:`Windows` at ``pos`` (default: built
            here); a step that forces several times at the same positions
            builds them once.

    Returns:
        ``(u_new, I_F, I_T)``: the forced velocity, ``int f dV`` (N, d) and
        ``int r x f dV`` (N, 3) (module doc; units m^4/s^2, m^5/s^2).
    """
    win = particle_windows(grid, pos, radius, W, width) if windows is None else windows
    lim = limit_overlap and pos.shape[0] > 1
    beta = forcing_weights(grid, win, W, kappa, active, lim)
    return apply_forcing(
        grid, win, beta, u_star, dt, pos, vel, omega, radius, W=W, u_pred=u_pred, active=active
    )


def penalised_weight(alpha, kappa):
    """``beta = 1 - exp(-kappa alpha/(1 - alpha))`` (1 where alpha = 1), gradient-safe."""
    inside = alpha < 1.0
    ratio = jnp.where(inside, alpha / jnp.where(inside, 1.0 - alpha, 1.0), 0.0)
    return jnp.where(inside, -jnp.expm1(-kappa * ratio), 1.0)


#: Penalisation constant C0 of the default forcing (module doc).
PENALTY_C0 = 0.3


def penalty_kappa(grid, dt, nu, vel, omega, radius, c0: float = PENALTY_C0, advective: float = 1.0):
    """(N,) ``kappa = dt (nu/h^2 + a (|V| + R |Omega|)/h) / C0`` (module doc;
    ``a`` = ``advective``, 1 by default, 0 for a purely viscous rate)."""
    h = min(grid.spacing)
    speed = jnp.sqrt(jnp.sum(vel * vel, -1) + jnp.finfo(vel.dtype).tiny)
    spin = jnp.sqrt(jnp.sum(omega * omega, -1) + jnp.finfo(vel.dtype).tiny) * radius
    return dt * (nu / h**2 + advective * (speed + spin) / h) / c0


def hydro_force(i_f, i_t, rho_f, rho_p):
    """Eq. (3): ``F = -rho rho_p/(rho_p - rho) int f dV``, same for the torque.

    ``i_f`` (N, d), ``i_t`` (N, 3) from :func:`direct_forcing`; densities
    [kg/m^3] (``rho_p`` (N,)). Returns ``(F [N], T [N m])``.
    """
    fac = -rho_f * rho_p / (rho_p - rho_f)
    return fac[:, None] * i_f, fac[:, None] * i_t

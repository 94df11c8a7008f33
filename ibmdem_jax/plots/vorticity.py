"""A vorticity slice around the sphere (Izard, Bonometti & Lacaze 2013, figure 1).

Input: a snapshot (``ibmdem_jax.io.snapshots.Snapshot`` or any object with
its attributes): ``t`` [s], ``step``, ``spacing`` (d,) [m], ``origin`` (d,)
[m] (the grid's lower corner), ``geometry`` and ``fields["velocity"]`` of
shape (*cells, d), cell-centred, in simulation index order (axis 0 = x or r,
last axis = z); optionally ``fields["solid_fraction"]`` (*cells,) and
``particles`` (``position`` (n, d) [m], ``radius`` (n,) [m]). Cell i's
centre is ``origin + (i + 1/2) h``.

Vorticity by second-order central differences (``numpy.gradient``, one-sided
second order at the grid's edges), in the vertical plane through the sphere:

- axisymmetric (r, z): omega_theta = du_r/dz - du_z/dr; drawn mirrored about
  the axis (:func:`mirrored`): the point (-r, z) shows -omega_theta(r, z),
  which is the 3D field's omega_y on the plane y = 0 (u_x(-r) = -u_r(r));
- 3D: the plane y = y_c through the sphere's centre (the nearest cell
  plane), omega_y = du_x/dz - du_z/dx;
- 2D (x, y), y vertical (the last axis): omega = dv/dx - du/dy.

The figure: a diverging colour map symmetric about 0, limited by the largest
|omega| in the fluid (solid fraction < 1/2) of the window, the sphere's
outline, equal aspect, a window of :data:`HALF_WINDOW` diameters on each
side of the sphere's centre (clipped to the domain).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import style

#: Half-width of the drawn window, in sphere diameters.
HALF_WINDOW = 2.0


@dataclasses.dataclass(frozen=True)
class VorticitySlice:
    """Vorticity on a vertical plane of cell centres.

    Attributes: ``x`` (nx,) [m] horizontal coordinates (r for the
    axisymmetric tier), ``z`` (nz,) [m] vertical, ``omega`` (nx, nz) [1/s],
    ``name`` (its definition, for labels), ``solid`` (nx, nz) solid fraction
    or None, ``centre`` (x, z) [m] of the sphere and ``radius`` [m] (None
    without particles), ``t`` [s], ``step``, ``geometry``.
    """

    x: np.ndarray
    z: np.ndarray
    omega: np.ndarray
    name: str
    solid: np.ndarray | None
    centre: tuple | None
    radius: float | None
    t: float
    step: int
    geometry: str


def _centres(snapshot, axis: int, n: int) -> np.ndarray:
    h = float(snapshot.spacing[axis])
    return float(snapshot.origin[axis]) + (np.arange(n) + 0.5) * h


def _grad(f, h, axis):
    return np.gradient(f, float(h), axis=axis, edge_order=2 if f.shape[axis] > 2 else 1)


def vorticity_slice(snapshot, particle: int = 0) -> VorticitySlice:
    """The vorticity slice (module doc) through sphere ``particle`` (the
    domain's centre plane when the snapshot has no particles)."""
    u = np.asarray(snapshot.fields["velocity"], float)
    d = u.shape[-1]
    if u.ndim != d + 1 or d not in (2, 3):
        raise ValueError(
            f"fields['velocity'] has shape {u.shape}; allowed (*cells, d) with d = 2 or 3"
        )
    geometry = str(snapshot.geometry)
    if geometry not in ("cartesian", "axisymmetric"):
        raise ValueError(f"geometry = {geometry!r}; allowed 'cartesian' or 'axisymmetric'")
    if geometry == "axisymmetric" and d != 2:
        raise ValueError(f"geometry 'axisymmetric' needs d = 2 velocity components, got {d}")
    h = [float(s) for s in snapshot.spacing]
    solid = snapshot.fields.get("solid_fraction")
    solid = None if solid is None else np.asarray(solid, float)
    parts = getattr(snapshot, "particles", None) or {}
    pos = np.asarray(parts["position"], float)[particle] if "position" in parts else None
    radius = float(np.asarray(parts["radius"])[particle]) if "radius" in parts else None
    if d == 2:
        ux, uz = u[..., 0], u[..., 1]
        omega = _grad(ux, h[1], 1) - _grad(uz, h[0], 0)
        if geometry == "axisymmetric":
            name = r"$\omega_\theta = \partial u_r/\partial z - \partial u_z/\partial r$"
        else:
            omega = -omega
            name = r"$\omega = \partial v/\partial x - \partial u/\partial y$"
        centre = None if pos is None else (float(pos[0]), float(pos[1]))
    else:
        ny = u.shape[1]
        yc = float(pos[1]) if pos is not None else _centres(snapshot, 1, ny).mean()
        j = int(np.clip(np.round((yc - float(snapshot.origin[1])) / h[1] - 0.5), 0, ny - 1))
        ux, uz = u[:, j, :, 0], u[:, j, :, 2]
        omega = _grad(ux, h[2], 1) - _grad(uz, h[0], 0)
        name = r"$\omega_y = \partial u_x/\partial z - \partial u_z/\partial x$"
        solid = None if solid is None else solid[:, j, :]
        centre = None if pos is None else (float(pos[0]), float(pos[2]))
    return VorticitySlice(
        x=_centres(snapshot, 0, u.shape[0]),
        z=_centres(snapshot, d - 1, u.shape[d - 1]),
        omega=omega,
        name=name,
        solid=solid,
        centre=centre,
        radius=radius,
        t=float(snapshot.t),
        step=int(getattr(snapshot, "step", -1)),
        geometry=geometry,
    )


def mirrored(sl: VorticitySlice) -> VorticitySlice:
    """An axisymmetric slice reflected about the axis (module doc): x spans
    (-r, r), omega at -r is -omega_theta(r); other slices unchanged."""
    if sl.geometry != "axisymmetric":
        return sl
    x = np.concatenate([-sl.x[::-1], sl.x])
    omega = np.concatenate([-sl.omega[::-1], sl.omega])
    solid = None if sl.solid is None else np.concatenate([sl.solid[::-1], sl.solid])
    centre = None if sl.centre is None else (0.0, sl.centre[1])
    return dataclasses.replace(sl, x=x, omega=omega, solid=solid, centre=centre)


def closest_snapshot(snapshots, t: float):
    """The snapshot whose time is closest to ``t`` [s]."""
    snapshots = list(snapshots)
    if not snapshots:
        raise ValueError("snapshots is empty; allowed: at least one snapshot")
    return min(snapshots, key=lambda s: abs(float(s.t) - t))


def _window(sl: VorticitySlice):
    """Index masks of the drawn window along x and z."""
    if sl.centre is None or sl.radius is None:
        return np.ones(sl.x.size, bool), np.ones(sl.z.size, bool)
    half = HALF_WINDOW * 2 * sl.radius
    xc, zc = sl.centre
    return np.abs(sl.x - xc) <= half, np.abs(sl.z - zc) <= half


def vorticity_figure(run, path, time: float | None = None, caption_case: str = ""):
    """Write the slice (module doc) of the snapshot of ``run.snapshots``
    closest to ``time`` [s] (default: the contact instant
    ``run.metrics["t_contact"]``, else the last snapshot) to ``path``."""
    from matplotlib.patches import Circle

    t_contact = style.number(run.metrics.get("t_contact"))
    if time is not None:
        snap, why = closest_snapshot(run.snapshots, time), f"closest to t = {time * 1e3:.3g} ms"
    elif np.isfinite(t_contact):
        snap = closest_snapshot(run.snapshots, t_contact)
        why = f"closest to the contact instant t* (t - t* = {(snap.t - t_contact) * 1e3:+.3g} ms)"
    else:
        snap, why = list(run.snapshots)[-1], "the last snapshot (the run has no contact instant)"
    sl = mirrored(vorticity_slice(snap))
    ix, iz = _window(sl)
    x, z, om = sl.x[ix], sl.z[iz], sl.omega[np.ix_(ix, iz)]
    fluid = np.ones_like(om, bool) if sl.solid is None else sl.solid[np.ix_(ix, iz)] < 0.5
    vmax = float(np.max(np.abs(om[fluid]))) if fluid.any() else float(np.max(np.abs(om)))
    vmax = vmax if vmax > 0 else 1.0
    fig, (ax,) = style.new_figure(1, width=6.0, height=5.6)
    mesh = ax.pcolormesh(
        x * 1e3, z * 1e3, om.T, shading="nearest", cmap="RdBu_r", vmin=-vmax, vmax=vmax
    )
    cb = fig.colorbar(mesh, ax=ax, shrink=0.85)
    cb.set_label(f"vorticity {sl.name} [1/s]")
    if sl.centre is not None and sl.radius is not None:
        outline = Circle(
            (sl.centre[0] * 1e3, sl.centre[1] * 1e3), sl.radius * 1e3, fill=False, ec="k", lw=1.2
        )
        ax.add_patch(outline)
    ax.set_aspect("equal")
    ax.set_xlim(x[0] * 1e3, x[-1] * 1e3)
    ax.set_ylim(z[0] * 1e3, z[-1] * 1e3)
    xname = {"axisymmetric": "r [mm] (r < 0: the mirror image)", "cartesian": "x [mm]"}
    ax.set_xlabel(xname[sl.geometry])
    ax.set_ylabel("z [mm] above the bottom wall")
    slice_name = {"axisymmetric": "(r, z) plane", "cartesian": "vertical plane"}[sl.geometry]
    if sl.centre is not None and np.asarray(snap.fields["velocity"]).ndim == 4:
        slice_name = "plane y = y_c through the sphere's centre"
    style.caption(
        fig,
        f"{caption_case + '; ' if caption_case else ''}vorticity in the {slice_name} at "
        f"t = {sl.t * 1e3:.4g} ms (step {sl.step}), {why}; black circle: the sphere",
        width=80,
    )
    fig.tight_layout()
    return style.save(fig, path)

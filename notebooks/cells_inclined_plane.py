"""Cells of ``inclined_plane.ipynb``: grains flowing down a slope in a viscous fluid."""

CELLS = [
    (
        "md",
        """
# Grains flowing down a slope in a viscous fluid (the paper's section 4)

Izard, Bonometti & Lacaze (2013), section 4: a bed of grains (D = 5 mm +-20 %,
rho_p = 8000 kg/m^3, Coulomb friction 0.25) on a layer of fixed grains, immersed in a
fluid of mu = 1 Pa s, on a 22 degree slope; periodic along and across the slope,
no-slip bed, free-slip top. The along-slope gravity drives the fluid as a body force.
The paper finds that the grains move, that in the bed the fluid moves with them, and
that the grains cut the flow far below that of the grain-free film.

The paper's box (250 grains, 10 D x 3 D x 10 D, D/dx = 10) takes hours on a CPU
(`docs/inclined_plane.md`); this notebook runs a smaller bed at D/dx = 5, the
smallest resolution the coupled scenes accept. Set `IBMDEM_NOTEBOOK_SMALL=1` for a
few milliseconds of flow over a handful of grains (the test suite does).
""",
    ),
    (
        "code",
        """
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import ibmdem_jax as ib

SMALL = os.environ.get("IBMDEM_NOTEBOOK_SMALL") == "1"
if SMALL:  # a few grains, a few ms: the chain runs, the flow has not developed
    SIZE = dict(n_grains=12, length=4.0, width=3.0, height=5.0, t_end=0.01, record_every=5)
else:  # the smaller bed of tests/scenes/test_inclined_plane.py (slow): 0.4 s of flow
    SIZE = dict(n_grains=60, length=6.0, width=3.0, height=6.0, t_end=0.4, record_every=20)
OUT = pathlib.Path("out/inclined_plane")
print(SIZE)
""",
    ),
    (
        "code",
        """
print({s.name: s for s in ib.scenes()}["inclined-plane"])
""",
    ),
    (
        "md",
        """
## The run

The bed is a seeded dry deposition under gravity normal to the bed (`seed`); then the
slope is switched on with the fluid. The series hold one record every `record_every`
steps: plane-averaged profiles over z (`fluid_velocity`, `grain_velocity`,
`solid_fraction`) and scalars (`fluid_flux`, `grain_flux`, `mean_grain_speed`,
`bed_height`, `max_overlap`). The metrics are averages over the last quarter of the run.
""",
    ),
    (
        "code",
        """
r = ib.run("inclined-plane", resolution=5, **SIZE)
print(f"{r.steps} steps of {r.attrs['dt'] * 1e6:.0f} us in {r.wall_s:.1f} s")
for key in ("mean_grain_speed", "grain_flux", "fluid_flux", "grain_free_flux", "bed_height",
            "bed_fluid_velocity", "bed_grain_velocity", "max_overlap_ratio"):
    print(f"{key:>20s} = {r.metrics[key]:.4g}")
print(f"fluid flux / grain-free film's: {r.metrics['fluid_flux'] / r.metrics['grain_free_flux']:.3g}")
""",
    ),
    (
        "md",
        """
## Profiles (the paper's figure 3b)

Averaged over the last quarter of the run: (a) the fluid-phase and grain velocities
along the slope against the height above the bottom wall; (b) the fluid velocity on a
log scale with the grain-free half-Poiseuille film
`u = g sin(theta) (H z - z^2 / 2) / nu`.
""",
    ),
    (
        "code",
        """
import warnings

p, s = r.params, r.series
D = p["diameter"]
h = D / p["resolution"]
uf = np.asarray(s["fluid_velocity"])
n0 = int(len(uf) * (1 - p["average_fraction"]))
z = (np.arange(uf.shape[1]) + 0.5) * h
u_fluid = uf[n0:].mean(0)
with warnings.catch_warnings():  # planes that no mobile grain cuts are NaN
    warnings.simplefilter("ignore", RuntimeWarning)
    u_grain = np.nanmean(np.asarray(s["grain_velocity"])[n0:], 0)
H, nu = p["height"] * D, p["mu"] / p["rho_f"]
u_film = 9.81 * np.sin(np.radians(p["slope"])) * (H * z - z**2 / 2) / nu

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
a.plot(u_fluid, z / D, "b-", label="fluid")
a.plot(u_grain, z / D, "ko", mfc="none", ms=4, label="grains")
a.set_xlabel(r"mean velocity along the slope $u_x$ [m/s]")
a.set_ylabel("height above the bottom wall z / D")
a.set_title(f"(a) {p['slope']:g} deg, mean over t = {s['t'][n0]:.3f}-{s['t'][-1]:.3f} s", fontsize=9)
a.legend(fontsize=8)
b.semilogx(np.abs(u_fluid), z / D, "b-", label="fluid, with grains")
b.semilogx(u_film, z / D, "r--", label="no grains (half-Poiseuille)")
b.set_xlabel(r"$|u_x|$ [m/s] (log scale)")
b.set_title("(b) with and without grains", fontsize=9)
b.legend(fontsize=8)
fig.tight_layout()
plt.show()
""",
    ),
    (
        "md",
        """
## How the flow develops

The fluxes per unit width and the mean grain speed against time. At the default size
the bed creeps, then avalanches; the paper's full box had not reached a steady state
by 1.2 s either (`docs/inclined_plane.md`).
""",
    ),
    (
        "code",
        """
t = np.asarray(s["t"])
fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.5))
a.plot(t, s["fluid_flux"], "b-", label="fluid flux")
a.plot(t, s["grain_flux"], "k-", label="grain flux")
a.set_xlabel("t [s]")
a.set_ylabel(r"flux per unit width [m$^2$/s]")
a.legend(fontsize=8)
b.plot(t, s["mean_grain_speed"], "k-")
b.set_xlabel("t [s]")
b.set_ylabel("mean grain speed [m/s]")
fig.tight_layout()
plt.show()
""",
    ),
    (
        "md",
        """
## The scene's figures and the run file

`r.plot` draws the scene's profile figure; `r.save` writes the run (with the final
fields, and an XDMF sidecar that ParaView opens).
""",
    ),
    (
        "code",
        """
from IPython.display import Image, display

for path in r.plot(OUT):
    print(path.name)
    display(Image(filename=str(path), width=640))
print(r.save(OUT / "inclined_plane.h5"))
""",
    ),
]

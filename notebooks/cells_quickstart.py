"""Cells of ``quickstart.ipynb``: drop a sphere, look at it, read the restitution."""

CELLS = [
    (
        "md",
        """
# Quick start: a sphere rebounding on a wall in a viscous liquid

A 6 mm steel sphere falls at 0.52 m/s onto the bottom of a cylinder of silicone oil
(mu = 0.1 Pa s), the St = 27 case of Gondret, Lance & Petit (2002). The run resolves
the flow around the sphere on the axisymmetric (r, z) tier of the IBM/DEM method of
Izard, Bonometti & Lacaze (2013), with the contact and lubrication of the DEM.

This notebook runs one scene, plots the trajectory against the measured one, reads
the restitution the way the experiments read it, and saves and reloads the run.
Set `IBMDEM_NOTEBOOK_SMALL=1` for a quick, coarse run (the test suite does).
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
RES = 6 if SMALL else 12  # cells per sphere diameter D/dx
OUT = pathlib.Path("out/quickstart")
print(f"D/dx = {RES}")
""",
    ),
    (
        "md",
        """
## The scenes and their parameters

`ib.scenes()` lists every scene with its parameters (defaults, SI units, allowed
ranges). Any parameter can be set as a keyword of `ib.run`; a bad name or value
raises a `ValueError` that names it and the allowed range.
""",
    ),
    (
        "code",
        """
catalogue = {s.name: s for s in ib.scenes()}
print(sorted(catalogue))
print(catalogue["rebound"])
""",
    ),
    (
        "code",
        """
try:
    ib.run("rebound", resolution=2)
except ValueError as err:
    print("ValueError:", err)
""",
    ),
    (
        "md",
        """
## Drop the sphere

`geometry="axisymmetric"` runs the normal impact on the (r, z) grid: seconds on a
laptop CPU instead of minutes in 3D (the two agree to 0.1-1.6 % at D/dx = 16,
`docs/validation.md`). `snapshot_every=20` also stores the fields (cell-centred
velocity, pressure, solid fraction) and the particle every 20 steps, in `r.snapshots`;
`t_end=0.09` s follows the sphere back down to the wall.
""",
    ),
    (
        "code",
        """
r = ib.run("rebound", geometry="axisymmetric", resolution=RES, t_end=0.09, snapshot_every=20)
print(f"{r.steps} steps in {r.wall_s:.1f} s (compilation included); effects: {', '.join(r.effects)}")
print(f"{len(r.snapshots)} snapshots; fields {sorted(r.snapshots[-1].fields)}, "
      f"velocity {r.snapshots[-1].fields['velocity'].shape} (r, z, component)")
for key in ("stokes_dry", "impact_velocity", "rebound_velocity", "restitution",
            "contact_restitution", "apex_gap"):
    print(f"{key:>20s} = {r.metrics[key]:.4g}")
""",
    ),
    (
        "md",
        """
## The trajectory against the measurement

`r.series` holds the time series, one record per fluid step: `t` [s], `gap` [m]
(sphere surface to wall), `velocity` [m/s], ... The measured St = 27 record starts
just after the contact; the simulated one is shifted to its contact instant
`t_contact`, read off the trajectory.
""",
    ),
    (
        "code",
        """
from ibmdem_jax.data import load_gondret

D = r.params["diameter"]
t, gap = r.series["t"], r.series["gap"]
t_meas, gap_meas = load_gondret(27)
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot((t - r.metrics["t_contact"]) * 1e3, gap / D, "r-", label=f"ibmdem_jax, D/dx = {RES}")
ax.plot(t_meas * 1e3, gap_meas / D, "ko", mfc="none", ms=4, label="Gondret et al. 2002")
ax.set_xlim(-20, 50)
ax.set_ylim(-0.05, 1.0)
ax.set_xlabel("t - t_contact [ms]")
ax.set_ylabel("gap / D")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
""",
    ),
    (
        "md",
        """
## The restitution, read as the experiments read it

Gondret et al. fitted parabolas to the free flight just before and just after the
contact and took the ratio of their slopes at the contact instant:
`restitution = rebound_velocity / impact_velocity` (`ibmdem_jax.observables`).
`contact_restitution` is the same ratio at the contact scale, from the DEM substeps;
the gap between the two is the speed the sphere loses in its own wake right after
it leaves the wall.
""",
    ),
    (
        "code",
        """
from ibmdem_jax.data import E_DRY, measured_rebound

meas = measured_rebound(27)
print(f"simulated: e = {r.metrics['restitution']:.3f}   (e/e_dry = {r.metrics['restitution'] / E_DRY:.3f})")
print(f"measured:  e = {meas['restitution']:.3f}   (e/e_dry = {meas['restitution'] / E_DRY:.3f})")
print(f"first apex: {r.metrics['apex_gap'] * 1e3:.2f} mm simulated, {meas['apex_gap'] * 1e3:.2f} mm measured")
""",
    ),
    (
        "md",
        """
## The scene's own figures, and the run file

`r.plot(dir)` draws the figures that suit the scene (here the trajectory against
Gondret's and a vorticity slice from the snapshots) and returns their paths;
`r.save(path)` writes an HDF5 run file (parameters, metrics, series, fields,
snapshots) with an XDMF sidecar that ParaView opens (`docs/output.md`). `ib.load`
reads it back, as data only, and `ibmdem plot FILE.h5` draws the same figures.
""",
    ),
    (
        "code",
        """
from IPython.display import Image, display

for path in r.plot(OUT):
    print(path.name)
    display(Image(filename=str(path), width=560))
""",
    ),
    (
        "code",
        """
path = r.save(OUT / "rebound.h5")
back = ib.load(path)
print(path, back.scene, back.steps, "steps;", len(back.snapshots), "snapshots")
print(sorted(p.name for p in OUT.iterdir()))
assert back.metrics["restitution"] == r.metrics["restitution"]
assert np.array_equal(back.series["gap"], r.series["gap"])
""",
    ),
]

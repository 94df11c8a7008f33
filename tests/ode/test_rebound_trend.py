"""Restitution versus Stokes number: the experimental trend (Joseph et al. 2001,
Gondret et al. 2002; fit e/e_dry = exp(-35/St), Legendre et al. 2006).

Steel spheres (D = 6 mm) released 0.5 D above the wall at 0.5 m/s, the paper's
contact parameters (e_max 0.97, t_c 1e-4 s, eta/R 4e-4, cut-off R/2),
viscosity set by St = rho_p u D / (9 mu). Measured (St 5..1000, 20 members):

- no rebound up to St = 8.7, rebound from St = 11.5 (experiments: ~10);
- e/e_max by the resolved scene's reading (largest upward speed, i.e. at
  lift-off; the same for lub_separation 0 and 1) rises monotonically but
  lies above the fit: +0.36 at St 27, +0.19 at St 107, +0.16 at 142, +0.13
  at 188, +0.03 at 1000, i.e. it misses the 0.15 band below St ~ 150: the
  model dissipates on the approach only (Brenner's factor and the film),
  the contact itself restitutes e_clip;
- read as the experiments read it, after the film (the speed where the gap
  passes the cut-off on the way up; the measured e of Gondret et al. comes
  from the trajectory over the first ms after contact), e/e_max is within
  0.063 (lub_separation 0) and 0.056 (lub_separation 1) of the fit over
  St 100..1000, and it is asserted within 0.15 there.
"""

import numpy as np
import pytest

from ibmdem_jax.data import legendre_trend
from ibmdem_jax.dem.contact import clipped_law
from ibmdem_jax.ode import OdeParams, restitution_curve

ST = np.array([5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0])


@pytest.fixture(scope="module", params=[0.0, 1.0], ids=["cavitating", "symmetric"])
def curve(request):
    return restitution_curve(ST, base=OdeParams(lub_separation=request.param))


def test_no_rebound_at_low_stokes_and_rebound_above(curve):
    reb = np.asarray(curve.rebounded)
    assert not reb[0] and float(curve.restitution[0]) == 0.0  # St = 5
    assert reb[ST >= 20].all()


def test_restitution_rises_with_stokes_towards_the_dry_value(curve):
    e = np.asarray(curve.restitution)[ST >= 20]
    assert np.all(np.diff(e) > 0)
    e_clip = float(clipped_law(0.97, 1e-4)[0])
    # the fluid only removes energy; its losses scale as 1/St (measured 0.4 % at St 1000)
    assert e[-1] < e_clip and e[-1] > 0.99 * e_clip
    film = np.asarray(curve.restitution_film)[ST >= 20]
    assert np.all(np.diff(film) > 0) and np.all(film <= e)


def test_after_film_restitution_follows_the_experimental_fit(curve):
    sel = (ST >= 100) & (ST <= 1000)
    e = np.asarray(curve.restitution_film)[sel] / 0.97
    assert np.all(np.abs(e - legendre_trend(ST[sel])) < 0.15)

"""Run files v2 and their XDMF sidecar: round trip, layout, ParaView's axis order."""

import xml.etree.ElementTree as ET

import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.io.hdf5 import read_run, write_run
from ibmdem_jax.io.snapshots import Snapshot, cell_centred, read_snapshots
from ibmdem_jax.io.xdmf import sidecar_path
from ibmdem_jax.scenes.registry import RunResult


def _snap(step, cells, rng, geometry="cartesian"):
    d = len(cells)
    return Snapshot(
        step=step,
        t=1e-3 * step,
        spacing=tuple(1e-3 * (a + 1) for a in range(d)),
        origin=(0.0,) * d,
        geometry=geometry,
        fields={
            "velocity": rng.normal(size=cells + (d,)),
            "pressure": rng.normal(size=cells),
            "solid_fraction": rng.uniform(size=cells),
        },
        particles={
            "position": rng.uniform(size=(3, d)),
            "velocity": rng.normal(size=(3, d)),
            "radius": np.full(3, 1e-3),
        },
        phase="free",
    )


def _write(path, cells, geometry="cartesian"):
    rng = np.random.default_rng(0)
    snaps = [_snap(s, cells, rng, geometry) for s in (0, 10, 20)]
    result = RunResult(
        metrics={"restitution": 0.5, "reached_wall": True, "apex_gap": None},
        steps=20,
        series={"t": np.linspace(0, 0.02, 20), "position": rng.normal(size=(20, len(cells)))},
        fields={"u0": rng.normal(size=cells)},
        attrs={"spacing": snaps[0].spacing, "offset_u0": (1.0,) + (0.5,) * (len(cells) - 1)},
    )
    params = {"diameter": 6e-3, "box": (0.024, 0.024, 0.042), "geometry": geometry, "n": 6}
    state = {".fluid.p": rng.normal(size=cells), ".fluid.step": np.int32(20)}
    write_run(
        path, "rebound", params, result, {"jax": "x"},
        effects=("fluid", "ibm"), snapshots=snaps, state=state, events=[("free", 7, "overflow")],
    )  # fmt: skip
    return params, result, snaps, state


@pytest.mark.parametrize("cells", [(5, 4, 3), (6, 9)])
def test_write_read_round_trip(tmp_path, cells):
    path = tmp_path / "x.h5"
    params, result, snaps, state = _write(path, cells)
    r = read_run(path)
    assert r["format_version"] == 2 and r["kind"] == "run" and r["complete"]
    assert r["scene"] == "rebound" and r["steps"] == 20
    assert r["params"] == params  # typed: the tuple comes back a tuple, the int an int
    assert r["metrics"] == result.metrics and r["effects"] == ("fluid", "ibm")
    assert r["versions"] == {"jax": "x"} and r["events"] == [("free", 7, "overflow")]
    for k, v in result.series.items():
        assert np.array_equal(r["series"][k], v)
    assert np.array_equal(r["fields"]["u0"], result.fields["u0"])
    assert r["state"].keys() == state.keys()
    assert all(np.array_equal(r["state"][k], v) for k, v in state.items())
    assert len(r["snapshots"]) == 3
    for a, b in zip(snaps, r["snapshots"]):
        assert (a.step, a.t, a.spacing, a.origin, a.geometry, a.phase) == (
            b.step, b.t, b.spacing, b.origin, b.geometry, b.phase
        )  # fmt: skip
        for k in a.fields:
            assert b.fields[k].shape == a.fields[k].shape
            assert np.array_equal(b.fields[k], a.fields[k]), k
        for k in a.particles:
            assert np.array_equal(b.particles[k], a.particles[k]), k
    with h5py.File(path) as f:  # chunked, compressed, stored z..x for XDMF
        ds = f["snapshots/000001/fields/pressure"]
        assert ds.compression == "gzip" and ds.chunks is not None
        assert ds.shape == cells[::-1]
        assert np.array_equal(ds[()], snaps[1].fields["pressure"].T)


@pytest.mark.parametrize("cells", [(5, 4, 3), (6, 9)])
def test_xdmf_is_valid_and_points_at_existing_datasets(tmp_path, cells):
    path = tmp_path / "x.h5"
    _write(path, cells)
    root = ET.parse(sidecar_path(path)).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    series = root.find("Domain/Grid")
    assert series.get("CollectionType") == "Temporal"
    steps = series.findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in steps] == [0.0, 0.01, 0.02]
    n_items = 0
    with h5py.File(path) as f:
        for g in steps:
            fluid = g.find("Grid[@Name='fluid']")
            topo = fluid.find("Topology")
            assert topo.get("TopologyType") == f"{len(cells)}DCoRectMesh"
            nodes = tuple(int(x) for x in topo.get("Dimensions").split())
            assert nodes == tuple(n + 1 for n in cells[::-1])  # corners, z..x
            dx = fluid.findall("Geometry/DataItem")[1].text.split()
            assert [float(x) for x in dx] == [1e-3 * (a + 1) for a in range(len(cells))][::-1]
            for attr in fluid.findall("Attribute"):
                assert attr.get("Center") == "Cell"
            assert g.find("Grid[@Name='particles']/Topology").get("TopologyType") == "Polyvertex"
            for item in g.iter("DataItem"):
                if item.get("Format") != "HDF":
                    continue
                fname, h5path = item.text.split(":")
                assert fname == "x.h5"
                dims = tuple(int(x) for x in item.get("Dimensions").split())
                assert h5path in f and f[h5path].shape == dims, h5path
                n_items += 1
    assert n_items == 3 * 6  # 3 fields + position, velocity, radius per snapshot


def test_cell_centred_velocity_averages_the_faces():
    """u_a = x_a on the faces (offset 1 on axis a) -> exactly x_a at the centres;
    the lower face of cell 0 is the wall (0) or the periodic image."""
    grid = StaggeredGrid((4, 3), (4.0, 3.0), (("no-slip",) * 2, ("periodic",) * 2))
    u = tuple(jnp.asarray(m) for m in (grid.mesh(0, jnp.float64)[0], grid.mesh(1)[1]))
    c = np.asarray(cell_centred(u, grid))
    xc = np.asarray(grid.mesh(None, jnp.float64)[0])
    assert np.allclose(c[..., 0], xc)  # wall axis: (0 + 1) / 2 = 0.5 at cell 0, exact
    wrap = 0.5 * (np.asarray(u[1]) + np.roll(np.asarray(u[1]), 1, axis=1))
    assert np.allclose(c[..., 1], wrap)


def test_read_snapshots_of_a_file_without_any(tmp_path):
    path = tmp_path / "y.h5"
    write_run(path, "taylor-green", {"n": 8}, RunResult(metrics={"a": 1.0}, steps=1))
    assert read_snapshots(path) == [] and not sidecar_path(path).exists()
    with pytest.raises(ValueError, match="not a readable HDF5 run file"):
        read_run(tmp_path / "missing.h5")

"""XDMF 3 sidecar (``x.xmf`` next to ``x.h5``) so that ParaView opens the snapshots.

One temporal collection; per snapshot a spatial collection (with its
``Time``) of two grids:

- ``fluid``: a ``2DCoRectMesh``/``3DCoRectMesh`` whose *nodes* are the cell
  corners (``cells + 1`` per axis, origin the grid's lower corner, spacing the
  cell size), with ``velocity`` (Vector), ``pressure`` and ``solid_fraction``
  (Scalar) as ``Center="Cell"`` attributes. The data are cell-centred, so cell
  attributes on the corner mesh put each value in the cell it belongs to and
  the mesh covers the domain exactly, walls included (node-centred values on
  the cell centres would shrink the box by half a cell on every side);
- ``particles``: a ``Polyvertex`` grid at the particle centres with ``radius``
  (Scalar) and ``velocity`` (Vector) node attributes (a Glyph filter scaled by
  ``radius`` draws the spheres).

XDMF lists dimensions slowest axis first (z y x); the datasets it points at are
stored in that order with vectors padded to 3 components (:mod:`.snapshots`),
so ParaView's X is our x (r on an axisymmetric grid) and its Y our y (z in 2D).
HDF paths are relative to the sidecar's folder (``x.h5:/snapshots/...``), so
the two files move together.
"""

from __future__ import annotations

import os
import pathlib
import xml.etree.ElementTree as ET

import h5py
import numpy as np

_TYPES = {"f": "Float", "i": "Int", "u": "UInt", "b": "UChar"}


def sidecar_path(h5_path) -> pathlib.Path:
    return pathlib.Path(h5_path).with_suffix(".xmf")


def _item(parent, ds: h5py.Dataset, h5_name: str):
    dt = ds.dtype
    el = ET.SubElement(
        parent,
        "DataItem",
        Format="HDF",
        Dimensions=" ".join(str(n) for n in ds.shape),
        NumberType=_TYPES.get(dt.kind, "Float"),
        Precision=str(dt.itemsize),
    )
    el.text = f"{h5_name}:{ds.name}"
    return el


def _xml_item(parent, values):
    el = ET.SubElement(
        parent,
        "DataItem",
        Format="XML",
        Dimensions=str(len(values)),
        NumberType="Float",
        Precision="8",
    )
    el.text = " ".join(repr(float(v)) for v in values)


def _fluid_grid(parent, g: h5py.Group, h5_name: str):
    d = int(g.attrs["ndim"])
    cells = g["fields"]["pressure"].shape  # stored z y x
    grid = ET.SubElement(parent, "Grid", Name="fluid", GridType="Uniform")
    ET.SubElement(
        grid,
        "Topology",
        TopologyType=f"{d}DCoRectMesh",
        Dimensions=" ".join(str(n + 1) for n in cells),
    )
    geo = ET.SubElement(grid, "Geometry", GeometryType="ORIGIN_DXDYDZ" if d == 3 else "ORIGIN_DXDY")
    _xml_item(geo, np.asarray(g.attrs["origin"], float)[::-1])
    _xml_item(geo, np.asarray(g.attrs["spacing"], float)[::-1])
    for name in g["fields"]:
        ds = g["fields"][name]
        kind = "Vector" if ds.ndim == d + 1 else "Scalar"
        el = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Cell")
        _item(el, ds, h5_name)


def _particle_grid(parent, g: h5py.Group, h5_name: str):
    pos = g["particles"]["position"]
    grid = ET.SubElement(parent, "Grid", Name="particles", GridType="Uniform")
    ET.SubElement(
        grid,
        "Topology",
        TopologyType="Polyvertex",
        NumberOfElements=str(pos.shape[0]),
        NodesPerElement="1",
    )
    geo = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
    _item(geo, pos, h5_name)
    for name in g["particles"]:
        if name == "position":
            continue
        ds = g["particles"][name]
        kind = "Vector" if ds.ndim == 2 else "Scalar"
        el = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node")
        _item(el, ds, h5_name)


def xdmf_tree(h5_path) -> ET.ElementTree:
    """The XDMF document for the snapshots of the run file ``h5_path``."""
    h5_path = pathlib.Path(h5_path)
    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(
        domain, "Grid", Name="snapshots", GridType="Collection", CollectionType="Temporal"
    )
    with h5py.File(h5_path, "r") as f:
        snaps = f.get("snapshots")
        for name in sorted(snaps) if snaps is not None else ():
            g = snaps[name]
            step = ET.SubElement(
                series,
                "Grid",
                Name=f"step_{int(g.attrs['step']):06d}",
                GridType="Collection",
                CollectionType="Spatial",
            )
            ET.SubElement(step, "Time", Value=repr(float(g.attrs["t"])))
            _fluid_grid(step, g, h5_path.name)
            if "position" in g["particles"] and g["particles"]["position"].shape[0] > 0:
                _particle_grid(step, g, h5_path.name)
    ET.indent(root)
    return ET.ElementTree(root)


def write_xdmf(h5_path, xmf_path=None) -> pathlib.Path:
    """Write the sidecar of ``h5_path`` (default ``x.xmf`` beside ``x.h5``),
    atomically (a temporary file in the same folder, then ``os.replace``)."""
    xmf = sidecar_path(h5_path) if xmf_path is None else pathlib.Path(xmf_path)
    tmp = xmf.with_name(xmf.name + ".tmp")
    tree = xdmf_tree(h5_path)
    with open(tmp, "wb") as fh:
        fh.write(b'<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n')
        tree.write(fh, encoding="utf-8", xml_declaration=False)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, xmf)
    return xmf

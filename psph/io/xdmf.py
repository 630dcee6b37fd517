"""XDMF 3 index of a snapshots.h5 file so ParaView/VisIt open it as a time series of points.

Each complete ``Step#K`` becomes one Uniform grid of a Temporal collection: Polyvertex
topology (one vertex per particle, implicit connectivity), ``X_Y`` geometry built from the
separate ``x`` and ``y`` datasets (z = 0), and every other dataset as a node-centred scalar
attribute.  The XML holds no data, only HDF references ``snapshots.h5:/Step#K/field``
relative to the XDMF file, so the pair can be moved together.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np

from psph.io.snapshots import open_for_reading, steps_in, step_name

_NUMBER_TYPES = {"f": "Float", "i": "Int", "u": "UInt"}


def _data_item(h5name: str, group: str, field: str, dset) -> ET.Element:
    dtype = np.dtype(dset.dtype)
    number_type = _NUMBER_TYPES.get(dtype.kind)
    if number_type is None:
        raise ValueError(f"{h5name}:/{group}/{field}: dtype {dtype} has no XDMF number type")
    if dtype.itemsize == 1:
        number_type = "Char" if dtype.kind == "i" else "UChar"
    item = ET.Element(
        "DataItem",
        Dimensions=" ".join(str(n) for n in dset.shape),
        NumberType=number_type,
        Precision=str(dtype.itemsize),
        Format="HDF",
    )
    item.text = f"{h5name}:/{group}/{field}"
    return item


def write_xdmf(h5path, xdmf_path) -> str:
    """Write ``xdmf_path`` describing the complete steps of ``h5path``; returns xdmf_path.

    Written to a temporary file and renamed, so a viewer never sees a half-written index.
    """
    h5path = os.fspath(h5path)
    xdmf_path = os.fspath(xdmf_path)
    h5name = os.path.relpath(os.path.abspath(h5path), os.path.dirname(os.path.abspath(xdmf_path)))
    h5name = h5name.replace(os.sep, "/")

    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(
        domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal"
    )
    with open_for_reading(h5path) as f:
        for index, time, _step, complete in steps_in(f):
            if not complete:
                continue
            group_name = step_name(index)
            group = f[group_name]
            n_particles = group["x"].shape[0]
            grid = ET.SubElement(series, "Grid", Name=group_name, GridType="Uniform")
            ET.SubElement(grid, "Time", Value=repr(float(time)))
            ET.SubElement(
                grid,
                "Topology",
                TopologyType="Polyvertex",
                NumberOfElements=str(n_particles),
                NodesPerElement="1",
            )
            geometry = ET.SubElement(grid, "Geometry", GeometryType="X_Y")
            for axis in ("x", "y"):
                geometry.append(_data_item(h5name, group_name, axis, group[axis]))
            for field in sorted(group):
                if field in ("x", "y"):
                    continue
                attribute = ET.SubElement(
                    grid, "Attribute", Name=field, AttributeType="Scalar", Center="Node"
                )
                attribute.append(_data_item(h5name, group_name, field, group[field]))

    ET.indent(root, space="  ")
    text = '<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    temporary = xdmf_path + ".tmp"
    with open(temporary, "w", encoding="utf-8") as out:
        out.write(text)
    os.replace(temporary, xdmf_path)
    return xdmf_path

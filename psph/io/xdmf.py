"""XDMF 3 index of a snapshots.h5 file so ParaView/VisIt open it as a time series of points.

Each complete ``Step#K`` becomes one Uniform grid of a Temporal collection: Polyvertex
topology (one vertex per particle, implicit connectivity), ``XY`` geometry (z = 0), and every
other dataset as a node-centred scalar attribute.  The XML holds no data, only HDF references
``snapshots.h5:/Step#K/field`` relative to the XDMF file.

The geometry is one N x 2 array, the only 2-D form every ParaView reader accepts: the XDMF 3
readers (``Xdmf3ReaderS``/``T``) crash on ``X_Y`` geometry and ignore ``JOIN`` functions. The
H5Part file keeps separate ``x`` and ``y``, so a small side file ``snapshots.xdmf.h5`` holds one
HDF5 *virtual* dataset per step, ``/Step#K/xy``, whose columns map onto ``snapshots.h5``'s
``x`` and ``y`` (no data copied; the source path is relative, so the three files move together).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import h5py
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


def points_path(xdmf_path) -> str:
    """The side file of virtual ``xy`` datasets next to an XDMF index."""
    return os.fspath(xdmf_path) + ".h5"


def _relative(path, start_file) -> str:
    """``path`` relative to the directory of ``start_file``, with forward slashes."""
    rel = os.path.relpath(os.path.abspath(path), os.path.dirname(os.path.abspath(start_file)))
    return rel.replace(os.sep, "/")


def _axes(group) -> tuple:
    """The coordinate datasets of a step: x, y (and z in a 3D run)."""
    return ("x", "y", "z") if "z" in group else ("x", "y")


def _write_points(h5file, steps, h5path, points_file):
    """One virtual dataset ``/Step#K/xy`` (N x 2; ``xyz``, N x 3, in 3D) per step, columns from
    ``h5path``'s x, y (and z)."""
    temporary = points_file + ".tmp"
    with h5py.File(temporary, "w") as out:
        for group_name in steps:
            axes = _axes(h5file[group_name])
            x = h5file[group_name]["x"]
            # a virtual source cannot pass through an external link: name the step's own file
            link = h5file.get(group_name, getlink=True)
            if isinstance(link, h5py.ExternalLink):
                target = os.path.join(os.path.dirname(os.path.abspath(h5path)), link.filename)
                source, group_path = _relative(target, points_file), link.path.rstrip("/")
            else:
                source, group_path = _relative(h5path, points_file), f"/{group_name}"
            layout = h5py.VirtualLayout(shape=(x.shape[0], len(axes)), dtype=x.dtype)
            for k, axis in enumerate(axes):
                layout[:, k] = h5py.VirtualSource(source, f"{group_path}/{axis}", shape=x.shape, dtype=x.dtype)
            out.create_virtual_dataset(f"{group_name}/{''.join(axes)}", layout)
    os.replace(temporary, points_file)


def write_xdmf(h5path, xdmf_path) -> str:
    """Write ``xdmf_path`` (and its side file of positions) describing the complete steps of
    ``h5path``; returns xdmf_path.

    Both are written to temporary files and renamed, so a viewer never sees a half-written index.
    """
    h5path = os.fspath(h5path)
    xdmf_path = os.fspath(xdmf_path)
    h5name = _relative(h5path, xdmf_path)
    points_file = points_path(xdmf_path)
    points_name = _relative(points_file, xdmf_path)

    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal")
    written = []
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
            axes = "".join(_axes(group))
            geometry = ET.SubElement(grid, "Geometry", GeometryType=axes.upper())
            xy = _data_item(h5name, group_name, "x", group["x"])
            xy.set("Dimensions", f"{n_particles} {len(axes)}")
            xy.text = f"{points_name}:/{group_name}/{axes}"
            geometry.append(xy)
            written.append(group_name)
            for field in sorted(group):
                if field in axes:
                    continue
                attribute = ET.SubElement(grid, "Attribute", Name=field, AttributeType="Scalar", Center="Node")
                attribute.append(_data_item(h5name, group_name, field, group[field]))
        _write_points(f, written, h5path, points_file)

    ET.indent(root, space="  ")
    text = '<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    temporary = xdmf_path + ".tmp"
    with open(temporary, "w", encoding="utf-8") as out:
        out.write(text)
    os.replace(temporary, xdmf_path)
    return xdmf_path

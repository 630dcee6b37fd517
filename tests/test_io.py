"""Serial tests of psph.io: snapshots, XDMF index, diagnostics CSV, plots."""

import os
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from psph.errors import InputError
from psph.io import (
    DiagnosticsCSV,
    SnapshotWriter,
    list_steps,
    plot_grid,
    plot_snapshot,
    read_diagnostics,
    read_snapshot,
    write_xdmf,
)
from psph.io.snapshots import write_id_runs

SCENE = 'name = "io-test"\n[particles]\ndx = 0.05\n'


class OneRankComm:
    """The psph.parallel comm interface for one process: every collective is the identity."""

    rank, size, mpi = 0, 1, None

    def exscan_int(self, n):
        return 0

    def sum_int(self, n):
        return int(n)

    def gather_arrays(self, arrays):
        return dict(arrays)

    def bcast(self, obj):
        return obj

    def barrier(self):
        pass


def box_particles(dx=0.05, size=(1.0, 0.5), layers=2, seed=0, time=0.0):
    """Fluid lattice in [0,Lx]x[0,Ly], a wall frame outside it and a circular body, with
    shuffled storage order, so sorting by id is actually exercised."""
    lx, ly = size
    xs = np.arange(-layers + 0.5, lx / dx + layers) * dx
    ys = np.arange(-layers + 0.5, ly / dx + layers) * dx
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    inside = (x > 0) & (x < lx) & (y > 0) & (y < ly)
    kind = np.where(inside, 0, 1).astype(np.int32)
    kind[np.hypot(x - 0.7, y - 0.25) < 0.1] = 2
    n = len(x)
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    T = 20.0 + 60.0 * y / ly + 5.0 * np.sin(6 * x + time)
    fields = {
        "id": np.arange(n, dtype=np.int64),
        "kind": kind,
        "x": x,
        "y": y,
        "vx": 0.01 * np.sin(3 * y),
        "vy": 0.01 * np.cos(3 * x),
        "rho": np.full(n, 1000.0),
        "p": 10.0 * y,
        "T": T,
        "U": 4181.0 * T,
        "m": np.full(n, 1000.0 * dx * dx),
    }
    return {k: v[order] for k, v in fields.items()}


def box_particles_3d(dx=0.05, size=(0.6, 0.4, 0.3), seed=0):
    """A 3D lattice with a wall shell and a spherical body: box_particles' (x, y) fields on every plane
    of z, with z and vz added, shuffled."""
    planes = [box_particles(dx, size[:2], layers=2, seed=seed) for _ in range(int(round(size[2] / dx)) + 4)]
    fields = {k: np.concatenate([p[k] for p in planes]) for k in planes[0]}
    n_plane = len(planes[0]["id"])
    fields["z"] = np.repeat((np.arange(len(planes)) - 1.5) * dx, n_plane)
    fields["vz"] = 0.01 * np.cos(3 * fields["x"])
    fields["id"] = fields["id"] + np.repeat(np.arange(len(planes)) * n_plane, n_plane)
    fields["kind"][(fields["z"] < 0) | (fields["z"] > size[2])] = 1
    fields["m"] = fields["m"] * dx
    order = np.random.default_rng(seed).permutation(len(fields["id"]))
    return {k: v[order] for k, v in fields.items()}


def write_two_steps(path):
    writer = SnapshotWriter(path, OneRankComm(), SCENE, "0.1.0")
    writer.write(0, 0.0, 0, box_particles(seed=1))
    writer.write(1, 0.5, 120, box_particles(seed=2, time=0.5))
    return writer


def test_write_and_read_back_sorted_by_id(tmp_path):
    path = tmp_path / "snapshots.h5"
    writer = write_two_steps(path)
    assert writer.mode == "gather"

    fields, attrs = read_snapshot(path)
    assert attrs["index"] == 1 and attrs["time"] == 0.5 and attrs["step"] == 120
    assert attrs["complete"] == 1
    assert attrs["scene"] == SCENE and attrs["psph_version"] == "0.1.0"
    assert attrs["ranks"] == 1 and attrs["writer"] == "gather"
    np.testing.assert_array_equal(fields["id"], np.arange(len(fields["id"])))
    expected = box_particles(seed=2, time=0.5)
    order = np.argsort(expected["id"])
    for name, values in expected.items():
        np.testing.assert_array_equal(fields[name], values[order], err_msg=name)
    assert fields["id"].dtype == np.int64 and fields["kind"].dtype == np.int32
    assert fields["T"].dtype == np.float64

    first, attrs0 = read_snapshot(path, 0)
    assert attrs0["index"] == 0 and attrs0["step"] == 0
    assert list_steps(path) == [(0, 0.0, 0, True), (1, 0.5, 120, True)]


def test_interrupted_step_is_skipped(tmp_path):
    path = tmp_path / "snapshots.h5"
    write_two_steps(path)
    with h5py.File(path, "a") as f:  # a write cut short: data but no `complete`
        group = f.create_group("Step#2")
        group.create_dataset("x", data=np.zeros(3))
        group.attrs["time"] = 1.0
    assert list_steps(path)[-1] == (2, 1.0, -1, False)
    _, attrs = read_snapshot(path)
    assert attrs["index"] == 1
    with pytest.raises(InputError, match="Step#2 is incomplete"):
        read_snapshot(path, 2)
    xdmf = write_xdmf(path, tmp_path / "snapshots.xdmf")
    grids = ET.parse(xdmf).getroot().findall("./Domain/Grid/Grid")
    assert [g.get("Name") for g in grids] == ["Step#0", "Step#1"]


def test_rewriting_an_index_replaces_it(tmp_path):
    path = tmp_path / "snapshots.h5"
    writer = write_two_steps(path)
    writer.write(1, 0.75, 130, box_particles(seed=3))
    assert list_steps(path) == [(0, 0.0, 0, True), (1, 0.75, 130, True)]


def test_bad_files_raise_input_error(tmp_path):
    with pytest.raises(InputError, match="no such snapshot file"):
        read_snapshot(tmp_path / "missing.h5")
    text = tmp_path / "notes.h5"
    text.write_text("hello")
    with pytest.raises(InputError, match="not an HDF5 file"):
        read_snapshot(text)
    empty = tmp_path / "empty.h5"
    h5py.File(empty, "w").close()
    with pytest.raises(InputError, match=r"empty.h5: not a psph snapshot file \(no Step# groups\)"):
        read_snapshot(empty)
    broken = tmp_path / "broken.h5"
    with h5py.File(broken, "w") as f:
        f.create_group("Step#0")
    with pytest.raises(InputError, match="no complete snapshot"):
        read_snapshot(broken)
    good = tmp_path / "good.h5"
    write_two_steps(good)
    with pytest.raises(InputError, match="no Step#7"):
        read_snapshot(good, 7)
    with pytest.raises(InputError, match="out of range"):
        read_snapshot(good, -3)


def test_invalid_fields_are_rejected(tmp_path):
    writer = SnapshotWriter(tmp_path / "s.h5", OneRankComm(), SCENE, "0.1.0")
    with pytest.raises(ValueError, match="must include 'id'"):
        writer.write(0, 0.0, 0, {"x": np.zeros(2)})
    with pytest.raises(ValueError, match="has 3 values"):
        writer.write(0, 0.0, 0, {"id": np.arange(2), "x": np.zeros(3)})
    with pytest.raises(ValueError, match="not unique"):
        writer.write(0, 0.0, 0, {"id": np.array([0, 0]), "x": np.zeros(2)})


def test_id_run_writer_places_values_by_id(tmp_path):
    # The mpio writer's placement logic, run serially: two "ranks" each write their
    # particles (scattered ids, hence several runs) into one dataset; one has none.
    ids = np.random.default_rng(5).permutation(40)
    parts = [ids[:25], ids[25:], np.array([], dtype=np.int64)]
    with h5py.File(tmp_path / "runs.h5", "w") as f:
        dset = f.create_dataset("v", shape=(40,), dtype="f8")
        for part in parts:
            sorted_ids = np.sort(part)
            write_id_runs(dset, sorted_ids, 10.0 * sorted_ids)
        np.testing.assert_array_equal(dset[()], 10.0 * np.arange(40))


def test_xdmf_references_existing_datasets(tmp_path):
    path = tmp_path / "snapshots.h5"
    write_two_steps(path)
    xdmf = write_xdmf(path, tmp_path / "snapshots.xdmf")
    root = ET.parse(xdmf).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    series = root.find("./Domain/Grid")
    assert series.get("GridType") == "Collection" and series.get("CollectionType") == "Temporal"
    grids = series.findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == [0.0, 0.5]
    with h5py.File(path, "r") as f:
        for grid in grids:
            n = f[f"{grid.get('Name')}/x"].shape[0]
            topology = grid.find("Topology")
            assert topology.get("TopologyType") == "Polyvertex"
            assert int(topology.get("NumberOfElements")) == n
            # one N x 2 array (the form every ParaView reader opens): a virtual dataset in the
            # side file whose columns are the step's own x and y
            assert grid.find("Geometry").get("GeometryType") == "XY"
            (xy,) = grid.find("Geometry").findall("DataItem")
            points_file, points_dataset = xy.text.strip().split(":", 1)
            assert points_file == "snapshots.xdmf.h5" and xy.get("Dimensions") == f"{n} 2"
            with h5py.File(tmp_path / points_file, "r") as points:
                assert points[points_dataset].is_virtual
                np.testing.assert_array_equal(
                    points[points_dataset][()], np.c_[f[f"{grid.get('Name')}/x"][()], f[f"{grid.get('Name')}/y"][()]]
                )
            names = {a.get("Name") for a in grid.findall("Attribute")}
            assert names == set(f[grid.get("Name")]) - {"x", "y"}
            for item in grid.findall("Attribute/DataItem"):
                filename, dataset = item.text.strip().split(":", 1)
                assert filename == "snapshots.h5"  # relative to the XDMF file
                assert item.get("Format") == "HDF"
                assert tuple(int(d) for d in item.get("Dimensions").split()) == f[dataset].shape
                assert int(item.get("Precision")) == f[dataset].dtype.itemsize


def test_xdmf_of_a_3d_run_has_xyz_points(tmp_path):
    path = tmp_path / "snapshots.h5"
    writer = SnapshotWriter(path, OneRankComm(), SCENE, "0.1.0")
    writer.write(0, 0.0, 0, box_particles_3d(seed=1))
    root = ET.parse(write_xdmf(path, tmp_path / "snapshots.xdmf")).getroot()
    (grid,) = root.find("./Domain/Grid").findall("Grid")
    assert grid.find("Geometry").get("GeometryType") == "XYZ"
    (xyz,) = grid.find("Geometry").findall("DataItem")
    points_file, points_dataset = xyz.text.strip().split(":", 1)
    with h5py.File(path, "r") as f, h5py.File(tmp_path / points_file, "r") as points:
        n = f["Step#0/x"].shape[0]
        assert xyz.get("Dimensions") == f"{n} 3" and points_dataset == "/Step#0/xyz"
        np.testing.assert_array_equal(
            points[points_dataset][()], np.c_[f["Step#0/x"][()], f["Step#0/y"][()], f["Step#0/z"][()]]
        )
        assert {a.get("Name") for a in grid.findall("Attribute")} == set(f["Step#0"]) - {"x", "y", "z"}


def test_plot_of_a_3d_run_draws_a_plane(tmp_path):
    from psph.io.plots import _sliced

    path = tmp_path / "snapshots.h5"
    SnapshotWriter(path, OneRankComm(), SCENE, "0.1.0").write(0, 0.0, 0, box_particles_3d())
    fields, _ = read_snapshot(path)
    plane, label = _sliced(fields, "y=0.5", 0.05)
    assert label == "y = 0.225 m"  # the lattice plane nearest to half of the 0.4 m depth
    assert np.all(np.abs(fields["y"][np.isin(fields["id"], plane["id"])] - 0.225) < 1e-9)
    assert len(plane["id"]) == 16 * 10  # one whole plane of the 16 x 10 (x, z) lattice, walls included
    np.testing.assert_array_equal(plane["y"], fields["z"][np.isin(fields["id"], plane["id"])])  # (x, z) drawn
    for spec in ("z=0.5", "x=0"):
        assert os.path.exists(plot_snapshot(path, tmp_path / f"{spec}.png", field="speed", slice_spec=spec))
    with pytest.raises(InputError, match="--slice"):
        plot_snapshot(path, tmp_path / "bad.png", slice_spec="z=1.5")


def test_diagnostics_csv_round_trip(tmp_path):
    path = tmp_path / "diagnostics.csv"
    csv = DiagnosticsCSV(path)
    rows = [
        dict(
            time=0.0,
            step=0,
            dt=1e-4,
            kinetic_energy=0.0,
            internal_energy=1.5e9,
            total_mass=500.0,
            max_speed=0.0,
            T_min=20.0,
            T_max=80.0,
        ),
        dict(
            time=0.1,
            step=1000,
            dt=1.2e-4,
            kinetic_energy=1.0 / 3.0,
            internal_energy=1.5e9 + 1,
            total_mass=500.0,
            max_speed=0.02,
            T_min=20.5,
            T_max=79.5,
        ),
    ]
    for row in rows:
        csv.write_row(row)
    assert open(path).readline().strip() == (
        "time,step,dt,kinetic_energy,internal_energy,total_mass,max_speed,T_min,T_max"
    )
    columns = read_diagnostics(path)
    assert columns["step"].dtype == np.int64
    for name in rows[0]:
        np.testing.assert_array_equal(columns[name], [r[name] for r in rows])
    with pytest.raises(ValueError, match="missing columns"):
        csv.write_row({"time": 1.0})
    assert len(read_diagnostics(DiagnosticsCSV(tmp_path / "fresh.csv").path)["time"]) == 0
    with pytest.raises(InputError):
        read_diagnostics(tmp_path / "none.csv")


@pytest.mark.parametrize("field", ["T", "speed"])
def test_plot_snapshot_writes_png(tmp_path, field):
    path = tmp_path / "snapshots.h5"
    write_two_steps(path)
    png = plot_snapshot(path, tmp_path / f"{field}.png", field=field)
    size = os.path.getsize(png)
    assert 1024 < size < 300_000
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_plot_unknown_field_is_input_error(tmp_path):
    path = tmp_path / "snapshots.h5"
    write_two_steps(path)
    with pytest.raises(InputError, match="no field 'vorticity'"):
        plot_snapshot(path, tmp_path / "x.png", field="vorticity")


def test_plot_grid_writes_png(tmp_path):
    items = []
    for k in range(3):
        path = tmp_path / f"case{k}.h5"
        writer = SnapshotWriter(path, OneRankComm(), SCENE, "0.1.0")
        writer.write(0, 0.1 * k, k, box_particles(seed=k, time=k))
        items.append((path, f"gamma = {k + 1}"))
    png = plot_grid(items, tmp_path / "grid.png", field="T", ncols=2)
    assert os.path.getsize(png) > 1024


@pytest.mark.parametrize("particles", [box_particles, box_particles_3d], ids=["2d", "3d"])
def test_mpio_code_path_on_one_process(tmp_path, monkeypatch, particles):
    # The mpio writer with the parallel pieces swapped for serial ones, so its logic
    # (id placement, dataset dtypes, attrs order) runs in the plain venv too.
    import psph.io.snapshots as snapshots

    monkeypatch.setattr(snapshots, "_h5py_has_mpi", lambda: True)
    monkeypatch.setattr(SnapshotWriter, "_open_mpio", lambda self, mode: h5py.File(self.path, mode))
    monkeypatch.setattr(SnapshotWriter, "_collective_dxpl", staticmethod(lambda: None))
    mpio_path, gather_path = tmp_path / "mpio.h5", tmp_path / "gather.h5"
    mpio = SnapshotWriter(mpio_path, OneRankComm(), SCENE, "0.1.0", mode="mpio")
    gather = SnapshotWriter(gather_path, OneRankComm(), SCENE, "0.1.0", mode="gather")
    assert mpio.mode == "mpio"
    for index in range(2):
        fields = particles(seed=index)
        mpio.write(index, 0.1 * index, index, fields)
        gather.write(index, 0.1 * index, index, fields)
    with h5py.File(mpio_path, "r") as a, h5py.File(gather_path, "r") as b:
        assert a.attrs["writer"] == "mpio" and b.attrs["writer"] == "gather"
        for step in b:
            assert dict(a[step].attrs) == dict(b[step].attrs)
            for name in b[step]:
                assert a[step][name].dtype == b[step][name].dtype
                np.testing.assert_array_equal(a[step][name][()], b[step][name][()])
    with pytest.raises(ValueError, match="permutation"):
        mpio.write(2, 0.2, 2, {"id": np.array([0, 5]), "x": np.zeros(2)})

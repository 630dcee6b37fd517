"""Run by pvpython (not pytest): open an XDMF file with one ParaView reader and print what it
loaded as one JSON line: the time steps, and at the last one the point count, the point-array
names and the bounds. A reader that crashes ends the process without that line."""

import json
import sys

from paraview import servermanager, simple

reader_name, path = sys.argv[1], sys.argv[2]
if reader_name == "XDMFReader":  # the legacy reader takes a list under another property name
    reader = simple.XDMFReader(FileNames=[path])
    reader.PointArrayStatus = list(reader.GetProperty("PointArrayInfo")[::2])
else:
    reader = getattr(simple, reader_name)(FileName=[path])
times = list(reader.TimestepValues)
reader.UpdatePipeline(times[-1])
data = servermanager.Fetch(reader)
if not data.IsA("vtkDataSet"):  # a multiblock: the first leaf holds the particles
    blocks = data.NewIterator()
    blocks.InitTraversal()
    data = blocks.GetCurrentDataObject()
points = data.GetPointData()
print(
    "PROBE "
    + json.dumps(
        dict(
            times=times,
            points=data.GetNumberOfPoints(),
            bounds=list(data.GetBounds()),
            arrays=sorted(points.GetArrayName(i) for i in range(points.GetNumberOfArrays())),
        )
    )
)

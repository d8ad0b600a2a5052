#!/usr/bin/python3
"""Tests of the report's snapshots (scripts/sphbench_report/vtk.py, snapshots.py): the .vtp reader
on files written here byte by byte per the agreed format (Float32 and Float64, malformed and
truncated files), the legacy .vtk reader on the program's snapshots, and the snapshot figures
made from .vtp files. The fixture (tests/report_fixture.py) runs the built program; see there."""
import glob
import os
import shutil
import struct
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report_fixture as fx  # noqa: E402
from report_fixture import load, save  # noqa: E402
from sphbench_report.vtk import read_snapshot, read_vtk  # noqa: E402


def tearDownModule():
    fx.cleanup()


def vtp_bytes(points, velocities, real, time=0.5, block_order=None, header_type="UInt64"):
    """A VTK XML PolyData file as the C++ writer makes it (the format of the snapshot files):
    an XML header whose arrays are `format="appended"` with offsets, then `_` and one block per
    array (a little-endian byte count of `header_type`, then the little-endian values). The
    blocks go in `block_order` (default: as the header lists them); offsets follow them."""
    n = len(points)
    f = {"Float32": "f", "Float64": "d"}[real]
    count = {"UInt64": "<Q", "UInt32": "<I"}[header_type]
    flat = lambda rows: [x for r in rows for x in r]  # noqa: E731
    arrays = {  # name: (struct format of the values, values)
        "Points": (f"<{3 * n}{f}", flat(points)),
        "connectivity": (f"<{n}q", list(range(n))),
        "offsets": (f"<{n}q", list(range(1, n + 1))),
        "velocity": (f"<{3 * n}{f}", flat(velocities)),
        "density": (f"<{n}{f}", [1000.0 + k for k in range(n)]),
        "pressure": (f"<{n}{f}", [10.0 * k for k in range(n)]),
        "id": (f"<{n}q", list(range(n))),
    }
    blocks, offsets = b"", {}
    for name in block_order or list(arrays):
        data = struct.pack(arrays[name][0], *arrays[name][1])
        offsets[name] = len(blocks)
        blocks += struct.pack(count, len(data)) + data
    head = f"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="{header_type}">
  <PolyData>
    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">
      <FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{time!r}</DataArray></FieldData>
      <Points><DataArray type="{real}" NumberOfComponents="3" format="appended" offset="{offsets['Points']}"/></Points>
      <Verts><DataArray type="Int64" Name="connectivity" format="appended" offset="{offsets['connectivity']}"/>
             <DataArray type="Int64" Name="offsets" format="appended" offset="{offsets['offsets']}"/></Verts>
      <PointData Vectors="velocity" Scalars="density">
        <DataArray type="{real}" Name="velocity" NumberOfComponents="3" format="appended" offset="{offsets['velocity']}"/>
        <DataArray type="{real}" Name="density" format="appended" offset="{offsets['density']}"/>
        <DataArray type="{real}" Name="pressure" format="appended" offset="{offsets['pressure']}"/>
        <DataArray type="Int64" Name="id" format="appended" offset="{offsets['id']}"/>
      </PointData>
    </Piece>
  </PolyData>
  <AppendedData encoding="raw">
   _"""
    return head.encode("ascii") + blocks + b"\n  </AppendedData>\n</VTKFile>\n"


def legacy_vtk_text(points, velocities):
    """A legacy ASCII VTK polydata file as the program wrote them before .vtp, each value in
    repr() (a double that parses back exactly)."""
    n = len(points)
    lines = ["# vtk DataFile Version 3.0", "sphbench fluid particles", "ASCII", "DATASET POLYDATA",
             f"POINTS {n} float"]
    lines += [" ".join(repr(float(c)) for c in p) for p in points]
    lines += [f"VERTICES {n} {2 * n}"] + [f"1 {i}" for i in range(n)]
    lines += [f"POINT_DATA {n}", "VECTORS velocity float"]
    lines += [" ".join(repr(float(c)) for c in v) for v in velocities]
    return "\n".join(lines) + "\n"


def float32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


# Positions and velocities that float32 cannot hold exactly, one particle with z = 0 (2D).
POINTS = [(0.1 * k + 1.0 / 3.0, 0.25 - 0.07 * k, 1e-3 * k * k) for k in range(7)] + [(2.5, 0.125, 0.0)]
VELOCITIES = [(-1.0 / 7.0 * k, 5.0 + 0.3 * k, -2.0e-4) for k in range(7)] + [(0.0, -9.81, 0.0)]


class VtpReaderTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="sphbench_test_vtp_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def write(self, data, name="t000.50000.vtp"):
        path = os.path.join(self.dir, name)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def test_round_trip(self):
        for real, exact in (("Float64", lambda x: x), ("Float32", float32)):
            for order in (None, ["velocity", "id", "Points", "pressure", "offsets", "density", "connectivity"]):
                for header_type in ("UInt64", "UInt32"):
                    path = self.write(vtp_bytes(POINTS, VELOCITIES, real, block_order=order, header_type=header_type))
                    pos, vel = read_snapshot(path)
                    what = (real, order, header_type)
                    self.assertEqual(pos.shape, (len(POINTS), 3), what)
                    self.assertEqual(vel.shape, (len(POINTS), 3), what)
                    self.assertEqual(pos.tolist(), [[exact(x) for x in p] for p in POINTS], what)
                    self.assertEqual(vel.tolist(), [[exact(x) for x in v] for v in VELOCITIES], what)
                    self.assertEqual(str(pos.dtype), "float64")

    def test_no_particles(self):
        pos, vel = read_snapshot(self.write(vtp_bytes([], [], "Float32")))
        self.assertEqual((pos.shape, vel.shape), ((0, 3), (0, 3)))

    def assert_refused(self, data, pattern):
        path = self.write(data)
        with self.assertRaisesRegex(ValueError, pattern):
            read_snapshot(path)

    def test_truncated(self):
        good = vtp_bytes(POINTS, VELOCITIES, "Float64")
        start = good.index(b"_", good.index(b"<AppendedData")) + 1
        # Cut inside the last block (id, an array the figures do not read), inside the first block's
        # byte count, in the XML header.
        self.assert_refused(good[:len(good) - 40], r"id: block at offset \d+ needs 64 bytes.*truncated")
        self.assert_refused(good[:start + 4], r"offset 0 is outside the appended data.*truncated")
        self.assert_refused(good[:start - 200], "malformed VTK XML header")
        # Cut right after the last block: every block whole, but the file is not closed.
        self.assert_refused(good[:good.rindex(b"\n  </AppendedData>")], "no </AppendedData> after the last block")

    def test_malformed(self):
        good = vtp_bytes(POINTS, VELOCITIES, "Float32")
        n = len(POINTS)
        self.assert_refused(good.replace(b'NumberOfPoints="%d"' % n, b'NumberOfPoints="%d"' % (n + 1)),
                            r"Points: \d+ values, expected 3 x 9 points")
        self.assert_refused(good.replace(b'NumberOfPoints="%d"' % n, b'NumberOfPoints="many"'),
                            "Piece: NumberOfPoints: expected a non-negative integer, found 'many'")
        self.assert_refused(good.replace(b'type="PolyData"', b'type="UnstructuredGrid"'), "not a VTK PolyData file")
        self.assert_refused(good.replace(b'encoding="raw"', b'encoding="base64"'), 'only encoding="raw"')
        self.assert_refused(good.replace(b'<DataArray type="Float32" NumberOfComponents="3"',
                                         b'<DataArray type="Float16" NumberOfComponents="3"'),
                            "Points: unsupported type 'Float16'")
        self.assert_refused(good.replace(b'header_type="UInt64"', b'header_type="Int8"'), "unsupported .*header_type")
        self.assert_refused(good.replace(b"<Points>", b"<Nope>").replace(b"</Points>", b"</Nope>"), "no Points array")
        self.assert_refused(b"\x00\x01 binary junk", "neither a VTK XML file nor a legacy VTK file")

    def test_a_report_figure_from_vtp_equals_the_one_from_vtk(self):
        # The program's .vtp snapshots, rewritten as legacy ASCII .vtk (repr() holds the values
        # exactly): the report draws the very same pixels from either.
        import matplotlib.image
        src = fx.copy_folder("splash", "splash_vtp")
        dst = fx.copy_folder("splash", "splash_vtk")
        for path in fx.result_files(dst):
            doc = load(path)
            for s in doc["snapshots"]:
                vtp = os.path.join(dst, s["file"])
                self.assertTrue(vtp.endswith(".vtp"), vtp)
                pos, vel = read_snapshot(vtp)
                s["file"] = s["file"][:-len(".vtp")] + ".vtk"
                with open(os.path.join(dst, s["file"]), "w", encoding="ascii") as f:
                    f.write(legacy_vtk_text(pos.tolist(), vel.tolist()))
                self.assertTrue((read_vtk(os.path.join(dst, s["file"]))[0] == pos).all())
                os.remove(vtp)
            save(path, doc)
        self.assertFalse(glob.glob(os.path.join(dst, "*.snapshots", "*.vtp")))
        out = {}
        for name, folder in (("vtp", src), ("vtk", dst)):
            index = load(os.path.join(folder, "matrix.json"))
            index["report"] = {"plots": ["snapshots"]}
            save(os.path.join(folder, "matrix.json"), index)
            out[name] = os.path.join(fx.tmp(), "report_snapshots_" + name)
            p = fx.report(folder, "--out", out[name])
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertNotIn("warning", p.stderr)
        pngs = sorted(os.path.basename(p) for p in glob.glob(os.path.join(out["vtk"], "snapshots_*.png")))
        self.assertEqual(len(pngs), 2, pngs)  # splash_2d and splash_3d
        self.assertEqual(pngs, sorted(os.path.basename(p)
                                      for p in glob.glob(os.path.join(out["vtp"], "snapshots_*.png"))))
        for png in pngs:
            a, b = (matplotlib.image.imread(os.path.join(out[k], png)) for k in ("vtk", "vtp"))
            self.assertEqual(a.shape, b.shape, png)
            self.assertTrue((a == b).all(), png)

    def test_unreadable_snapshot_is_reported(self):
        # A truncated .vtp among good ones: the figure is made from the others, and report.md
        # names the file and the reason.
        d = fx.copy_folder("splash", "splash_bad_vtp")
        path = sorted(fx.result_files(d))[0]
        doc = load(path)
        s = doc["snapshots"][0]
        pos, vel = read_snapshot(os.path.join(d, s["file"]))
        os.remove(os.path.join(d, s["file"]))
        with open(os.path.join(d, s["file"]), "wb") as f:
            f.write(vtp_bytes(pos.tolist(), vel.tolist(), "Float32")[:-100])
        save(path, doc)
        out = os.path.join(fx.tmp(), "report_bad_vtp")
        p = fx.report(d, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn(s["file"], p.stderr)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        line = [l for l in md.splitlines() if l.startswith("Unreadable snapshot:")]
        self.assertEqual(len(line), 1, line)
        self.assertIn(s["file"], line[0])
        self.assertIn("truncated", line[0])


class LegacyVtkTest(unittest.TestCase):
    def test_program_snapshots(self):
        # Every snapshot of the fixture's runs: one point per fluid particle, inside the container.
        folder = fx.folder("splash")
        seen = 0
        for path in fx.result_files(folder):
            r = load(path)
            lo, hi = r["run"]["container"]["min"], r["run"]["container"]["max"]
            for s in r["snapshots"]:
                pos, vel = read_snapshot(os.path.join(folder, s["file"]))
                self.assertEqual(pos.shape, (r["run"]["fluid_particles"], 3), s["file"])
                self.assertEqual(vel.shape, pos.shape)
                for d in range(r["run"]["dimension"]):
                    self.assertTrue((pos[:, d] >= lo[d] - 1e-6).all() and (pos[:, d] <= hi[d] + 1e-6).all())
                if r["run"]["dimension"] == 2:
                    self.assertTrue((pos[:, 2] == 0).all())
                seen += 1
        self.assertEqual(seen, 8)  # 4 runs x 2 snapshot times

    def test_malformed_legacy(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "t.vtk")
            with open(path, "w", encoding="ascii") as f:
                f.write("# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 1\n")
            with self.assertRaisesRegex(ValueError, "malformed VTK file"):
                read_snapshot(path)


if __name__ == "__main__":
    unittest.main(verbosity=2)

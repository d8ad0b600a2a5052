"""Snapshot readers: VTK XML PolyData (.vtp, raw appended data) and legacy ASCII VTK (.vtk)."""
import re
import xml.etree.ElementTree as ET

# VTK's type names and their numpy codes (without the byte order).
VTK_TYPES = {"Float32": "f4", "Float64": "f8", "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2",
             "Int32": "i4", "UInt32": "u4", "Int64": "i8", "UInt64": "u8"}


def read_snapshot(path):
    """Positions (n x 3) and velocities (n x 3, zero when the file has none) of a snapshot file,
    .vtp or legacy .vtk, told apart by the file's first bytes. ValueError when malformed."""
    with open(path, "rb") as f:
        head = f.read(64).lstrip()
    if head.startswith(b"# vtk DataFile"):
        return read_vtk(path)
    if head.startswith(b"<?xml") or head.startswith(b"<VTKFile"):
        return read_vtp(path)
    raise ValueError("neither a VTK XML file nor a legacy VTK file (unknown first bytes)")


def read_vtp(path):
    """Positions and velocities of a VTK XML PolyData file whose arrays are raw appended blocks
    (each a little- or big-endian byte count of the file's header_type, then the data; an
    array's offset counts from the byte after the '_' that opens the appended data), as
    common/vtk.cpp writes it; inline ascii arrays are read too."""
    import numpy as np
    with open(path, "rb") as f:
        data = f.read()
    tag = re.search(rb"<AppendedData\b[^>]*>", data)
    # The XML up to the appended data, closed, is the header: the raw bytes are no XML.
    xml = data[:tag.start()] + b"</VTKFile>" if tag else data
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise ValueError(f"malformed VTK XML header ({e})")
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise ValueError(f"not a VTK PolyData file (root <{root.tag} type=\"{root.get('type')}\">)")
    if root.get("compressor"):
        raise ValueError(f"compressed data ({root.get('compressor')}) is not supported")
    order = {"LittleEndian": "<", "BigEndian": ">"}.get(root.get("byte_order", "LittleEndian"))
    header_type = VTK_TYPES.get(root.get("header_type", "UInt32"))
    if order is None or header_type not in ("u4", "u8"):
        raise ValueError(f"unsupported byte_order {root.get('byte_order')!r} or header_type "
                         f"{root.get('header_type')!r}")
    pieces = root.findall("PolyData/Piece")
    if len(pieces) != 1:
        raise ValueError(f"expected one PolyData Piece, found {len(pieces)}")
    piece = pieces[0]
    n = integer(piece, "NumberOfPoints", None, "Piece")
    appended = None
    if tag:
        encoding = re.search(rb'encoding="([^"]*)"', tag.group(0))
        if encoding is None or encoding.group(1) != b"raw":
            raise ValueError("AppendedData: only encoding=\"raw\" is supported")
        start = data.find(b"_", tag.end())
        if start < 0:
            raise ValueError("AppendedData: no '_' before the data")
        appended = memoryview(data)[start + 1:]

    def block(element, what):
        """(start, stop) in the appended data of an appended array's values."""
        if appended is None:
            raise ValueError(f"{what}: appended array but no AppendedData")
        off = integer(element, "offset", None, what)
        size = np.dtype(header_type).itemsize
        if off + size > len(appended):
            raise ValueError(f"{what}: offset {off} is outside the appended data ({len(appended)} bytes; "
                             "truncated file?)")
        nbytes = int(np.frombuffer(appended[off:off + size], dtype=order + header_type)[0])
        if off + size + nbytes > len(appended):
            raise ValueError(f"{what}: block at offset {off} needs {nbytes} bytes, the file has "
                             f"{len(appended) - off - size} (truncated file?)")
        return off + size, off + size + nbytes

    # Every block must be whole and the data closed after the last, also for the arrays not read
    # here: a file cut short is refused, not read in part.
    ends = [block(e, e.get("Name") or "Points")[1] for e in piece.iter("DataArray") if e.get("format") == "appended"]
    if ends and b"</AppendedData>" not in bytes(appended[max(ends):]):
        raise ValueError("no </AppendedData> after the last block (truncated file?)")

    def array(element, what):
        """The element's values as an n x 3 float array."""
        if element is None:
            raise ValueError(f"no {what} array")
        kind = VTK_TYPES.get(element.get("type"))
        if kind is None:
            raise ValueError(f"{what}: unsupported type {element.get('type')!r}")
        comps = integer(element, "NumberOfComponents", "1", what)
        if comps != 3:
            raise ValueError(f"{what}: expected 3 components, found {comps}")
        fmt = element.get("format")
        if fmt == "appended":
            start, stop = block(element, what)
            if (stop - start) % np.dtype(kind).itemsize:
                raise ValueError(f"{what}: a block of {stop - start} bytes is no whole number of {element.get('type')}")
            values = np.frombuffer(appended[start:stop], dtype=order + kind)
        elif fmt == "ascii":
            values = np.array((element.text or "").split(), dtype=kind)
        else:
            raise ValueError(f"{what}: format {fmt!r} is not supported (appended or ascii)")
        if values.size != 3 * n:
            raise ValueError(f"{what}: {values.size} values, expected 3 x {n} points")
        return values.astype(float).reshape(n, 3)

    pos = array(piece.find("Points/DataArray"), "Points")
    vel_el = piece.find("PointData/DataArray[@Name='velocity']")
    vel = array(vel_el, "velocity") if vel_el is not None else np.zeros_like(pos)
    return pos, vel


def integer(element, key, default, what):
    """The element's attribute `key` as a non-negative integer; ValueError naming it otherwise."""
    text = element.get(key, default)
    try:
        v = int(text)
    except (TypeError, ValueError):
        v = -1
    if v < 0:
        raise ValueError(f"{what}: {key}: expected a non-negative integer, found {text!r}")
    return v


def read_vtk(path):
    """Positions (n x 3) and velocities (n x 3) of a legacy ASCII VTK polydata file as
    common/vtk.cpp wrote it before the .vtp files (POINTS, VERTICES, POINT_DATA with VECTORS
    and SCALARS)."""
    import numpy as np
    with open(path, encoding="ascii") as f:
        head = [f.readline() for _ in range(3)]
        tokens = f.read().split()
    if not head[0].startswith("# vtk DataFile") or head[2].strip() != "ASCII":
        raise ValueError("not a legacy ASCII VTK file")
    pos = vel = None
    i, n = 0, None
    try:
        while i < len(tokens):
            t = tokens[i].upper()
            if t == "POINTS":
                n = int(tokens[i + 1])
                pos = np.array(tokens[i + 3:i + 3 + 3 * n], dtype=float).reshape(n, 3)
                i += 3 + 3 * n
            elif t in ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"):
                i += 3 + int(tokens[i + 2])
            elif t == "VECTORS":
                data = np.array(tokens[i + 3:i + 3 + 3 * n], dtype=float).reshape(n, 3)
                if tokens[i + 1] == "velocity":
                    vel = data
                i += 3 + 3 * n
            elif t == "SCALARS":
                i += 3
                if tokens[i].upper() != "LOOKUP_TABLE":
                    comps = int(tokens[i])
                    i += 1
                else:
                    comps = 1
                i += 2 + comps * n
            else:  # DATASET, POINT_DATA, CELL_DATA and their counts
                i += 1
    except (IndexError, ValueError) as e:
        raise ValueError(f"malformed VTK file ({e})")
    if pos is None:
        raise ValueError("no POINTS")
    if vel is None:
        vel = np.zeros_like(pos)
    return pos, vel

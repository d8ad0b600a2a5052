#!/usr/bin/python3
"""Tests of the sphbench program as a user meets it: bad input, help, real runs, results.

CTest runs it as `/usr/bin/python3 tests/test_cli.py` with the environment
    SPHBENCH             path of the sphbench binary
    SPHBENCH_SOURCE_DIR  the repository root
By hand:
    SPHBENCH=build/release/benchmarks/sphbench SPHBENCH_SOURCE_DIR=. /usr/bin/python3 tests/test_cli.py

Bad input (DESIGN section 7) must give exit status 2, exactly one line on standard error that
names the file (or the option) and the JSON pointer, and write nothing. Each case runs with
--out into a fresh folder, from a fresh working folder, and both must stay empty.
"""
import copy
import glob
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import jsonschema

try:  # VTK's own reader, where Debian's python3-vtk9 is installed (optional: the checks above suffice)
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
except ImportError:
    vtkXMLPolyDataReader = None

SPHBENCH = os.environ.get("SPHBENCH", "")
SOURCE_DIR = os.path.abspath(os.environ.get("SPHBENCH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..")))
SCHEMAS = os.path.join(SOURCE_DIR, "schemas")
SCENARIOS = os.path.join(SOURCE_DIR, "scenarios")
TIMEOUT = 120  # seconds per program call: a hang is a failure, not a stuck test

sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
import validate  # noqa: E402  scripts/validate.py


def load_schema(kind):
    with open(os.path.join(SCHEMAS, kind + ".schema.json"), encoding="utf-8") as f:
        schema = json.load(f)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def sphbench(args, cwd, env_extra=None, user=None):
    env = dict(os.environ)
    env.update(env_extra or {})
    return subprocess.run([SPHBENCH] + list(args), cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT, env=env,
                          user=user)


# A small valid 2D scenario (100 fluid particles, 0.01 s) that every bad-input case mutates.
BASE = {
    "schema": "sphbench.scenario/1",
    "name": "cli_case",
    "description": "test_cli.py base case",
    "dimension": 2,
    "container": {"min": [0, 0], "max": [0.5, 0.5]},
    "obstacles": [{"min": [0.4, 0.0], "max": [0.45, 0.1]}],
    "fluid": [{"min": [0, 0], "max": [0.25, 0.25], "velocity": [0, 0]}],
    "spacing": 0.025,
    "jitter": 0,
    "seed": 0,
    "physics": {"rest_density": 1000, "gravity": [0, -9.81], "viscosity": 0.001, "kernel": "cubic_spline"},
    "time": {"end": 0.01, "dt": "cfl", "cfl": 0.25, "dt_max": 0.005},
    "solver": {"wcsph": {}},
    "measure": {"samples": 3, "every": 1, "probes": [[0.1, 0.05]], "snapshots": []},
}

DELETE = object()
IMPACT_DATA = os.path.join(SOURCE_DIR, "tests", "data", "impact")  # small CSVs, good and malformed


def edit(*changes):
    """A scenario mutation: pairs of (JSON pointer, value); value DELETE removes the key."""
    pairs = list(zip(changes[0::2], changes[1::2]))

    def apply(doc):
        for ptr, value in pairs:
            parts = ptr.strip("/").split("/")
            node = doc
            for p in parts[:-1]:
                node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
            last = parts[-1]
            if isinstance(node, list):
                node[int(last)] = value
            elif value is DELETE:
                node.pop(last, None)
            else:
                node[last] = value
        return doc

    return apply


class Case:
    """One bad-input case.

    scenario: a mutation of BASE (callable), raw text (str) or None (BASE as is);
    args: arguments after the scenario path and the default --out ({outdir}: the fresh output
          folder, {inputs}: the folder holding the scenario file);
    who: what stderr must name: "FILE" (the scenario path), an option such as "--set", a literal
         path, or None (just one line);
    pointer: the JSON pointer stderr must name after `who`, or None;
    schema: True when schemas/scenario.schema.json must reject the file too, False when only the
            program can (cross-field or registry checks), None when the file itself is valid (the
            schema must accept it) or is not JSON at all;
    path: instead of writing a scenario file, pass this path ({inputs} allowed);
    matrix: a mutation of MATRIX (callable) or raw text: the case runs `sphbench matrix` on it
            (written beside the scenario, which it names) with --out-dir {outdir}/m, "FILE" is
            the matrix path and `schema` is about schemas/matrix.schema.json;
    unreadable: the scenario file exists but its reader may not read it (mode 000; as root, the
            program runs as the user nobody, since root reads any file).
    """

    def __init__(self, name, scenario=None, args=(), who="FILE", pointer=None, schema=True, path=None,
                 command="run", expect=None, needs=None, matrix=None, unreadable=False):
        self.name, self.scenario, self.args, self.who, self.pointer = name, scenario, list(args), who, pointer
        self.schema, self.path, self.command, self.expect, self.needs = schema, path, command, expect, needs
        self.matrix, self.unreadable = matrix, unreadable
        if matrix is not None and command == "run":
            self.command = "matrix"


# A valid matrix of one cell over BASE (matrix cases write it as matrix.json beside scenario.json).
MATRIX = {
    "schema": "sphbench.matrix/1",
    "name": "cli_matrix",
    "scenarios": ["scenario.json"],
    "axes": {"solver": ["wcsph"], "time.end": [0.01]},
}


def medit(**changes):
    """A matrix mutation: top-level key -> value (DELETE removes it); axes=... replaces the axes."""

    def apply(doc):
        for k, v in changes.items():
            if v is DELETE:
                doc.pop(k, None)
            else:
                doc[k] = v
        return doc

    return apply


BAD_INPUT = [
    # --- the file itself
    Case("missing file", path="{inputs}/no_such_file.json", schema=None, expect="cannot open"),
    Case("a directory", path="{inputs}", schema=None, expect="directory"),
    Case("unreadable file (no read permission)", unreadable=True, schema=None, expect="Permission denied"),
    Case("unreadable file (read error: /proc/self/mem)", path="/proc/self/mem", schema=None,
         expect="cannot read file: Input/output error"),
    Case("a file that never ends (/dev/zero)", path="/dev/zero", schema=None, expect="at most 256 MiB"),
    Case("empty file", "", schema=None, expect="empty"),
    Case("whitespace only", "  \n\t\n", schema=None, expect="empty"),
    Case("invalid JSON (line and column)", '{\n  "schema": "sphbench.scenario/1",\n  "name": ]\n}', schema=None,
         expect="line 3, column 11"),
    Case("truncated JSON", '{"schema": "sphbench.scenario/1", "name": "x"', schema=None, expect="line 1"),
    Case("NaN literal", json.dumps(BASE).replace('"jitter": 0', '"jitter": NaN'), schema=None, expect="line 1"),
    Case("trailing garbage", json.dumps(BASE) + " x", schema=None, expect="invalid JSON"),
    Case("deeply nested value (10^5 levels)",
         json.dumps(BASE).replace('"jitter": 0', '"jitter": ' + "[" * 100000 + "]" * 100000), pointer="/jitter"),
    Case("top level is an array", "[1, 2]", schema=True, expect="object"),
    Case("top level is a string", '"sphbench.scenario/1"', schema=True, expect="object"),
    # --- the schema string
    Case("schema missing", edit("/schema", DELETE), pointer="/schema"),
    Case("schema of another kind", edit("/schema", "sphbench.matrix/1"), pointer="/schema"),
    Case("schema unknown kind", edit("/schema", "sphbench.foo/1"), pointer="/schema"),
    Case("schema wrong version", edit("/schema", "sphbench.scenario/2"), pointer="/schema"),
    Case("schema not a string", edit("/schema", 1), pointer="/schema"),
    # --- unknown keys, top level and nested
    Case("unknown key at top level", edit("/colour", "blue"), pointer="/colour"),
    Case("unknown key /physics/foo", edit("/physics/foo", 1), pointer="/physics/foo"),
    Case("unknown key /fluid/0/colour", edit("/fluid/0/colour", "blue"), pointer="/fluid/0/colour"),
    Case("unknown key /container/foo", edit("/container/foo", 1), pointer="/container/foo"),
    Case("unknown key /obstacles/0/velocity", edit("/obstacles/0/velocity", [0, 0]), pointer="/obstacles/0/velocity"),
    Case("unknown key /time/foo", edit("/time/foo", 1), pointer="/time/foo"),
    Case("unknown key /measure/foo", edit("/measure/foo", 1), pointer="/measure/foo"),
    Case("key with a slash is escaped", edit("/a~b", 1), pointer="/a~0b"),
    # --- missing required keys
    Case("name missing", edit("/name", DELETE), pointer="/name"),
    Case("name empty", edit("/name", ""), pointer="/name"),
    Case("dimension missing", edit("/dimension", DELETE), pointer="/dimension"),
    Case("container missing", edit("/container", DELETE), pointer="/container"),
    Case("container max missing", edit("/container/max", DELETE), pointer="/container/max"),
    Case("fluid missing", edit("/fluid", DELETE), pointer="/fluid"),
    Case("fluid empty", edit("/fluid", []), pointer="/fluid"),
    Case("time missing", edit("/time", DELETE), pointer="/time"),
    Case("time.end missing", edit("/time/end", DELETE), pointer="/time/end"),
    Case("neither particles nor spacing", edit("/spacing", DELETE), pointer="/particles"),
    Case("both particles and spacing", edit("/particles", 100), pointer="/spacing"),
    # --- wrong types
    Case("dimension a string", edit("/dimension", "2"), pointer="/dimension"),
    Case("dimension not whole", edit("/dimension", 2.5), pointer="/dimension"),
    Case("name a number", edit("/name", 5), pointer="/name"),
    Case("description a number", edit("/description", 5), pointer="/description"),
    Case("container an array", edit("/container", [0, 1]), pointer="/container"),
    Case("fluid an object", edit("/fluid", {"min": [0, 0], "max": [0.25, 0.25]}), pointer="/fluid"),
    Case("fluid item a number", edit("/fluid", [1]), pointer="/fluid/0"),
    Case("obstacles an object", edit("/obstacles", {}), pointer="/obstacles"),
    Case("physics a number", edit("/physics", 1), pointer="/physics"),
    Case("time.end a string", edit("/time/end", "1"), pointer="/time/end"),
    Case("time.end a boolean", edit("/time/end", True), pointer="/time/end"),
    Case("time.end null", edit("/time/end", None), pointer="/time/end"),
    Case("jitter a boolean", edit("/jitter", True), pointer="/jitter"),
    Case("kernel a number", edit("/physics/kernel", 3), pointer="/physics/kernel"),
    Case("kernel unknown", edit("/physics/kernel", "gaussian"), pointer="/physics/kernel"),
    Case("dt an unknown word", edit("/time/dt", "fast"), pointer="/time/dt"),
    Case("dt a boolean", edit("/time/dt", True), pointer="/time/dt"),
    Case("vector element a string", edit("/container/min", ["0", 0]), pointer="/container/min"),
    Case("probes not an array", edit("/measure/probes", "x"), pointer="/measure/probes"),
    Case("probe not an array", edit("/measure/probes", [1]), pointer="/measure/probes/0"),
    Case("snapshots a number", edit("/measure/snapshots", 0.5), pointer="/measure/snapshots"),
    Case("samples not whole", edit("/measure/samples", 2.5), pointer="/measure/samples"),
    Case("solver block a string", edit("/solver", "wcsph"), pointer="/solver"),
    Case("solver block empty", edit("/solver", {}), pointer="/solver"),
    Case("solver parameters not an object", edit("/solver", {"wcsph": 5}), pointer="/solver/wcsph"),
    # --- negative, zero and huge values
    Case("spacing zero", edit("/spacing", 0), pointer="/spacing"),
    Case("spacing negative", edit("/spacing", -0.025), pointer="/spacing"),
    Case("spacing overflowing", json.dumps(BASE).replace('"spacing": 0.025', '"spacing": 1e400'), schema=None,
         pointer="/spacing"),
    Case("time.end infinite (1e400)", json.dumps(BASE).replace('"end": 0.01', '"end": 1e400'), schema=True,
         pointer="/time/end", expect="expected a finite number"),
    Case("gravity infinite (-1e999)", json.dumps(BASE).replace('-9.81', '-1e999'), schema=None,
         pointer="/physics/gravity/1", expect="expected a finite number"),
    Case("probe coordinate infinite (1e999)", json.dumps(BASE).replace('[[0.1, 0.05]]', '[[0.1, 1e999]]'), schema=None,
         pointer="/measure/probes/0/1"),
    Case("--set time.end=NaN", None, ["--set", "time.end=NaN"], pointer="/time/end", schema=None),
    Case("--set spacing=inf", None, ["--set", "spacing=inf"], pointer="/spacing", schema=None),
    Case("--set spacing=-1e999 (negative infinity)", None, ["--set", "spacing=-1e999"], pointer="/spacing", schema=None),
    Case("--set viscosity=Infinity", None, ["--set", "physics.viscosity=Infinity"], pointer="/physics/viscosity",
         schema=None),
    Case("spacing so small the fluid exceeds 1e8 particles", edit("/spacing", 1e-5), pointer="/spacing", schema=False),
    Case("particles 0", edit("/spacing", DELETE, "/particles", 0), pointer="/particles"),
    Case("particles negative", edit("/spacing", DELETE, "/particles", -5), pointer="/particles"),
    Case("particles 10^8 + 1", edit("/spacing", DELETE, "/particles", 10**8 + 1), pointer="/particles"),
    Case("particles 10^9", edit("/spacing", DELETE, "/particles", 10**9), pointer="/particles"),
    Case("particles 10^30", edit("/spacing", DELETE, "/particles", 1e30), pointer="/particles"),
    Case("particles not whole", edit("/spacing", DELETE, "/particles", 100.5), pointer="/particles"),
    Case("dimension 1", edit("/dimension", 1), pointer="/dimension"),
    Case("dimension 4", edit("/dimension", 4), pointer="/dimension"),
    Case("time.end zero", edit("/time/end", 0), pointer="/time/end"),
    Case("time.end negative", edit("/time/end", -1), pointer="/time/end"),
    Case("time.end huge", edit("/time/end", 1e7), pointer="/time/end"),
    Case("dt zero", edit("/time/dt", 0), pointer="/time/dt"),
    Case("dt negative", edit("/time/dt", -0.001), pointer="/time/dt"),
    Case("dt above the end time", edit("/time/dt", 0.02), pointer="/time/dt", schema=False),
    Case("cfl zero", edit("/time/cfl", 0), pointer="/time/cfl"),
    Case("cfl above 1", edit("/time/cfl", 1.5), pointer="/time/cfl"),
    Case("dt_max zero", edit("/time/dt_max", 0), pointer="/time/dt_max"),
    Case("dt_max above the end time", edit("/time/dt_max", 1), pointer="/time/dt_max", schema=False),
    Case("jitter negative", edit("/jitter", -0.1), pointer="/jitter"),
    Case("jitter above 0.5", edit("/jitter", 0.6), pointer="/jitter"),
    Case("seed negative", edit("/seed", -1), pointer="/seed"),
    Case("seed above 2^53", edit("/seed", 2**60), pointer="/seed"),
    Case("rest_density zero", edit("/physics/rest_density", 0), pointer="/physics/rest_density"),
    Case("rest_density negative", edit("/physics/rest_density", -1000), pointer="/physics/rest_density"),
    Case("viscosity negative", edit("/physics/viscosity", -0.001), pointer="/physics/viscosity"),
    Case("samples zero", edit("/measure/samples", 0), pointer="/measure/samples"),
    Case("samples huge", edit("/measure/samples", 10**6), pointer="/measure/samples"),
    Case("every zero", edit("/measure/every", 0), pointer="/measure/every"),
    Case("snapshot negative", edit("/measure/snapshots", [-0.1]), pointer="/measure/snapshots"),
    Case("snapshot after the end time", edit("/measure/snapshots", [5.0]), pointer="/measure/snapshots", schema=False),
    # --- geometry
    Case("fluid box outside the container", edit("/fluid/0/max", [0.25, 0.75]), pointer="/fluid/0", schema=False),
    Case("fluid box below the container", edit("/fluid/0/min", [0, -0.1]), pointer="/fluid/0", schema=False),
    Case("obstacle outside the container", edit("/obstacles/0/max", [0.6, 0.1]), pointer="/obstacles/0", schema=False),
    Case("inverted fluid box (min > max)", edit("/fluid/0/min", [0.3, 0], "/fluid/0/max", [0.1, 0.25]),
         pointer="/fluid/0/max", schema=False),
    Case("flat fluid box (min == max)", edit("/fluid/0/max", [0.25, 0]), pointer="/fluid/0/max", schema=False),
    Case("inverted container", edit("/container/min", [0.5, 0], "/container/max", [0, 0.5]), pointer="/container/max",
         schema=False),
    Case("inverted obstacle", edit("/obstacles/0/min", [0.45, 0], "/obstacles/0/max", [0.4, 0.1]),
         pointer="/obstacles/0/max", schema=False),
    Case("obstacle covering all the fluid", edit("/obstacles", [{"min": [0, 0], "max": [0.3, 0.3]}]),
         pointer="/obstacles", schema=False),
    Case("obstacle covering all the fluid (check)", edit("/obstacles", [{"min": [0, 0], "max": [0.3, 0.3]}]),
         pointer="/obstacles", schema=False, command="check"),
    # --- vector lengths against the dimension
    Case("container min of 3 in 2D", edit("/container/min", [0, 0, 0]), pointer="/container/min"),
    Case("fluid max of 1 in 2D", edit("/fluid/0/max", [0.25]), pointer="/fluid/0/max"),
    Case("velocity of 3 in 2D", edit("/fluid/0/velocity", [0, 0, 0]), pointer="/fluid/0/velocity"),
    Case("gravity of 3 in 2D", edit("/physics/gravity", [0, -9.81, 0]), pointer="/physics/gravity"),
    Case("empty vector", edit("/obstacles/0/min", []), pointer="/obstacles/0/min"),
    Case("probe of 3 in 2D", edit("/measure/probes", [[0.1, 0.1, 0.1]]), pointer="/measure/probes/0"),
    Case("2D geometry with dimension 3", edit("/dimension", 3), pointer="/container/min"),
    # --- sensors, gauges and their data files (issue 24)
    Case("sensor outside the container", edit("/measure/sensors", [{"name": "s1", "at": [0.6, 0.1]}]),
         pointer="/measure/sensors/0/at", schema=False, expect="inside the container"),
    Case("sensor below the floor", edit("/measure/sensors", [{"name": "s1", "at": [0.1, -0.01]}]),
         pointer="/measure/sensors/0/at", schema=False),
    Case("sensor inside an obstacle", edit("/measure/sensors", [{"name": "s1", "at": [0.42, 0.05]}]),
         pointer="/measure/sensors/0/at", schema=False, expect="inside obstacle 0"),
    Case("sensor of 3 coordinates in 2D", edit("/measure/sensors", [{"name": "s1", "at": [0.1, 0.0, 0.1]}]),
         pointer="/measure/sensors/0/at", schema=False),
    Case("sensor without a name", edit("/measure/sensors", [{"at": [0.1, 0.0]}]), pointer="/measure/sensors/0/name"),
    Case("sensor name with a space", edit("/measure/sensors", [{"name": "s 1", "at": [0.1, 0.0]}]),
         pointer="/measure/sensors/0/name"),
    Case("two sensors of one name", edit("/measure/sensors", [{"name": "s1", "at": [0.1, 0.0]}, {"name": "s1", "at": [0.2, 0.0]}]),
         pointer="/measure/sensors/1/name", schema=False),
    Case("a gauge named like a sensor", edit("/measure/sensors", [{"name": "s1", "at": [0.1, 0.0]}],
                                              "/measure/gauges", [{"name": "s1", "at": [0.2, 0.0]}]),
         pointer="/measure/gauges/0/name", schema=False),
    Case("sensor face off the walls", edit("/measure/sensors", [{"name": "s1", "at": [0.1, 0.1], "size": 0.01}]),
         pointer="/measure/sensors/0/size", schema=False),
    Case("sensor unknown key", edit("/measure/sensors", [{"name": "s1", "at": [0.1, 0.0], "colour": 1}]),
         pointer="/measure/sensors/0/colour"),
    Case("gauge outside the container", edit("/measure/gauges", [{"name": "g1", "at": [-0.1, 0.0]}]),
         pointer="/measure/gauges/0/at", schema=False),
    Case("data file missing", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": "no_such_data.csv", "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/file", schema=False, expect="no such file"),
    Case("data file a directory", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": IMPACT_DATA, "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/file", schema=False, expect="directory"),
    Case("data file with a short row", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "fields.csv"), "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/file", schema=False, expect="line 3: expected 2 comma-separated numbers"),
    Case("data file with a word among the numbers", edit("/measure/gauges", [{"name": "g1", "at": [0.1, 0.0], "data": {
        "file": os.path.join(IMPACT_DATA, "number.csv"), "time": "t", "value": "p"}}]),
         pointer="/measure/gauges/0/data/file", schema=False, expect="line 3: expected finite numbers"),
    Case("data file of a header alone", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "header_only.csv"), "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/file", schema=False, expect="at least two rows"),
    Case("data file without a header", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "no_header.csv"), "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/file", schema=False, expect="got a number"),
    Case("data file whose time falls", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "time_falls.csv"), "time": "t", "value": "p"}}]),
         pointer="/measure/sensors/0/data/time", schema=False, expect="non-decreasing"),
    Case("data column missing", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "good.csv"), "time": "t", "value": "p_star"}}]),
         pointer="/measure/sensors/0/data/value", schema=False, expect="(t, p)"),
    Case("normalised data without reference_length", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "good.csv"), "time": "t", "value": "p", "units": "normalised"}}]),
         pointer="/measure/sensors/0/data/units", schema=False, expect="reference_length"),
    Case("data units unknown", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "good.csv"), "time": "t", "value": "p", "units": "imperial"}}]),
         pointer="/measure/sensors/0/data/units"),
    Case("impact window reversed", edit("/measure/sensors", [{"name": "s1", "at": [0.5, 0.02], "data": {
        "file": os.path.join(IMPACT_DATA, "good.csv"), "time": "t", "value": "p", "impact": [0.2, 0.1]}}]),
         pointer="/measure/sensors/0/data/impact", schema=False),
    Case("reference_length zero", edit("/measure/reference_length", 0), pointer="/measure/reference_length"),
    Case("matrix: a per-scenario solver axis", matrix=medit(scenarios=[{"file": "scenario.json", "axes": {"solver": ["wcsph"]}}]),
         pointer="/scenarios/0/axes/solver", schema=False),
    Case("matrix: a per-scenario axis not an array", matrix=medit(scenarios=[{"file": "scenario.json", "axes": {"spacing": 0.02}}]),
         pointer="/scenarios/0/axes/spacing"),
    Case("matrix: a scenario entry's unknown key", matrix=medit(scenarios=[{"file": "scenario.json", "colour": 1}]),
         pointer="/scenarios/0/colour"),
    Case("matrix: a scenario entry without a file", matrix=medit(scenarios=[{"axes": {"spacing": [0.02]}}]),
         pointer="/scenarios/0/file"),
    # --- solvers
    Case("unknown --solver", None, ["--solver", "sph_magic"], who="--solver", schema=None),
    Case("empty --solver", None, ["--solver", ""], who="--solver", schema=None),
    Case("unknown solver in the solver block", edit("/solver", {"sph_magic": {}}), pointer="/solver/sph_magic",
         schema=False),
    Case("unknown solver after a known one", edit("/solver", {"wcsph": {}, "sph_magic": {}}),
         pointer="/solver/sph_magic", schema=False),
    Case("unknown solver parameter", edit("/solver/wcsph", {"colour": 1}), pointer="/solver/wcsph/colour",
         schema=False),
    Case("solver parameter out of range (gamma)", edit("/solver/wcsph", {"gamma": 0.5}),
         pointer="/solver/wcsph/gamma", schema=False),
    Case("solver parameter zero (c)", edit("/solver/wcsph", {"c": 0}), pointer="/solver/wcsph/c", schema=False),
    Case("solver parameter negative (c)", edit("/solver/wcsph", {"c": -10}), pointer="/solver/wcsph/c", schema=False),
    Case("solver parameter wrong type", edit("/solver/wcsph", {"gamma": "seven"}), pointer="/solver/wcsph/gamma",
         schema=False),
    Case("bad parameter of a solver not run", edit("/solver", {"wcsph": {}, "pcisph": {"colour": 1}}),
         pointer="/solver/pcisph/colour", schema=False, needs="pcisph"),
    Case("pcisph max_iterations zero", edit("/solver", {"pcisph": {"max_iterations": 0}}),
         pointer="/solver/pcisph/max_iterations", schema=False, needs="pcisph"),
    Case("pcisph min_iterations above max_iterations", edit("/solver", {"pcisph": {"min_iterations": 9, "max_iterations": 4}}),
         pointer="/solver/pcisph/min_iterations", schema=False, needs="pcisph"),
    Case("pcisph stop_rule unknown", edit("/solver", {"pcisph": {"stop_rule": "median"}}),
         pointer="/solver/pcisph/stop_rule", schema=False, needs="pcisph"),
    Case("iisph omega zero", edit("/solver", {"iisph": {"omega": 0}}), pointer="/solver/iisph/omega", schema=False,
         needs="iisph"),
    Case("iisph omega above one", edit("/solver", {"iisph": {"omega": 1.5}}), pointer="/solver/iisph/omega",
         schema=False, needs="iisph"),
    Case("iisph max_density_error zero", edit("/solver", {"iisph": {"max_density_error": 0}}),
         pointer="/solver/iisph/max_density_error", schema=False, needs="iisph"),
    Case("dfsph divergence_solve unknown", edit("/solver", {"dfsph": {"divergence_solve": "yes"}}),
         pointer="/solver/dfsph/divergence_solve", schema=False, needs="dfsph"),
    Case("dfsph warm_start above one", edit("/solver", {"dfsph": {"warm_start": 1.5}}),
         pointer="/solver/dfsph/warm_start", schema=False, needs="dfsph"),
    Case("dfsph divergence min above max", edit("/solver", {"dfsph": {"divergence_min_iterations": 5,
                                                                     "divergence_max_iterations": 2}}),
         pointer="/solver/dfsph/divergence_min_iterations", schema=False, needs="dfsph"),
    Case("dfsph max_divergence_error wrong type", edit("/solver", {"dfsph": {"max_divergence_error": "small"}}),
         pointer="/solver/dfsph/max_divergence_error", schema=False, needs="dfsph"),
    Case("time.max_rejections negative", edit("/time/max_rejections", -1), pointer="/time/max_rejections"),
    Case("time.reject_compression zero", edit("/time/reject_compression", 0), pointer="/time/reject_compression"),
    Case("time.adapt unknown", edit("/time/adapt", "always"), pointer="/time/adapt"),
    Case("boundary.pressure unknown", edit("/boundary/pressure", "adami"), pointer="/boundary/pressure"),
    Case("boundary.pressure wrong type", edit("/boundary/pressure", 1), pointer="/boundary/pressure"),
    Case("boundary.slip unknown", edit("/boundary/slip", "partial"), pointer="/boundary/slip"),
    Case("boundary.slip wrong type", edit("/boundary/slip", True), pointer="/boundary/slip"),
    Case("physics.pressure_gradient unknown", edit("/physics/pressure_gradient", "curved"), pointer="/physics/pressure_gradient"),
    Case("physics.pressure_gradient wrong type", edit("/physics/pressure_gradient", 1), pointer="/physics/pressure_gradient"),
    Case("neighbours.skin negative", edit("/neighbours/skin", -0.1), pointer="/neighbours/skin"),
    Case("neighbours.skin above 1", edit("/neighbours/skin", 1.5), pointer="/neighbours/skin"),
    Case("neighbours.skin wrong type", edit("/neighbours/skin", "wide"), pointer="/neighbours/skin"),
    Case("neighbours unknown key", edit("/neighbours/rebuild", 3), pointer="/neighbours/rebuild"),
    Case("time.iterations_low zero", edit("/time/iterations_low", 0), pointer="/time/iterations_low"),
    Case("time.iterations_high below iterations_low", edit("/time/iterations_low", 8, "/time/iterations_high", 4),
         pointer="/time/iterations_high", schema=False),
    Case("pcisph_splash divergence_where unknown", edit("/solver", {"pcisph_splash": {"divergence_where": "some"}}),
         pointer="/solver/pcisph_splash/divergence_where", schema=False, needs="pcisph_splash"),
    Case("pcisph_splash error_term unknown", edit("/solver", {"pcisph_splash": {"error_term": "both"}}),
         pointer="/solver/pcisph_splash/error_term", schema=False, needs="pcisph_splash"),
    Case("pcisph_splash pressure_update unknown", edit("/solver", {"pcisph_splash": {"pressure_update": "add"}}),
         pointer="/solver/pcisph_splash/pressure_update", schema=False, needs="pcisph_splash"),
    Case("--set an unknown solver parameter", None, ["--set", "solver.wcsph.colour=1"], pointer="/solver/wcsph/colour",
         schema=None),
    Case("unknown --solver (check)", None, ["--solver", "sph_magic"], who="--solver", schema=None, command="check"),
    # --- --set
    Case("--set without '='", None, ["--set", "time.end"], who="--set", schema=None),
    Case("--set without a key", None, ["--set", "=0.5"], who="--set", schema=None),
    Case("--set without a value", None, ["--set", "time.end="], who="--set", schema=None),
    Case("--set with an empty path component", None, ["--set", "time..end=1"], who="--set", schema=None),
    Case("--set with a leading dot", None, ["--set", ".end=1"], who="--set", schema=None),
    Case("--set index out of range", None, ["--set", "fluid.3.min=[0,0]"], who="--set", pointer="/fluid/3",
         schema=None),
    Case("--set a key inside a string", None, ["--set", "name.first=x"], who="--set", pointer="/name/first",
         schema=None),
    Case("--set an unknown key", None, ["--set", "colour=1"], pointer="/colour", schema=None),
    Case("--set a wrong type", None, ["--set", "time.end=soon"], pointer="/time/end", schema=None),
    Case("--set a value out of range", None, ["--set", "particles=0"], pointer="/particles", schema=None),
    Case("--set bad syntax (check)", None, ["--set", "time.end"], who="--set", schema=None, command="check"),
    # --- --threads
    Case("--threads 0", None, ["--threads", "0"], who="--threads", schema=None),
    Case("--threads negative", None, ["--threads", "-1"], who="--threads", schema=None),
    Case("--threads huge", None, ["--threads", "100000"], who="--threads", schema=None),
    Case("--threads not a number", None, ["--threads", "two"], who="--threads", schema=None),
    Case("--threads not whole", None, ["--threads", "1.5"], who="--threads", schema=None),
    # --- --out
    Case("--out in an unwritable folder", None, ["--out", "/proc/x/y.json"], who="/proc/x/y.json", schema=None),
    Case("--out is a directory", None, ["--out", "{outdir}"], who="{outdir}", schema=None),
    Case("--out below a regular file", None, ["--out", "{inputs}/scenario.json/y.json"],
         who="{inputs}/scenario.json/y.json", schema=None),
    Case("--out empty", None, ["--out", ""], who="--out", schema=None),
    Case("--out in a folder that cannot be created", None, ["--out", "/proc/self/new/y.json"],
         who="/proc/self/new/y.json", schema=None),
    # --- matrices (sphbench matrix; `check` reads them through the same loader)
    Case("matrix: valid but --shard 0/2", matrix=medit(), args=["--shard", "0/2"], who="--shard", schema=None),
    Case("matrix: --shard 3/2", matrix=medit(), args=["--shard", "3/2"], who="--shard", schema=None),
    Case("matrix: --shard 1/0", matrix=medit(), args=["--shard", "1/0"], who="--shard", schema=None),
    Case("matrix: --shard -1/2", matrix=medit(), args=["--shard", "-1/2"], who="--shard", schema=None),
    Case("matrix: --shard without a slash", matrix=medit(), args=["--shard", "2"], who="--shard", schema=None),
    Case("matrix: --shard not numbers", matrix=medit(), args=["--shard", "a/b"], who="--shard", schema=None),
    Case("matrix: --shard with trailing text", matrix=medit(), args=["--shard", "1/2x"], who="--shard", schema=None),
    Case("matrix: --shard overflowing", matrix=medit(), args=["--shard", "1/99999999999"], who="--shard", schema=None),
    Case("matrix: --shard empty", matrix=medit(), args=["--shard", ""], who="--shard", schema=None),
    Case("matrix: --out-dir unwritable", matrix=medit(), args=["--out-dir", "/proc/self/new"], who="/proc/self/new",
         schema=None),
    Case("matrix: --out-dir is a file", matrix=medit(), args=["--out-dir", "{inputs}/scenario.json"],
         who="{inputs}/scenario.json", schema=None),
    Case("matrix: --out-dir empty", matrix=medit(), args=["--out-dir", ""], who="--out-dir", schema=None),
    Case("matrix: --threads 0", matrix=medit(), args=["--threads", "0"], who="--threads", schema=None),
    Case("matrix: missing file", matrix=medit(), path="{inputs}/no_such_matrix.json", schema=None,
         expect="cannot open"),
    Case("matrix: invalid JSON", matrix='{"schema": "sphbench.matrix/1",\n "name": }', schema=None,
         expect="line 2, column 10"),
    Case("matrix: empty file", matrix="", schema=None, expect="empty"),
    Case("matrix: wrong schema version", matrix=medit(schema="sphbench.matrix/2"), pointer="/schema"),
    Case("matrix: a scenario's schema", matrix=medit(schema="sphbench.scenario/1"), pointer="/schema"),
    Case("matrix: unknown top-level key", matrix=medit(colour=1), pointer="/colour"),
    Case("matrix: unknown key in report", matrix=medit(report={"tables": ["table1"], "colour": 1}),
         pointer="/report/colour"),
    Case("matrix: unknown table in report", matrix=medit(report={"tables": ["table9"]}), pointer="/report/tables",
         schema=False),
    Case("matrix: name missing", matrix=medit(name=DELETE), pointer="/name"),
    Case("matrix: scenarios missing", matrix=medit(scenarios=DELETE), pointer="/scenarios"),
    Case("matrix: scenarios empty", matrix=medit(scenarios=[]), pointer="/scenarios"),
    Case("matrix: scenario path a number", matrix=medit(scenarios=[5]), pointer="/scenarios/0"),
    Case("matrix naming a missing scenario", matrix=medit(scenarios=["scenario.json", "nope.json"]),
         pointer="/scenarios/1", expect="nope.json", schema=False),
    Case("matrix naming a folder as its scenario", matrix=medit(scenarios=["."]), pointer="/scenarios/0",
         expect="directory", schema=False),
    Case("matrix naming the same scenario twice", matrix=medit(scenarios=["scenario.json", "./scenario.json"]),
         pointer="/axes", expect="share the id", schema=False),
    Case("matrix naming a bad scenario", matrix=medit(), scenario=edit("/fluid/0/colour", "blue"),
         who="{inputs}/scenario.json", pointer="/fluid/0/colour", schema=None),
    Case("matrix: axes missing", matrix=medit(axes=DELETE), pointer="/axes"),
    Case("matrix: axes not an object", matrix=medit(axes=["solver"]), pointer="/axes"),
    Case("matrix: an empty axis", matrix=medit(axes={"solver": ["wcsph"], "time.end": []}), pointer="/axes/time.end"),
    Case("matrix: an empty solver axis", matrix=medit(axes={"solver": []}), pointer="/axes/solver"),
    Case("matrix: an axis not a list", matrix=medit(axes={"time.end": 0.01}), pointer="/axes/time.end"),
    Case("matrix: an axis with a value twice", matrix=medit(axes={"time.end": [0.01, 0.01]}), pointer="/axes/time.end",
         schema=False),
    Case("matrix: unknown axis", matrix=medit(axes={"colour": ["red"]}), pointer="/axes/colour", schema=False),
    Case("matrix: unknown solver on the axis", matrix=medit(axes={"solver": ["sph_magic"]}), pointer="/axes/solver",
         schema=False),
    Case("matrix: particles 0 on the axis", matrix=medit(axes={"particles": [0]}), pointer="/axes/particles"),
    Case("matrix: particles above 1e8 on the axis", matrix=medit(axes={"particles": [10**9]}),
         pointer="/axes/particles"),
    Case("matrix: dimension 4 on the axis", matrix=medit(axes={"dimension": [4]}), pointer="/axes/dimension"),
    Case("matrix: no scenario of the axis' dimension", matrix=medit(axes={"dimension": [3]}),
         pointer="/axes/dimension", schema=False),
    Case("matrix: threads 0 on the axis", matrix=medit(axes={"threads": [0]}), pointer="/axes/threads"),
    Case("matrix: repeats 0", matrix=medit(axes={"repeats": 0}), pointer="/axes/repeats"),
    Case("matrix: repeats above 10000", matrix=medit(axes={"repeats": 100000}), pointer="/axes/repeats",
         schema=False),
    Case("matrix: more than 10000 cells", matrix=medit(axes={"time.end": [0.001 * k for k in range(1, 101)],
                                                             "particles": list(range(100, 201)), "repeats": 2}),
         pointer="/axes", expect="at most 10000 cells", schema=False),
    Case("matrix: a parameter out of range on an axis", matrix=medit(axes={"time.end": [0.01, -1]}),
         who="{inputs}/scenario.json", pointer="/time/end", schema=None),
    Case("matrix: an unknown solver parameter on an axis", matrix=medit(axes={"solver.wcsph.colour": [1]}),
         who="{inputs}/scenario.json", pointer="/solver/wcsph/colour", schema=None),
    Case("matrix: a vector of the wrong length on an axis", matrix=medit(axes={"physics.gravity": [[0, -9.81, 0]]}),
         who="{inputs}/scenario.json", pointer="/physics/gravity", schema=None),
    Case("matrix: an unknown scenario key on an axis", matrix=medit(axes={"physics.colour": ["red"]}),
         who="{inputs}/scenario.json", pointer="/physics/colour", schema=None),
    Case("matrix: unknown axis (check)", matrix=medit(axes={"colour": ["red"]}), pointer="/axes/colour",
         schema=False, command="check"),
    Case("matrix: missing scenario (check)", matrix=medit(scenarios=["nope.json"]), pointer="/scenarios/0",
         schema=False, command="check"),
    # --- the command line
    Case("run without a scenario", None, [], who=None, schema=None, path=""),
    Case("unknown option", None, ["--bogus"], who="--bogus", schema=None),
    Case("--solver without a value", None, ["--solver"], who="--solver", schema=None),
    Case("two scenarios", None, ["{inputs}/scenario.json"], who=None, schema=None),
    # --- check: the same file errors through the other reader
    Case("missing file (check)", path="{inputs}/no_such_file.json", schema=None, command="check"),
    Case("a directory (check)", path="{inputs}", schema=None, command="check"),
    Case("empty file (check)", "", schema=None, command="check"),
    Case("invalid JSON (check)", '{\n  "schema": "sphbench.scenario/1",\n  "name": ]\n}', schema=None,
         command="check", expect="line 3, column 11"),
    Case("wrong version (check)", edit("/schema", "sphbench.scenario/2"), pointer="/schema", command="check"),
    Case("unknown nested key (check)", edit("/fluid/0/colour", "blue"), pointer="/fluid/0/colour", command="check"),
    Case("fluid outside the container (check)", edit("/fluid/0/max", [0.25, 0.75]), pointer="/fluid/0",
         schema=False, command="check"),
    Case("unknown solver parameter (check)", edit("/solver/wcsph", {"colour": 1}), pointer="/solver/wcsph/colour",
         schema=False, command="check"),
]

# Valid variations of BASE: the program must accept each (check exits 0) and so must the schema.
VALID_VARIANTS = [
    ("base", edit()),
    ("particles instead of spacing", edit("/spacing", DELETE, "/particles", 100)),
    ("minimal keys", lambda d: {k: d[k] for k in ("schema", "name", "dimension", "container", "fluid", "spacing")}
     | {"time": {"end": 0.01}}),
    ("no obstacles, empty obstacles", edit("/obstacles", [])),
    ("fixed dt", edit("/time/dt", 0.001)),
    ("dimension as 2.0", edit("/dimension", 2.0)),
    ("wendland kernel, jitter and seed", edit("/physics/kernel", "wendland_c2", "/jitter", 0.5, "/seed", 2**53)),
    ("fluid moving, no velocity key", edit("/fluid/0/velocity", DELETE, "/fluid", [
        {"min": [0, 0], "max": [0.1, 0.1]}, {"min": [0.2, 0.2], "max": [0.3, 0.3], "velocity": [1, -1]}])),
    ("no measure, no physics", edit("/measure", DELETE, "/physics", DELETE)),
    ("wcsph parameters", edit("/solver/wcsph", {"c": 20, "gamma": 7})),
    ("3D", lambda d: edit("/dimension", 3, "/container", {"min": [0, 0, 0], "max": [0.5, 0.5, 0.2]},
                          "/obstacles", [], "/fluid", [{"min": [0, 0, 0], "max": [0.2, 0.2, 0.1]}],
                          "/spacing", 0.05, "/physics/gravity", [0, -9.81, 0],
                          "/measure/probes", [[0.1, 0.05, 0.05]])(d)),
]

TIMING_SUMMARY_KEYS = ("wall_s", "fps", "realtime_factor", "phase_seconds")


def strip_timing(result):
    """The result without the fields that may differ from run to run: the context block, the
    summary's wall_s, fps, realtime_factor and phase_seconds, each window's fps and the series'
    step_wall_s. Everything else must be identical for any thread count (DESIGN section 5)."""
    r = copy.deepcopy(result)
    del r["context"]
    for k in TIMING_SUMMARY_KEYS:
        del r["summary"][k]
    for w in r["samples"]:
        del w["fps"]
    del r["series"]["step_wall_s"]
    return r


def first_difference(a, b, path=""):
    if type(a) is not type(b):
        return f"{path or '/'}: {a!r} != {b!r}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}/{k}: only in {'second' if k not in a else 'first'}"
            d = first_difference(a[k], b[k], f"{path}/{k}")
            if d:
                return d
    elif isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}/{k}")
            if d:
                return d
    elif a != b:
        return f"{path}: {a!r} != {b!r}"
    return None


def split_vtp(path):
    """A .vtp snapshot (VTK XML PolyData, raw appended data) as (root, blocks, data, start): the
    XML parsed by ElementTree with the raw bytes taken out, the appended blocks as (offset, byte
    count) walked from the '_' marker to the closing tag, the file's bytes, and the position of
    the byte after '_' (where offsets count from)."""
    with open(path, "rb") as f:
        data = f.read()
    marker = b'<AppendedData encoding="raw">\n_'
    start = data.index(marker) + len(marker)
    end = data.rindex(b"\n  </AppendedData>")
    blocks, pos = [], start
    while pos < end:
        (count,) = struct.unpack_from("<Q", data, pos)
        blocks.append((pos - start, count))
        pos += 8 + count
    if pos != end:
        raise ValueError(f"{path}: appended blocks overrun the closing tag ({pos} != {end})")
    return ET.fromstring(data[:start - 1] + data[end:]), blocks, data, start


def read_pvd(path):
    """The (timestep, file) of each DataSet of a ParaView collection, parsed by ElementTree."""
    root = ET.parse(path).getroot()
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ValueError(f"{path}: not a VTK collection")
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


class SphbenchTestCase(unittest.TestCase):
    def setUp(self):
        if not SPHBENCH or not os.access(SPHBENCH, os.X_OK):
            self.fail(f"SPHBENCH must name the sphbench binary, got {SPHBENCH!r}")
        self.tmp = tempfile.mkdtemp(prefix="sphbench_test_cli_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def fresh(self, name):
        path = os.path.join(self.tmp, name)
        os.makedirs(path)
        return path

    def write_scenario(self, folder, doc, name="scenario.json"):
        path = os.path.join(folder, name)
        with open(path, "w", encoding="utf-8") as f:
            f.write(doc if isinstance(doc, str) else json.dumps(doc, indent=1))
        return path


class TestBadInput(SphbenchTestCase):
    @classmethod
    def setUpClass(cls):
        cls.scenario_schema = load_schema("scenario")
        cls.matrix_schema = load_schema("matrix")
        listing = subprocess.run([SPHBENCH, "list"], capture_output=True, text=True, timeout=TIMEOUT).stdout
        cls.solvers = set(re.findall(r"^  (\w+): ", listing, re.M))

    def test_bad_input_table(self):
        for k, case in enumerate(BAD_INPUT):
            with self.subTest(case=case.name):
                if case.needs and case.needs not in self.solvers:
                    self.skipTest(f"solver {case.needs} is not registered")
                self.run_case(k, case)

    def run_case(self, k, case):
        inputs, outdir, cwd = self.fresh(f"{k}/inputs"), self.fresh(f"{k}/out"), self.fresh(f"{k}/cwd")
        fill = lambda s: s.replace("{inputs}", inputs).replace("{outdir}", outdir)  # noqa: E731
        doc = case.scenario if isinstance(case.scenario, str) else (
            case.scenario(copy.deepcopy(BASE)) if case.scenario else copy.deepcopy(BASE))
        scenario = self.write_scenario(inputs, doc)
        inputs_listing = ["scenario.json"]
        if case.matrix is not None:
            doc = case.matrix if isinstance(case.matrix, str) else case.matrix(copy.deepcopy(MATRIX))
            matrix = self.write_scenario(inputs, doc, "matrix.json")
            inputs_listing = ["matrix.json", "scenario.json"]
        path = fill(case.path) if case.path is not None else matrix if case.matrix is not None else scenario
        args = [case.command] + ([path] if path else [])
        if case.command == "run" and "--out" not in case.args:
            args += ["--out", os.path.join(outdir, "result.json")]
        if case.command == "matrix" and "--out-dir" not in case.args:
            args += ["--out-dir", os.path.join(outdir, "m"), "--quiet"]
        args += [fill(a) for a in case.args]  # last, so that an option missing its value is last
        user = None
        if case.unreadable:
            os.chmod(scenario, 0)
            if os.geteuid() == 0:  # root reads any file: run as nobody, who may use the folders
                user = 65534
                for folder in (self.tmp, os.path.dirname(inputs), inputs):
                    os.chmod(folder, 0o755)
                for folder in (outdir, cwd):
                    os.chmod(folder, 0o777)
        proc = sphbench(args, cwd, user=user)
        shown = f"sphbench {' '.join(args)}\n  exit {proc.returncode}\n  stderr: {proc.stderr!r}"

        self.assertEqual(proc.returncode, 2, f"expected exit status 2\n{shown}")
        self.assertTrue(proc.stderr.endswith("\n") and proc.stderr.count("\n") == 1,
                        f"expected exactly one line on stderr\n{shown}")
        if case.who is not None:
            who = path if case.who == "FILE" else fill(case.who)
            expected = f"{who}: {case.pointer}:" if case.pointer else f"{who}"
            self.assertIn(expected, proc.stderr, f"expected stderr to name {expected!r}\n{shown}")
        if case.expect:
            self.assertIn(case.expect, proc.stderr, shown)
        self.assertEqual(os.listdir(outdir), [], f"expected no output file\n{shown}")
        self.assertEqual(os.listdir(cwd), [], f"expected nothing written in the working folder\n{shown}")
        self.assertEqual(sorted(os.listdir(inputs)), inputs_listing, f"expected nothing beside the input\n{shown}")

        # The scenario schema agrees with the program where it can express the rule: it rejects
        # the file when case.schema is True and accepts it otherwise (cross-field and registry
        # checks, or a bad command line around a valid file). Text that is not JSON is skipped.
        if isinstance(doc, str):
            try:
                doc = json.loads(doc, parse_constant=validate._reject_constant)
            except (ValueError, RecursionError):
                return
        kind = "matrix" if case.matrix is not None else "scenario"
        errors = list((self.matrix_schema if case.matrix is not None else self.scenario_schema).iter_errors(doc))
        if case.schema:
            self.assertTrue(errors, f"schemas/{kind}.schema.json accepts what sphbench rejects\n{shown}")
        else:
            self.assertFalse(errors, f"schemas/{kind}.schema.json rejects a file sphbench only rejects for "
                                     f"another reason: {[e.message for e in errors[:2]]}\n{shown}")


class TestValidScenarios(SphbenchTestCase):
    def test_bundled_scenarios_pass_check_and_schema(self):
        files = sorted(glob.glob(os.path.join(SCENARIOS, "*.json")))
        self.assertTrue(files, "no bundled scenarios found")
        schema = load_schema("scenario")
        cwd = self.fresh("cwd")
        for f in files:
            with self.subTest(scenario=os.path.basename(f)):
                proc = sphbench(["check", f], cwd)
                self.assertEqual(proc.returncode, 0, proc.stderr)
                self.assertIn("valid sphbench.scenario/1", proc.stdout)
                with open(f, encoding="utf-8") as fh:
                    self.assertFalse(list(schema.iter_errors(json.load(fh))), f)
        self.assertEqual(os.listdir(cwd), [])

    def test_bundled_matrices_match_schema(self):
        schema = load_schema("matrix")
        for f in sorted(glob.glob(os.path.join(SCENARIOS, "matrices", "*.json"))):
            with self.subTest(matrix=os.path.basename(f)), open(f, encoding="utf-8") as fh:
                errors = [e.message for e in schema.iter_errors(json.load(fh))]
                self.assertFalse(errors, f)

    def test_valid_variants_accepted_by_program_and_schema(self):
        schema = load_schema("scenario")
        for name, change in VALID_VARIANTS:
            with self.subTest(variant=name):
                doc = change(copy.deepcopy(BASE))
                folder = self.fresh(re.sub(r"\W+", "_", name))
                path = self.write_scenario(folder, doc)
                proc = sphbench(["check", path], folder)
                self.assertEqual(proc.returncode, 0, proc.stderr)
                self.assertEqual(proc.stderr, "")
                errors = [f"{validate.pointer(e.absolute_path)}: {e.message}" for e in schema.iter_errors(doc)]
                self.assertFalse(errors, f"schema rejects a scenario sphbench accepts: {errors}")

    def test_help_of_each_subcommand(self):
        cwd = self.fresh("cwd")
        for args in (["--help"], ["run", "--help"], ["list", "--help"], ["check", "--help"]):
            with self.subTest(args=args):
                proc = sphbench(args, cwd)
                self.assertEqual(proc.returncode, 0, proc.stderr)
                self.assertIn("Usage", proc.stdout)
        proc = sphbench(["list"], cwd)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("wcsph", proc.stdout)
        self.assertEqual(os.listdir(cwd), [])


class TestRuns(SphbenchTestCase):
    @classmethod
    def setUpClass(cls):
        cls.result_schema = load_schema("result")

    def run_ok(self, args, out):
        proc = sphbench(["run"] + args + ["--out", out, "--quiet"], self.tmp)
        self.assertEqual(proc.returncode, 0, f"sphbench run {' '.join(args)}\nstderr: {proc.stderr}")
        self.assertEqual(proc.stderr, "", "--quiet run wrote to stderr")
        self.assertIn(f"result: {out}", proc.stdout)
        with open(out, encoding="utf-8") as f:
            result = json.load(f)
        errors = [f"{validate.pointer(e.absolute_path)}: {e.message}" for e in self.result_schema.iter_errors(result)]
        self.assertFalse(errors, f"result does not match schemas/result.schema.json: {errors[:5]}")
        return result

    def test_short_run_writes_a_valid_result_and_a_snapshot(self):
        out = os.path.join(self.tmp, "nested", "folder", "hydro.json")
        result = self.run_ok([os.path.join(SCENARIOS, "hydrostatic_2d.json"), "--set", "time.end=0.02",
                              "--set", "measure.snapshots=[0.01]"], out)
        self.assertEqual(result["status"], "ok")
        self.assertEqual(result["run"]["scenario"]["name"], "hydrostatic_2d")
        self.assertEqual(result["run"]["solver"], "wcsph")
        self.assertGreater(result["summary"]["steps"], 0)
        # The run ends exactly at time.end, the snapshot exactly at its time.
        self.assertEqual(result["summary"]["sim_time"], 0.02)
        self.assertEqual(len(result["samples"]), 9)
        self.assertEqual(len(result["snapshots"]), 1)
        self.assertEqual(result["snapshots"][0]["sim_time"], 0.01)
        self.check_vtp(result, out, result["snapshots"][0])
        self.assertEqual(read_pvd(os.path.join(self.tmp, "nested", "folder", "hydro.pvd")),
                         [(0.01, result["snapshots"][0]["file"])])
        # Atomic writes leave no temporary files behind.
        leftovers = [p for p in glob.glob(os.path.join(self.tmp, "nested", "**"), recursive=True) if ".tmp" in p]
        self.assertEqual(leftovers, [])
        self.assertEqual(sorted(os.listdir(self.tmp)), ["nested"], "wrote outside --out's folder")
        # scripts/validate.py agrees.
        proc = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "scripts", "validate.py"), out],
                              capture_output=True, text=True, timeout=TIMEOUT)
        self.assertEqual(proc.returncode, 0, proc.stdout + proc.stderr)
        self.assertEqual(proc.stdout, f"{out}: ok (sphbench.result/1)\n")

    def check_vtp(self, result, out, entry):
        """The snapshot is well-formed VTK XML PolyData whose appended blocks match its header."""
        path = os.path.join(os.path.dirname(out), entry["file"])
        self.assertTrue(path.endswith(".vtp") and os.path.isfile(path), f"snapshot {path} not written")
        root, blocks, data, start = split_vtp(path)
        self.assertEqual((root.tag, root.get("type"), root.get("byte_order"), root.get("header_type")),
                         ("VTKFile", "PolyData", "LittleEndian", "UInt64"))
        n = result["run"]["fluid_particles"]
        piece = root.find("PolyData/Piece")
        self.assertEqual((int(piece.get("NumberOfPoints")), int(piece.get("NumberOfVerts"))), (n, n))
        # The time is the dataset's field data (PolyData's, where VTK's reader looks; not the Piece's).
        self.assertEqual(float(root.find("PolyData/FieldData/DataArray[@Name='TimeValue']").text), entry["sim_time"])
        size = {"Float32": 4, "Float64": 8, "Int64": 8}
        real = "Float64" if result["context"]["real"] == "double" else "Float32"
        appended = [a for a in piece.iter("DataArray") if a.get("format") == "appended"]
        names = [a.get("Name") for a in appended]
        self.assertEqual(names, [None, "connectivity", "offsets", "velocity", "density", "pressure", "id"])
        self.assertEqual([int(a.get("offset")) for a in appended], [o for o, _ in blocks])
        for a, (offset, count) in zip(appended, blocks):
            self.assertEqual(a.get("type"), "Int64" if a.get("Name") in ("connectivity", "offsets", "id") else real)
            self.assertEqual(count, n * int(a.get("NumberOfComponents", "1")) * size[a.get("type")], a.get("Name"))
        # The densities are those of water near rest; the points lie in the container.
        density = appended[4]
        fmt = "<%d%s" % (n, "d" if real == "Float64" else "f")
        rho = struct.unpack_from(fmt, data, start + int(density.get("offset")) + 8)
        rest = result["run"]["physics"]["rest_density"]
        self.assertTrue(all(0.5 * rest < r < 1.5 * rest for r in rho), (min(rho), max(rho)))
        xyz = struct.unpack_from("<%d%s" % (3 * n, fmt[-1]), data, start + int(appended[0].get("offset")) + 8)
        lo, hi = result["run"]["container"]["min"], result["run"]["container"]["max"]
        h = result["run"]["support_radius"]
        for d in range(len(lo)):
            self.assertTrue(all(lo[d] - h <= x <= hi[d] + h for x in xyz[d::3]), d)
        if vtkXMLPolyDataReader is not None:
            reader = vtkXMLPolyDataReader()
            reader.SetFileName(path)
            reader.Update()
            pd = reader.GetOutput()
            self.assertEqual((pd.GetNumberOfPoints(), pd.GetNumberOfVerts()), (n, n), "VTK reads another count")
            self.assertEqual(vtk_to_numpy(pd.GetFieldData().GetArray("TimeValue"))[0], entry["sim_time"])
            self.assertEqual(vtk_to_numpy(pd.GetPointData().GetArray("density")).tolist(), list(rho))
            self.assertEqual(vtk_to_numpy(pd.GetPoints().GetData()).ravel().tolist(), list(xyz))
            self.assertEqual(sorted(vtk_to_numpy(pd.GetPointData().GetArray("id")).tolist()), list(range(n)))

    def test_run_ends_at_time_end_and_progress_ends_at_zero_left(self):
        # CFL and fixed steps, time.end not a multiple of the step, snapshots between steps.
        for dt in ("cfl", "0.0007"):
            with self.subTest(dt=dt):
                out = os.path.join(self.tmp, f"stops-{dt}.json")
                args = ["run", os.path.join(SCENARIOS, "dam_break_2d.json"), "--set", "particles=400",
                        "--set", f"time.dt={dt}", "--set", "time.end=0.01234", "--set",
                        "measure.snapshots=[0.00333, 0.005, 0.01234]", "--out", out]
                proc = sphbench(args, self.tmp)  # not --quiet: progress lines on stderr
                self.assertEqual(proc.returncode, 0, proc.stderr)
                with open(out, encoding="utf-8") as f:
                    result = json.load(f)
                self.assertEqual(result["summary"]["sim_time"], 0.01234)
                self.assertEqual([(e["time"], e["sim_time"]) for e in result["snapshots"]],
                                 [(0.00333, 0.00333), (0.005, 0.005), (0.01234, 0.01234)])
                for e in result["snapshots"]:
                    self.check_vtp(result, out, e)
                self.assertEqual(read_pvd(out[:-len(".json")] + ".pvd"),
                                 [(e["sim_time"], e["file"]) for e in result["snapshots"]])
                lines = proc.stderr.strip().splitlines()
                self.assertTrue(lines, "no progress line")
                self.assertRegex(lines[-1], r" t = 0\.012 / 0\.012 s, step \d+, [0-9.]+ fps, 0 s left")
                self.assertNotIn("-0", proc.stderr, "a negative time left")

    def test_diverged_run_is_a_valid_result(self):
        out = os.path.join(self.tmp, "diverged.json")
        # A far too low speed of sound with a large fixed step: the water collapses.
        result = self.run_ok([os.path.join(SCENARIOS, "hydrostatic_2d.json"), "--set", "solver.wcsph.c=0.5",
                              "--set", "time.dt=0.004", "--set", "time.end=0.5"], out)
        self.assertEqual(result["status"], "diverged")
        self.assertTrue(result["reason"])
        self.assertGreaterEqual(result["failed_at"], 0)

    def test_threads_do_not_change_the_numbers(self):
        base = [os.path.join(SCENARIOS, "dam_break_2d.json"), "--set", "particles=800", "--set", "time.end=0.03",
                "--set", "measure.snapshots=[]", "--set", "measure.every=1"]
        listing = sphbench(["list"], self.tmp).stdout
        # Every registered solver (the stability matrix runs one thread a cell on this promise).
        solvers = re.findall(r"^  ([a-z0-9_]+): ", listing.split("bundled scenarios")[0], re.M)
        self.assertGreaterEqual(len(solvers), 5, listing)
        for solver in solvers:
            with self.subTest(solver=solver):
                r1 = self.run_ok(base + ["--solver", solver, "--threads", "1"], os.path.join(self.tmp, f"{solver}-1.json"))
                r2 = self.run_ok(base + ["--solver", solver, "--threads", "2"], os.path.join(self.tmp, f"{solver}-2.json"))
                self.assertEqual(r1["context"]["threads"], 1)
                self.assertEqual(r2["context"]["threads"], 2)
                self.assertGreater(r1["summary"]["steps"], 0)
                diff = first_difference(strip_timing(r1), strip_timing(r2))
                self.assertIsNone(diff, f"{solver}: --threads 1 and --threads 2 differ at {diff}")

    def test_strip_timing_removes_exactly_the_timing_fields(self):
        doc = {"schema": "s", "context": {"threads": 1}, "run": {"x": 1}, "status": "ok",
               "summary": {"steps": 3, "wall_s": 1, "fps": 2, "realtime_factor": 3, "phase_seconds": {}, "dt_avg": 4},
               "samples": [{"window": 1, "fps": 5, "steps": 3}], "series": {"t": [0], "step_wall_s": [1]},
               "snapshots": []}
        self.assertEqual(strip_timing(doc), {"schema": "s", "run": {"x": 1}, "status": "ok",
                                             "summary": {"steps": 3, "dt_avg": 4},
                                             "samples": [{"window": 1, "steps": 3}], "series": {"t": [0]},
                                             "snapshots": []})


class TestValidateScript(SphbenchTestCase):
    def test_validate_reports_each_file(self):
        good = self.write_scenario(self.tmp, BASE, "good.json")
        bad = self.write_scenario(self.tmp, edit("/physics/foo", 1)(copy.deepcopy(BASE)), "bad.json")
        v2 = self.write_scenario(self.tmp, edit("/schema", "sphbench.scenario/2")(copy.deepcopy(BASE)), "v2.json")
        nan = self.write_scenario(self.tmp, '{"schema": "sphbench.scenario/1", "jitter": NaN}', "nan.json")
        proc = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "scripts", "validate.py"), good, bad, v2, nan],
                              capture_output=True, text=True, timeout=TIMEOUT)
        self.assertEqual(proc.returncode, 1, proc.stdout + proc.stderr)
        lines = proc.stdout.splitlines()
        self.assertEqual(len(lines), 4, proc.stdout)
        self.assertEqual(lines[0], f"{good}: ok (sphbench.scenario/1)")
        self.assertTrue(lines[1].startswith(f"{bad}: FAIL: /physics"), lines[1])
        self.assertTrue(lines[2].startswith(f"{v2}: FAIL: /schema"), lines[2])
        self.assertTrue(lines[3].startswith(f"{nan}: FAIL: invalid JSON"), lines[3])


if __name__ == "__main__":
    unittest.main(verbosity=2)

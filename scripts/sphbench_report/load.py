"""Loading and grouping results: result folders, their cells, solver variants and configurations."""
import json
import math
import os
import sys

RESULT_SCHEMA = "sphbench.result/1"
INDEX_SCHEMA = "sphbench.matrix_index/1"
INDEX_FILE = "matrix.json"

# Report items a matrix can ask for (its "report" block).
TABLES = ("table1", "table2", "solvers", "work_precision", "stability")
PLOTS = ("figure3", "figure4", "snapshots", "ablation", "work_precision", "stability")

# Parameters of pcisph_splash that make a variant rather than a configuration.
VARIANT_PARAMETERS = ("error_term", "pressure_update", "divergence_where")
# Cell parameters that are not part of a cell's configuration (they tell repeats apart).
REPEAT_PARAMETERS = ("repeat", "repeats", "seed")


class InputError(Exception):
    """Bad input: main prints it as one line and exits with status 2."""


def warn(message):
    """A warning line on standard error, prefixed with the program's name."""
    print(f"{os.path.basename(sys.argv[0]) or 'report.py'}: warning: {message}", file=sys.stderr)


def load_json(path):
    """The JSON document of a file; InputError when it cannot be read or parsed."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    except (ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid JSON: {e}")


def schema_of(doc):
    """The document's schema string, None when it has none."""
    return doc.get("schema") if isinstance(doc, dict) else None


class Cell:
    """One cell of a matrix: its index entry and, when it ran, its result."""

    def __init__(self, folder, entry, result, path):
        self.folder = folder
        self.entry = entry
        self.result = result  # None when the cell has no result file
        self.path = path  # the result file
        run = (result or {}).get("run") or {}
        self.id = str(entry.get("id"))
        self.index = entry.get("index", 0)
        self.scenario = str(((run.get("scenario") or {}).get("name")) or entry.get("scenario") or "?")
        self.solver = str(run.get("solver") or entry.get("solver") or "?")
        self.dimension = run.get("dimension", entry.get("dimension"))
        self.repeat = entry.get("repeat")
        self.seed = run.get("seed", entry.get("seed"))
        context = (result or {}).get("context") or {}
        self.threads = entry.get("threads", context.get("threads"))
        self.parameters = dict(entry.get("parameters") or {})
        # What the run's own checks found (sphbench.result/1 `warnings`; absent before they existed).
        self.warnings = list((result or {}).get("warnings") or entry.get("warnings") or [])
        if result is not None:
            self.status = str(result.get("status", "?"))
            self.reason = result.get("reason", "")
        else:
            self.status = "missing" if entry.get("status") in (None, "ok", "diverged", "missing") else str(entry.get("status"))
            self.reason = entry.get("reason", "") or ("no result file" if self.status == "missing" else "")
        # Resolved solver parameters: the result's, else the matrix axes for this solver.
        self.solver_parameters = dict(run.get("parameters") or {})
        prefix = "solver." + self.solver + "."
        for k, v in self.parameters.items():
            if k.startswith(prefix):
                self.solver_parameters.setdefault(k[len(prefix):], v)
        self.variant = variant_of(self.solver, self.solver_parameters)
        self.config = config_of(self)
        self.fluid_particles = run.get("fluid_particles")

    @property
    def ok(self):
        return self.status == "ok" and self.result is not None

    def summary(self, key):
        return number((self.result or {}).get("summary", {}).get(key))

    def samples(self):
        s = (self.result or {}).get("samples")
        return s if isinstance(s, list) else []

    def particles(self):
        """The cell's particle count: the matrix's particles axis, else the fluid count."""
        p = self.parameters.get("particles")
        return p if isinstance(p, (int, float)) else self.fluid_particles


def number(v):
    """v as a float when it is a finite number, else None (null, missing, text)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def variant_of(solver, params):
    """'classic', 'improved' or None (any other solver or pcisph_splash setting)."""
    if solver == "pcisph":
        return "classic"
    if (solver == "pcisph_splash" and params.get("error_term", "max") == "max"
            and params.get("pressure_update", "accumulate") == "accumulate"):
        return "improved"
    return None


def variant_label(cell):
    if cell.solver == "pcisph":
        return "pcisph (classic)"
    if cell.solver == "pcisph_splash":
        term = cell.solver_parameters.get("error_term", "max")
        text = f"pcisph_splash {term}"
        update = cell.solver_parameters.get("pressure_update", "accumulate")
        if update != "accumulate":
            text += f", {update}"
        if cell.variant == "improved":
            text += " (improved)"
        return text
    return cell.solver


def config_of(cell):
    """What a cell shares with its repeats and with the other solvers of its table row: the
    scenario, the thread count and every axis value except the solver, the variant parameters
    and the repeat. A solver parameter `solver.<s>.<p>` of the cell's own solver counts as
    `solver.*.<p>`, so that e.g. a tolerance axis set for both PCISPH solvers pairs them."""
    items = {}
    prefix = "solver." + cell.solver + "."
    for k, v in cell.parameters.items():
        if k in ("solver",) + REPEAT_PARAMETERS:
            continue
        if k.startswith("solver."):
            if k.startswith("solver.*."):  # applies to the cell's solver (the matrix leaves it out otherwise)
                p = k[len("solver.*."):]
            elif not k.startswith(prefix):
                continue
            else:
                p = k[len(prefix):]
            if p in VARIANT_PARAMETERS:
                continue
            k = "solver.*." + p
        items[k] = v
    if "threads" not in items and cell.threads is not None:
        items["threads"] = cell.threads
    return (cell.scenario, tuple(sorted((k, json.dumps(v, sort_keys=True)) for k, v in items.items())))


class Folder:
    def __init__(self, path, index, cells):
        self.path = path
        self.index = index  # the matrix index, or None for a folder of plain results
        self.cells = cells
        report = (index or {}).get("report")
        self.report = None
        if isinstance(report, dict):
            names = [n for key in ("tables", "plots") for n in (report.get(key) or []) if isinstance(n, str)]
            for n in names:
                if n not in TABLES + PLOTS:
                    warn(f"{os.path.join(path, INDEX_FILE)}: unknown report item '{n}' ignored")
            self.report = set(names)

    def wants(self, item):
        return self.report is None or item in self.report

    def name(self):
        return str((self.index or {}).get("name") or os.path.basename(os.path.normpath(self.path)))


def require_schema(doc, expected, path, what, other_version):
    """InputError unless the document's schema is `expected`: other_version(schema) for another
    version of the same kind of file, else that the file at `path` is not a `what`."""
    schema = schema_of(doc)
    if schema == expected:
        return
    if isinstance(schema, str) and schema.startswith(expected.split("/")[0] + "/"):
        raise InputError(other_version(schema))
    raise InputError(f"{path}: not a {what}: schema {json.dumps(schema)}, expected \"{expected}\"")


def read_result(path, folder):
    doc = load_json(path)
    require_schema(doc, RESULT_SCHEMA, path, "sphbench result",
                   lambda schema: f"{folder} has results of schema {schema}, this report reads {RESULT_SCHEMA} "
                                  f"({path})")
    for key, kind, name in (("status", str, "a string"), ("run", dict, "an object"), ("summary", dict, "an object"),
                            ("samples", list, "an array")):
        if not isinstance(doc.get(key), kind):
            raise InputError(f"{path}: /{key}: expected {name}")
    for key, kind, name in (("context", dict, "an object"), ("series", dict, "an object"),
                            ("snapshots", list, "an array")):
        if key in doc and not isinstance(doc[key], kind):
            raise InputError(f"{path}: /{key}: expected {name}")
    return doc


def load_folder(path):
    """Reads one result folder; raises InputError on anything a report cannot use."""
    if not os.path.isdir(path):
        raise InputError(f"{path}: no such folder")
    index_path = os.path.join(path, INDEX_FILE)
    if os.path.isfile(index_path):
        index = load_json(index_path)
        require_schema(index, INDEX_SCHEMA, index_path, "matrix index",
                       lambda schema: f"{path} has a matrix index of schema {schema}, this report reads {INDEX_SCHEMA}")
        entries = index.get("cells")
        if not isinstance(entries, list):
            raise InputError(f"{index_path}: /cells: expected an array of cells")
        cells, lost = [], []
        for k, e in enumerate(entries):
            if not isinstance(e, dict) or not isinstance(e.get("id"), str):
                raise InputError(f"{index_path}: /cells/{k}: expected an object with a string id")
            file = e.get("file") if isinstance(e.get("file"), str) else e["id"] + ".json"
            rpath = os.path.join(path, file)
            result = read_result(rpath, path) if os.path.isfile(rpath) else None
            if result is None and e.get("status") in ("ok", "diverged"):
                lost.append(file)
            cells.append(Cell(path, e, result, rpath))
        if not any(c.result is not None for c in cells):
            raise InputError(f"no results in {path} ({INDEX_FILE} lists {len(cells)} cells, none has a result file)")
        if lost:
            warn(f"{path}: {len(lost)} cells that {INDEX_FILE} lists as finished have no result file "
                 f"({lost[0]}{', ...' if len(lost) > 1 else ''}); they count as missing")
        return Folder(path, index, cells)
    # No index: every result file in the folder is a cell of its own.
    cells = []
    for name in sorted(os.listdir(path)):
        full = os.path.join(path, name)
        if not name.endswith(".json") or not os.path.isfile(full):
            continue
        doc = load_json(full)
        schema = schema_of(doc)
        if not (isinstance(schema, str) and schema.startswith("sphbench.result/")):
            continue
        doc = read_result(full, path)
        run = doc.get("run") or {}
        solver = str(run.get("solver", "?"))
        params = {"solver": solver}
        for k, v in (run.get("parameters") or {}).items():
            if k in VARIANT_PARAMETERS:
                params["solver." + solver + "." + k] = v
        entry = {"id": name[:-5], "index": len(cells), "solver": solver, "parameters": params,
                 "file": name, "status": doc.get("status")}
        cells.append(Cell(path, entry, doc, full))
    if not cells:
        raise InputError(f"no results in {path} (no {INDEX_FILE} and no {RESULT_SCHEMA} files)")
    return Folder(path, None, cells)


def load_folders(paths):
    """Reads every folder. A cell id found in several folders is taken once: from the first
    folder that has its result (shards of one matrix list each other's cells as missing)."""
    folders = [load_folder(p) for p in paths]
    chosen, twice = {}, []
    for f in folders:
        for c in f.cells:
            first = chosen.get(c.id)
            if first is None or (first.result is None and c.result is not None):
                chosen[c.id] = c
            elif c.result is not None:
                twice.append((c.id, first.folder, c.folder))
    if twice:
        cid, a, b = twice[0]
        warn(f"{len(twice)} cells have results in two folders (e.g. {cid} in {a} and {b}); "
             "each is taken from the first folder given")
    order = 0
    for f in folders:
        f.cells = [c for c in f.cells if chosen[c.id] is c]
        for c in sorted(f.cells, key=lambda c: c.index if isinstance(c.index, int) else 0):
            c.order = order  # the order of the cells in tables and figures: folder, then index
            order += 1
    return folders


def config_label(config, varying):
    """The scenario and the configuration values that vary between its groups."""
    scenario, items = config
    keys = varying.get(scenario, set())
    parts = [f"{k}={json.loads(v)}" for k, v in items if k in keys]
    return scenario + ("" if not parts else " · " + ", ".join(parts))


def varying_keys(configs):
    """{scenario: configuration keys whose value differs between its configurations}."""
    by_scenario = {}
    for scenario, items in configs:
        by_scenario.setdefault(scenario, []).append(dict(items))
    varying = {}
    for scenario, dicts in by_scenario.items():
        keys = set().union(*dicts)
        varying[scenario] = {k for k in keys if len({d.get(k) for d in dicts}) > 1}
    return varying

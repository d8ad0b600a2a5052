#!/usr/bin/python3
"""Validates sphbench JSON files against the schemas in schemas/.

    /usr/bin/python3 scripts/validate.py FILE...

Each file's "schema" string, sphbench.<kind>/<version>, picks schemas/<kind>.schema.json; the
version must be 1. Prints one line per file ("FILE: ok (...)" or "FILE: FAIL: ...") and exits
with status 1 if any file fails, 2 on bad usage.

Needs python3-jsonschema (Debian's /usr/bin/python3).
"""
import json
import math
import os
import re
import sys

import jsonschema

SCHEMA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "schemas")
SUPPORTED_VERSION = 1
SCHEMA_RE = re.compile(r"^sphbench\.([a-z_]+)/([0-9]+)$")

_validators = {}


def _reject_constant(name):
    # Python's json accepts NaN and Infinity; JSON (and sphbench's reader) does not.
    raise ValueError(f"{name} is not valid JSON")


def _finite_float(text):
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"number {text} is out of range")
    return v


def load_json(path):
    """Parses a JSON file strictly (no NaN / Infinity, no overflowing numbers)."""
    with open(path, encoding="utf-8") as f:
        return json.load(f, parse_constant=_reject_constant, parse_float=_finite_float)


def validator_for_kind(kind):
    """The validator of schemas/<kind>.schema.json, or None when there is no such schema."""
    if kind not in _validators:
        path = os.path.join(SCHEMA_DIR, kind + ".schema.json")
        if not os.path.isfile(path):
            _validators[kind] = None
        else:
            with open(path, encoding="utf-8") as f:
                schema = json.load(f)
            cls = jsonschema.validators.validator_for(schema)
            cls.check_schema(schema)
            _validators[kind] = cls(schema)
    return _validators[kind]


def pointer(path):
    """A jsonschema error path as a JSON pointer (RFC 6901)."""
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in path)


def check_document(doc):
    """Returns (label, None) when doc is valid, else (label, message)."""
    if not isinstance(doc, dict):
        return "", "expected a JSON object at the top level"
    schema = doc.get("schema")
    if not isinstance(schema, str):
        return "", '/schema: expected a string "sphbench.<kind>/<version>"'
    m = SCHEMA_RE.match(schema)
    if not m:
        return "", f'/schema: expected "sphbench.<kind>/<version>", got {json.dumps(schema)}'
    kind, version = m.group(1), int(m.group(2))
    if version != SUPPORTED_VERSION:
        return schema, f"/schema: version {version} is not supported (expected {SUPPORTED_VERSION})"
    validator = validator_for_kind(kind)
    if validator is None:
        return schema, f"/schema: no schema for kind '{kind}' in {os.path.normpath(SCHEMA_DIR)}"
    errors = sorted(validator.iter_errors(doc), key=lambda e: (list(map(str, e.absolute_path)), e.message))
    if not errors:
        return schema, None
    best = jsonschema.exceptions.best_match(errors)
    where = pointer(best.absolute_path) or "/"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    message = " ".join(best.message.split())  # one line, whatever the message holds
    if len(message) > 300:
        message = message[:297] + "..."
    return schema, f"{where}: {message}{more}"


def check_file(path):
    """Returns (ok, line)."""
    try:
        doc = load_json(path)
    except OSError as e:
        return False, f"{path}: FAIL: cannot read: {e.strerror or e}"
    except (ValueError, UnicodeDecodeError) as e:
        return False, f"{path}: FAIL: invalid JSON: {e}"
    label, problem = check_document(doc)
    if problem is None:
        return True, f"{path}: ok ({label})"
    return False, f"{path}: FAIL: {problem}"


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr if len(argv) < 2 else sys.stdout)
        return 2 if len(argv) < 2 else 0
    failed = 0
    for path in argv[1:]:
        ok, line = check_file(path)
        print(line)
        failed += not ok
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

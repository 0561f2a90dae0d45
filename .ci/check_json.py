#!/usr/bin/env python3
"""Check the numbers in an example's JSON output, not only its keys.

Usage: check_json.py FILE RULE [RULE ...]

Each RULE is KEY=RANGE. KEY names a value of the JSON object; a dotted path reaches into
nested objects and lists (``fig6.0.eta``), and ``*`` in a path matches every key or index at
that level (``rows.*.eta_r``: every row). RANGE is one of

    LO:HI        LO <= value <= HI (either side may be left empty: ``0:`` is >= 0)
    (LO,HI)      LO <  value <  HI (open; ``[`` and ``]`` make a side closed: ``(0,1]``)
    X~P%         within P percent of X: |value - X| <= P/100 |X|
    X~N*ERR      within N standard errors of X: |value - X| <= N * ERR, ERR the number under
                 the key ERR next to the value (same object); ERR must be finite and > 0
    X+-E~N*ERR   the same with X's own standard error E combined:
                 |value - X| <= N * sqrt(ERR^2 + E^2)
    finite       any finite number

Every matched value must be a finite number (not null, not a string such as "no estimate",
not NaN or infinite) within its range, and every rule must match at least one value. Also, with
``--all-finite``, every number anywhere in the file must be finite and no value may be null.
Exits 0 when all hold, 1 with one line per failure otherwise, 2 on bad usage. Standard library
only.
"""

import json
import math
import re
import sys


def parse_range(text):
    """Return (predicate, description) for a RANGE; the predicate takes the value and the object
    that holds it (for the standard error of X~N*ERR)."""
    text = text.strip()
    if text == "finite":
        return (lambda v, parent: True), "finite"
    m = re.fullmatch(r"([^~]+?)(?:\+-([0-9.eE+]+))?~([0-9.eE+]+)\*([A-Za-z0-9_]+)", text)
    if m:
        centre, own = float(m.group(1)), float(m.group(2) or 0)
        n, key = float(m.group(3)), m.group(4)

        def within_errors(v, parent):
            se = parent.get(key) if isinstance(parent, dict) else None
            if not (is_number(se) and math.isfinite(se) and se > 0):
                raise ValueError(f"its standard error {key} = {json.dumps(se)} is not a finite number > 0")
            return abs(v - centre) <= n * math.hypot(se, own)

        return within_errors, f"{n} x {key} of {centre}" + (f" +- {own}" if own else "")
    m = re.fullmatch(r"([^~]+)~([0-9.eE+-]+)%", text)
    if m:
        centre, pct = float(m.group(1)), float(m.group(2))
        tol = abs(centre) * pct / 100.0
        return (lambda v, parent: abs(v - centre) <= tol), f"within {pct}% of {centre}"
    m = re.fullmatch(r"([\[(])\s*([^,]*)\s*,\s*([^,\])]*)\s*([\])])", text)
    if m:
        lo_closed, lo, hi, hi_closed = m.group(1) == "[", m.group(2), m.group(3), m.group(4) == "]"
        lo = float(lo) if lo else -math.inf
        hi = float(hi) if hi else math.inf

        def pred(v, parent):
            above = v >= lo if lo_closed else v > lo
            below = v <= hi if hi_closed else v < hi
            return above and below

        return pred, text
    m = re.fullmatch(r"([^:]*):([^:]*)", text)
    if m:
        lo = float(m.group(1)) if m.group(1).strip() else -math.inf
        hi = float(m.group(2)) if m.group(2).strip() else math.inf
        return (lambda v, parent: lo <= v <= hi), f"[{lo}, {hi}]"
    raise ValueError(f"cannot read the range {text!r}")


def lookup(node, parts, path="", parent=None):
    """Yield (path, value, parent) for every value the dotted, possibly starred, path reaches;
    parent is the object or list that holds the value."""
    if not parts:
        yield path, node, parent
        return
    head, rest = parts[0], parts[1:]
    if isinstance(node, dict):
        keys = list(node) if head == "*" else ([head] if head in node else [])
        for k in keys:
            yield from lookup(node[k], rest, f"{path}.{k}" if path else k, node)
    elif isinstance(node, list):
        if head == "*":
            indices = range(len(node))
        elif head.isdigit() and int(head) < len(node):
            indices = [int(head)]
        else:
            indices = []
        for i in indices:
            yield from lookup(node[i], rest, f"{path}.{i}" if path else str(i), node)


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def walk(node, path=""):
    """Yield (path, value) for every leaf of the document."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, f"{path}.{k}" if path else k)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk(v, f"{path}.{i}" if path else str(i))
    else:
        yield path, node


def main(argv):
    args = [a for a in argv[1:] if a != "--all-finite"]
    all_finite = len(args) != len(argv) - 1
    if len(args) < 1:
        print(__doc__, file=sys.stderr)
        return 2
    path, rules = args[0], args[1:]
    try:
        with open(path, encoding="utf-8") as f:
            # json accepts NaN and Infinity unless told otherwise: refuse them
            doc = json.load(f, parse_constant=lambda c: {"__nonfinite__": c})
    except (OSError, ValueError) as e:
        print(f"{path}: cannot read JSON: {e}", file=sys.stderr)
        return 1
    failures = []
    if all_finite:
        for where, v in walk(doc):
            if v is None:
                failures.append(f"{where} is null")
            elif is_number(v) and not math.isfinite(v):
                failures.append(f"{where} = {v} is not finite")
            elif where.endswith("__nonfinite__"):
                failures.append(f"{where[: -len('.__nonfinite__')]} is {v}")
    for rule in rules:
        if "=" not in rule:
            print(f"bad rule {rule!r}: expected KEY=RANGE", file=sys.stderr)
            return 2
        key, text = rule.split("=", 1)
        try:
            pred, desc = parse_range(text)
        except ValueError as e:
            print(f"bad rule {rule!r}: {e}", file=sys.stderr)
            return 2
        matched = list(lookup(doc, key.split(".")))
        if not matched:
            failures.append(f"{key}: no such value")
        for where, v, parent in matched:
            if isinstance(v, dict) and "__nonfinite__" in v:
                failures.append(f"{where} = {v['__nonfinite__']}: not finite")
            elif not is_number(v):
                failures.append(f"{where} = {json.dumps(v)}: not a number")
            elif not math.isfinite(v):
                failures.append(f"{where} = {v}: not finite")
            else:
                try:
                    if not pred(v, parent):
                        failures.append(f"{where} = {v}: outside {desc}")
                except ValueError as e:
                    failures.append(f"{where} = {v}: {e}")
    for line in failures:
        print(f"{path}: {line}", file=sys.stderr)
    if not failures:
        print(f"{path}: {len(rules)} rules hold")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

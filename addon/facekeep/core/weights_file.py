"""The `.weights` text format (no bpy): Simplygon-style per-vertex decimation weights.

    # FaceKeep decimation weights ...     comment lines start with '#'
    object "Body" 3                       per object: its name as a JSON string, its vertex count
    1.000000                              then one value per vertex, in vertex order:
    3.500000                                1 + A * importance (above 1 preserves more)
    1.250000

The name is a JSON string literal, ASCII only (json.dumps): quotes, backslashes, newlines,
control and non-ASCII characters are escaped, so no object name can end its line or make
another `object` line. `parse` reads the format back.
"""
import json

import numpy as np

HEADER = ("# FaceKeep decimation weights: 1 + A * d / d_max per vertex, in vertex order; "
          "object lines: object NAME COUNT, NAME a JSON string (ASCII, escaped as in JSON)")


def format_weights(items, importance):
    """The file's text for items [(object name, per-vertex importance 0..1)]."""
    lines = [HEADER, f"# importance A = {importance}"]
    for name, w in items:
        lines.append(f"object {json.dumps(str(name), ensure_ascii=True)} {len(w)}")
        lines.extend(f"{x:.6f}" for x in (1.0 + importance * np.asarray(w, np.float64)))
    return "\n".join(lines) + "\n"


def parse(text):
    """[(name, weights as float64 array)] of a `.weights` file's text; ValueError when malformed."""
    out = []
    lines = [ln for ln in text.split("\n") if ln and not ln.startswith("#")]
    i = 0
    while i < len(lines):
        head = lines[i]
        if not head.startswith("object "):
            raise ValueError(f"expected an object line, got {head[:60]!r}")
        name_part, _, count = head[len("object "):].rpartition(" ")
        name = json.loads(name_part)
        n = int(count)
        values = np.array([float(v) for v in lines[i + 1:i + 1 + n]], np.float64)
        if len(values) != n:
            raise ValueError(f"object {name!r}: {n} values announced, {len(values)} found")
        out.append((name, values))
        i += 1 + n
    return out

"""The results table: one row per log and command, every figure of the command's JSON summary
flattened into columns (`a.b.0.c`), written as CSV (a spreadsheet opens it; floats as Python's
shortest round-trip text) and Parquet (typed columns, via pyarrow)."""

import csv
import io
import json

from ..files import atomic_output

# the columns every row has, first in both files; the rest follow in order of first appearance
ROW_COLUMNS = ("part_id", "specimen", "log", "command", "status", "error", "recovered",
               "notes_count", "notes", "input_sha256", "version", "key", "job_wall_s",
               "output_dir", "argv")


RECOVERED = "from an unfinished file"      # a reader's note on a log recovered from its tail


def flatten(value, prefix: str = "", out: dict | None = None) -> dict:
    """{dotted.path: scalar} of a JSON value: mappings by key, lists by index; an empty list
    or mapping is kept as its JSON text ("[]", "{}"), so that the column says it was empty."""
    out = {} if out is None else out
    if isinstance(value, dict) and value:
        for k, v in value.items():
            flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(value, list) and value:
        for i, v in enumerate(value):
            flatten(v, f"{prefix}.{i}" if prefix else str(i), out)
    elif isinstance(value, (dict, list)):
        if prefix:                  # a whole empty summary adds no column
            out[prefix] = json.dumps(value)
    else:
        out[prefix] = value
    return out


def columns(rows) -> list:
    """The table's column names: ROW_COLUMNS first, then every other key of the rows (dicts of
    flattened summaries) in the order first seen."""
    cols = list(ROW_COLUMNS)
    seen = set(cols)
    for row in rows:
        for k in row:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    return cols


def csv_text(rows) -> str:
    """The rows as CSV text with a header line: a missing cell empty, bools as true/false, lists
    and dicts as JSON."""
    cols = columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in rows:
        w.writerow(["" if row.get(c) is None else _cell(row[c]) for c in cols])
    return buf.getvalue()


def _cell(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    return v if isinstance(v, (int, float, str)) else json.dumps(v)


def write_csv(rows, path):
    """`csv_text(rows)` written to `path` atomically (files.atomic_output); returns path."""
    with atomic_output(path, "results table", "w", newline="") as fh:
        fh.write(csv_text(rows))
    return path


def arrow_table(rows):
    """A pyarrow Table of the rows: a column of bools is bool, of ints int64, of numbers
    float64, anything else (or a mix) text; a missing cell is null."""
    import pyarrow as pa

    cols = columns(rows)
    arrays = {}
    for c in cols:
        vals = [row.get(c) for row in rows]
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            arrays[c] = pa.array(vals, pa.bool_())
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            arrays[c] = pa.array(vals, pa.int64())
        elif present and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                             for v in present):
            arrays[c] = pa.array([None if v is None else float(v) for v in vals],
                                 pa.float64())
        else:
            arrays[c] = pa.array([None if v is None else v if isinstance(v, str)
                                  else json.dumps(v) for v in vals], pa.string())
    return pa.table(arrays)


def write_parquet(rows, path):
    """`arrow_table(rows)` written to `path` as Parquet, atomically; returns path."""
    import pyarrow.parquet as pq

    table = arrow_table(rows)
    with atomic_output(path, "results table") as fh:
        pq.write_table(table, fh)
    return path

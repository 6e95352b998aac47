"""Log I/O: campaign MCAP files and CSV measurements, read into `Campaign` / `TestRecord`.

`read_logs(paths, **options)` is what calibrate / validate / diagnose call: one path or many,
dispatched by extension (.mcap, .csv), merged into one Campaign.
"""

from pathlib import Path

import numpy as np

from ..errors import BadInput
from .records import Campaign, TestRecord

__all__ = ["Campaign", "TestRecord", "read_logs", "read_log"]

MCAP_OPTIONS = ("displacement_topic", "force_topic", "command_topic", "joint_name",
                "extra_force_topics")
CSV_OPTIONS = ("columns", "units", "encoding")


def read_log(path, **options) -> Campaign:
    """One file: .mcap via mcap_io.read_campaign, .csv via csv_io.read_csv."""
    ext = Path(str(path)).suffix.lower()
    if ext == ".mcap":
        from .mcap_io import read_campaign

        return read_campaign(path, **{k: v for k, v in options.items()
                                      if k in MCAP_OPTIONS and v is not None})
    if ext in (".csv", ".txt"):
        from .csv_io import read_csv

        return read_csv(path, **{k: v for k, v in options.items()
                                 if k in CSV_OPTIONS and v is not None})
    raise BadInput(f"{path}: unknown log format '{ext or '(none)'}'; use .mcap or .csv")


def read_logs(paths, **options) -> Campaign:
    """Several files as one Campaign: tests in file order; the continuous records laid end to
    end (later files shifted in time after earlier ones when their stamps overlap, counted in
    meta["laid_end_to_end"]: the model then carries one record's memory into the next)."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = list(paths)
    if not paths:
        raise BadInput("no log files given")
    parts = [read_log(p, **options) for p in paths]
    if len(parts) == 1:
        return parts[0]
    t_all, d_all, f_all, tests, recovered = [], [], [], [], []
    end = None
    laid = sum(int(c.meta.get("laid_end_to_end", 0)) for c in parts)
    for c in parts:
        shift = 0
        if end is not None and len(c.t_ns) and c.t_ns[0] <= end:
            step = int(np.median(np.diff(c.t_ns))) if len(c.t_ns) > 1 else 1
            shift = end + step - int(c.t_ns[0])
            laid += 1
        t_all.append(c.t_ns + shift)
        d_all.append(c.d)
        f_all.append(c.f)
        for t in c.tests:
            t.t_ns = t.t_ns + shift
            tests.append(t)
        end = int(t_all[-1][-1])
        if c.recovered:
            recovered.append(f"{c.source}: {c.recovered}")
    return Campaign(t_ns=np.concatenate(t_all), d=np.concatenate(d_all),
                    f=np.concatenate(f_all), tests=tests,
                    meta={"sources": [c.source for c in parts], "laid_end_to_end": laid},
                    source=",".join(str(p) for p in paths), recovered="; ".join(recovered))

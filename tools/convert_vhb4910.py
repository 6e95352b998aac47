"""Convert a downloaded copy of the public VHB 4910 data set into bushing_ros CSV files.

Source (cited in docs/diagnose.md): https://github.com/Chongran-Zhao/VHB4910_data — uniaxial
tests of 3M VHB 4910 (gauge length 80 mm): 8 single-step relaxations (`single-step-relaxation/
original_data/*.csv`, 2 cm/s to 40..400 mm then held ~1800 s) and 16 loading-unloading cycles
at 0.8, 2.4 and 4 mm/s (`uniaxial-loading-unloading/original_data/*.csv`). Each machine export
has a header row (time, displacement, force; in GBK or UTF-8), a unit row `(s),(mm),(N)`,
quoted or bare numbers, sometimes a blank first line.

    python tools/convert_vhb4910.py VHB4910_DATA_DIR OUT_DIR

writes one CSV per test (`time_s, displacement_m, force_N`, the test id is the file name:
`relax_<stretch>`, `cycle_<rate>_<stretch>[_n]`), every sample as measured (own stamps, no
resampling). The data stay out of this repository; `test/test_real_data.py` reads OUT_DIR
from BUSHING_VHB4910_DIR.
"""

import argparse
import re
import sys
from pathlib import Path

import numpy as np

UNIT_TO_SI = {"s": 1.0, "ms": 1e-3, "min": 60.0, "mm": 1e-3, "m": 1.0, "cm": 1e-2,
              "um": 1e-6, "n": 1.0, "kn": 1e3, "mn": 1e-3}
GROUPS = {"single-step-relaxation": "relax", "uniaxial-loading-unloading": "cycle"}


class ConvertError(Exception):
    pass


def _decode(raw: bytes, path) -> str:
    for enc in ("utf-8-sig", "gbk"):
        try:
            return raw.decode(enc)
        except UnicodeDecodeError:
            continue
    raise ConvertError(f"{path}: neither UTF-8 nor GBK text")


def read_machine_csv(path):
    """(t s, d m, f N) of one export: header row, unit row '(s),(mm),(N)', then numbers."""
    text = _decode(Path(path).read_bytes(), path)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) < 4:
        raise ConvertError(f"{path}: fewer than 2 data rows")
    units = [u.strip().strip("()").lower() for u in lines[1].split(",")]
    if len(units) < 3 or any(u not in UNIT_TO_SI for u in units[:3]):
        raise ConvertError(f"{path}: line 2: expected units like (s),(mm),(N), got {lines[1]!r}")
    scale = np.array([UNIT_TO_SI[u] for u in units[:3]])
    try:
        rows = np.array([[float(c.strip().strip('"')) for c in ln.split(",")[:3]]
                         for ln in lines[2:]])
    except ValueError as exc:
        raise ConvertError(f"{path}: not a number ({exc})") from None
    rows = rows * scale
    if not np.all(np.isfinite(rows)):
        raise ConvertError(f"{path}: non-finite values")
    return rows[:, 0], rows[:, 1], rows[:, 2]


def test_id(path) -> str:
    p = Path(path)
    group = GROUPS.get(p.parent.parent.name, p.parent.parent.name)
    return f"{group}_{re.sub(r'[^0-9A-Za-z_]', '_', p.stem)}"


def convert(src: Path, out: Path) -> list:
    files = sorted(src.glob("*/original_data/*.csv"))
    if not files:
        raise ConvertError(f"{src}: no */original_data/*.csv (expected the VHB4910_data tree)")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for path in files:
        t, d, f = read_machine_csv(path)
        keep = np.concatenate([[True], np.diff(t) > 0])   # a repeated stamp is not a sample
        dst = out / f"{test_id(path)}.csv"
        with open(dst, "w") as fh:
            fh.write("time_s,displacement_m,force_N\n")
            for row in zip(t[keep], d[keep], f[keep]):
                fh.write(f"{row[0]:.6f},{row[1]:.7g},{row[2]:.6g}\n")
        written.append((dst, int(keep.sum()), int((~keep).sum())))
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", type=Path, help="a copy of the VHB4910_data repository")
    ap.add_argument("out", type=Path, help="directory for the converted CSV files")
    args = ap.parse_args(argv)
    try:
        written = convert(args.src, args.out)
    except (ConvertError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for dst, n, dropped in written:
        extra = f" ({dropped} repeated stamps dropped)" if dropped else ""
        print(f"{dst}: {n} samples{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

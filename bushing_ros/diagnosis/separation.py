"""Two rivals that explain the same held-out excess, told apart by what the record's periodic
tests show: the first harmonic of the force at every sine and triangle test of the record, fit
and held-out, where the rivals' predictions differ (a channel delay adds ω·dt to the loss
angle, growing with ω; a fast relaxation mode's loss peaks at ωτ = 1 and falls above it).

At test k (frequency f_k, m_k samples over whole cycles) the first harmonics (least squares on
sin, cos and a constant) of the measured force, h_k, and of the two predictions, a_k and b_k,
each have the load cell's noise sigma in each component with variance s_k² = 2 sigma² / m_k.
Where the two differ, d_k = a_k - b_k, the measured force's residual from each along that
direction,

    z_a = Σ Re((h_k - a_k) conj d_k) / s_k² / sqrt(D),   D = Σ |d_k|² / s_k²,

is a standard normal where a is right (z_b likewise), and z_b - z_a = sqrt(D): how many noise
standard errors apart the record can tell them at best. The record shows a where it can tell
them apart (sqrt(D) >= 2 Z_MIN), a's residual along d is within Z_MIN of none and b's is not;
where neither or both hold it shows neither (the pair stays open). The frequencies must span a
factor MIN_SPAN: at one frequency a delay and a mode can be made to agree. A test engineer
reads the same thing as the measured loss angle against frequency beside each rival's."""

from dataclasses import dataclass, field

import numpy as np

MIN_SPAN = 2.0            # highest / lowest periodic-test frequency
MIN_SAMPLES = 8           # per test, over whole cycles


@dataclass
class Separation:
    shown: str | None           # the rival the record shows, or None
    apart_z: float              # sqrt(D): how far apart the record can tell them (noise s.e.)
    z: dict                     # name -> its residual along the separating direction (s.e.)
    text: str
    tests: list = field(default_factory=list)   # per test: id, f, measured and rivals' leads


def test_frequency_hz(kind, meta):
    """The frequency of a periodic test (a sine's; a triangle's: rate / (2 amplitude)), or
    None."""
    def num(k):
        v = meta.get(k)
        return float(v) if isinstance(v, (int, float)) and np.isfinite(v) and v else None

    if kind == "sine":
        return num("frequency_hz")
    if kind == "triangle":
        a, v = num("amplitude_m"), num("rate_m_per_s")
        return abs(v) / (2.0 * abs(a)) if a and v else None
    return None


def periodic_tests(rec):
    """[(test_id, f Hz, sample indices over its whole cycles)] of the record's sine and
    triangle tests with at least one whole cycle."""
    out = []
    for seg in rec.segments:
        f = test_frequency_hz(seg.kind, seg.meta)
        if f is None or f <= 0:
            continue
        w = rec.windows[seg.test_id]
        idx = np.arange(len(rec.t))[w]
        if idx.size < MIN_SAMPLES:
            continue
        t = rec.t[idx] - rec.t[idx[0]]
        cycles = np.floor(t[-1] * f + 1e-9)
        keep = idx[t <= cycles / f + 1e-12]
        if cycles >= 1 and keep.size >= MIN_SAMPLES:
            out.append((seg.test_id, float(f), keep))
    return out


def first_harmonic(t, y, omega) -> complex:
    """The first harmonic of y at omega (sin + i cos coefficients; least squares with a
    constant)."""
    a = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(a, y, rcond=None)
    return complex(c[0], c[1])


def separate(name_a, pred_a, name_b, pred_b, rec, sigma, z_min) -> Separation | None:
    """What the record's periodic tests show of two rivals (module docstring); None where the
    record has no periodic tests spanning MIN_SPAN in frequency or the rivals predict the same
    first harmonics there."""
    tests = periodic_tests(rec)
    if not tests or sigma <= 0:
        return None
    fs = [f for _t, f, _i in tests]
    if max(fs) / min(fs) < MIN_SPAN:
        return None
    num_a = num_b = big_d = 0.0
    rows = []
    for tid, f, idx in tests:
        t = rec.t[idx] - rec.t[idx[0]]
        om = 2.0 * np.pi * f
        h = first_harmonic(t, rec.f[idx], om)
        ha = first_harmonic(t, pred_a[idx], om)
        hb = first_harmonic(t, pred_b[idx], om)
        s2 = 2.0 * sigma ** 2 / idx.size
        d = ha - hb
        big_d += abs(d) ** 2 / s2
        num_a += ((h - ha) * d.conjugate()).real / s2
        num_b += ((h - hb) * d.conjugate()).real / s2
        rows.append({"test": tid, "frequency_hz": f,
                     f"lead_over_{name_a}_mrad": 1e3 * _lead(h, ha),
                     f"lead_over_{name_b}_mrad": 1e3 * _lead(h, hb),
                     "se_mrad": 1e3 * np.sqrt(s2) / max(abs(h), 1e-300)})
    if not big_d > 0:
        return None
    root = float(np.sqrt(big_d))
    z = {name_a: num_a / root, name_b: num_b / root}
    shown = None
    if root >= 2.0 * z_min:
        for me, other in ((name_a, name_b), (name_b, name_a)):
            if abs(z[me]) < z_min <= abs(z[other]):
                shown = me
    span = f"{min(fs):g}-{max(fs):g} Hz, {len(tests)} periodic tests"
    said = (f"the first harmonics of the periodic tests ({span}) tell {name_a} and {name_b} "
            f"apart by {root:.1f} noise standard errors; along that direction the measured "
            f"force is {z[name_a]:+.1f} from {name_a} and {z[name_b]:+.1f} from {name_b}")
    if shown is not None:
        text = said + f": they show {shown}"
    elif root < 2.0 * z_min:
        text = said + f": too close to tell (< {2 * z_min:g})"
    else:
        text = said + ": neither describes them"
    return Separation(shown, root, z, text, rows)


def _lead(h, model) -> float:
    """The phase of h ahead of the model's harmonic (rad)."""
    return float(np.angle(h / model)) if abs(model) > 0 and abs(h) > 0 else float("nan")

"""What a held-out residual follows, for a verdict `unexplained`: the residual left by the
final model, binned against four things a missing mechanism would show in, and a sentence
saying which it follows and how strongly.

- the displacement rate (|d'| of the step ending at each sample; the residual beyond its
  common offset read in the direction of motion, (r - mean) sgn(d'), over the moving samples:
  a viscous or frictional force left out changes sign with the motion);
- the force level (|model force|: a stress-dependent flow or a stiffening left out);
- the time since the last reversal of the motion (holds continue the time: what relaxes or
  recovers after a reversal);
- the test's position in the campaign (what the record carries from test to test: damage,
  drift, a history the model forgets).

How strongly: a common offset first (n mean^2 / sum r^2: the model misses the level
everywhere), then per feature the share of the residual's mean square that its bin means
carry beyond that offset, sum_b n_b (m_b - mean)^2 / sum r^2, over quantile bins of the
feature (over the tests themselves for the position); for the rate, where the held-out tests
move both ways, about zero: a force against the motion counts as fully as a trend. The
direction of the bin means against the feature (`_direction`), and which followed features
move together in these tests (rank correlation >= 0.9: the record cannot tell them apart, e.g.
force level and time in one pull). A residual at the noise follows nothing: its shares are ~
bins / samples. The samples are the record's own; nothing is interpolated.
"""

import numpy as np

from ..model.compiled import jit
from ..model.record_rules import fresh_starts

BINS = 8
FOLLOWS = 0.10          # the share from which the residual is said to follow a feature
BALANCED = 0.8          # |mean sign of the motion| up to which both directions are seen
TOGETHER = 0.9          # |rank correlation| from which two features move together
MIN_SAMPLES = 4 * BINS

FEATURES = (
    ("rate", "the displacement rate (residual in the direction of motion)", "m/s"),
    ("force", "the force level", "N"),
    ("since_reversal", "the time since the last reversal", "s"),
    ("position", "the test's position in the campaign", "test"),
)


def _rates(rec):
    """d' of the step ending at each sample (m/s; 0 at a fresh sample and a zero step)."""
    d = np.asarray(rec.d, dtype=float)
    steps = np.asarray(rec.steps, dtype=float)
    v = np.zeros(d.size)
    v[1:] = np.diff(d) / np.where(steps[1:] > 0, steps[1:], np.inf)
    v[fresh_starts(rec.from_rest, d.size)] = 0.0
    return v


def _since_reversal(rec, v):
    """Seconds since the motion last changed direction (from the record's start, each fresh
    start and each test's start where it has not reversed yet); holds continue the time."""
    t = np.ascontiguousarray(rec.t, dtype=float)
    starts = np.zeros(t.size, dtype=np.bool_)
    starts[fresh_starts(rec.from_rest, t.size)] = True
    for seg in rec.segments:
        starts[seg.rows.start] = True
    out = np.empty(t.size)
    _since_loop(t, np.sign(v), starts, out)
    return out


@jit
def _since_loop(t, sign, starts, out):
    last_t, last_s = t[0], 0.0
    for i in range(t.size):
        if starts[i]:
            last_t, last_s = t[i], 0.0
        s = sign[i]
        if s != 0.0:
            if last_s != 0.0 and s != last_s:
                last_t = t[i - 1]
            last_s = s
        out[i] = t[i] - last_t


def _share(y, groups, about, total):
    """Share of `total` (a mean square times the samples) carried by y's group means about
    `about` (0: the means themselves; y's mean: their spread beyond a common offset), and the
    group summaries."""
    rows, between = [], 0.0
    for g in np.unique(groups):
        yg = y[groups == g]
        m = float(yg.mean())
        between += yg.size * (m - about) ** 2
        se = float(yg.std(ddof=1) / np.sqrt(yg.size)) if yg.size > 1 else float("nan")
        rows.append((int(g), yg.size, m, se))
    return (between / total if total > 0 else 0.0), rows


def _quantile_groups(x):
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, BINS + 1)))
    if edges.size < 2:
        return np.zeros(x.size, dtype=int), edges
    return np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2), edges


def _direction(bins):
    """How the bin means (in the feature's order) go: 'rises' or 'falls' where the last bin
    differs from the first by more than 3 standard errors and no bin between lies beyond
    the two by more than 3 of its own; 'flat' where the ends do not differ; else 'not
    monotonic'."""
    m = np.array([b["mean_N"] for b in bins])
    se = np.nan_to_num(np.array([b["se_N"] for b in bins]), nan=np.inf)
    if m.size < 2:
        return "flat"
    change = m[-1] - m[0]
    if abs(change) <= 3.0 * np.hypot(se[0], se[-1]):
        return "flat"
    lo, hi = min(m[0], m[-1]), max(m[0], m[-1])
    if np.any((m < lo - 3.0 * se) | (m > hi + 3.0 * se)):
        return "not monotonic"
    return "rises" if change > 0 else "falls"


def portrait(rec, prediction, mask) -> dict | None:
    """{feature: {"share", "direction", "bins": [...]}, "sentence": ...} of the residual
    measured minus `prediction` over the samples in `mask` (the held-out tests), or None when
    they are too few to bin."""
    rows = np.flatnonzero(mask)
    if rows.size < MIN_SAMPLES:
        return None
    r_all = np.asarray(rec.f, dtype=float) - np.asarray(prediction, dtype=float)
    v = _rates(rec)
    test_index = np.full(len(rec.t), -1)
    for k, seg in enumerate(rec.segments):
        test_index[seg.rows] = k
    values = {"rate": np.abs(v), "force": np.abs(np.asarray(prediction, dtype=float)),
              "since_reversal": _since_reversal(rec, v), "position": test_index}
    r = r_all[rows]
    total = float(r @ r)
    offset = float(r.mean())
    out = {"offset": {"mean_N": offset, "share": rows.size * offset ** 2 / total
                      if total > 0 else 0.0}}
    sign = np.sign(v[rows])
    moving = sign != 0.0
    # one direction of motion only (a pull): the offset and a force against the motion are
    # the same thing there, so the rate's share is counted beyond the offset like the others
    balanced = moving.any() and abs(float(sign[moving].mean())) <= BALANCED
    ranks = {}
    for key, label, unit in FEATURES:
        x, y = values[key][rows], r
        about, norm = offset, total
        if key == "rate":   # the moving samples, the residual beyond the offset in the
            # motion's sense (a campaign moves longer one way than the other: an offset alone
            # would read as a force against the motion)
            x, y = x[moving], ((r - offset) * sign)[moving]
            norm = float(y @ y)
            about = 0.0 if balanced else float(y.mean()) if y.size else 0.0
        if y.size < MIN_SAMPLES:
            continue
        if key == "position":
            groups, edges = x.astype(int), None
        else:
            groups, edges = _quantile_groups(x)
        share, summary = _share(y, groups, about, norm)
        bins = []
        for g, n, m, se in summary:
            if edges is None:
                lo = hi = float(g)
                name = rec.segments[g].test_id
            else:
                lo, hi, name = float(edges[g]), float(edges[g + 1]), ""
            bins.append({"lo": lo, "hi": hi, "n": n, "mean_N": m, "se_N": se,
                         **({"test_id": name} if name else {})})
        out[key] = {"label": label, "unit": unit, "share": share, "direction": _direction(bins),
                    "bins": bins, **({"one_direction": True} if key == "rate" and not balanced
                                     else {})}
        if key != "rate":
            ranks[key] = np.argsort(np.argsort(x, kind="stable"), kind="stable")
    out["together"] = [[a, b] for i, a in enumerate(ranks) for b in list(ranks)[i + 1:]
                       if abs(float(np.corrcoef(ranks[a], ranks[b])[0, 1])) >= TOGETHER]
    out["sentence"] = sentence(out)
    return out


def sentence(p) -> str:
    """The common offset where it carries a share, then which features the residual follows
    beyond it, strongest first, with their shares, and which of those move together."""
    feats = {k: v for k, v in p.items() if k in dict((f[0], 0) for f in FEATURES)}
    ranked = sorted(feats.items(), key=lambda kv: -kv[1]["share"])
    strong = [(k, v) for k, v in ranked if v["share"] >= FOLLOWS]
    off = p["offset"]
    head = ""
    if off["share"] >= FOLLOWS:
        head = (f"The held-out residual has a common offset of {off['mean_N']:+.3g} N "
                f"({off['share']:.0%} of its mean square); beyond it, it ")
    else:
        head = "The held-out residual "
    if not strong:
        top = ranked[0][1]["share"] if ranked else 0.0
        return (head + "follows none of the displacement rate, the force level, the time "
                "since the last reversal or the test's position strongly (its bin means carry "
                f"at most {top:.0%} of its mean square): what is left does not line up with "
                "any of them.")
    how = {"rises": "which rise with it", "falls": "which fall with it",
           "flat": "the same at both ends", "not monotonic": "which are not monotonic in it"}
    parts = [f"{v['label']} ({v['share']:.0%} of its mean square in the bin means, "
             f"{how[v['direction']]})" for _k, v in strong]
    weak = [f"{v['label']} {v['share']:.0%}" for _k, v in ranked if v["share"] < FOLLOWS]
    named = {k for k, _v in strong}
    pairs = [(a, b) for a, b in p.get("together", []) if a in named and b in named]
    text = head + "follows " + "; then ".join(parts) + "."
    if pairs:
        together = "; ".join(f"{feats[a]['label']} and {feats[b]['label']}" for a, b in pairs)
        text += (" " + together[0].upper() + together[1:]
                 + " move together in these tests (rank correlation >= "
                 f"{TOGETHER:g}): the record cannot tell them apart.")
    if p.get("rate", {}).get("one_direction"):
        text += (" The held-out motion goes one way only: a force against the motion cannot "
                 "be told from the offset.")
    return text + (f" Not: {', '.join(weak)}." if weak else "")

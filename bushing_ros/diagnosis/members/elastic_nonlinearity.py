"""elastic_nonlinearity's diagnosis: the elastic laws offered (`LAWS`, `STRETCH_LAWS` with a
gauge length), chosen on the held-out tests; checked on the holds."""

import numpy as np

from ...model.members import elastic_nonlinearity as member
from ..candidate import Adapter
from ._structure import (
    ExtraElastic,
    hold_check,
)

NAME = member.MEMBER.name


# (label, extra elastic bases, relaxing with the d^3 modes, one-sided records only),
# simplest first
LAWS = (("d^5", ("d5",), False, False),
        ("d^5, d^7", ("d5", "d7"), False, False),
        ("d^5 relaxing with d^3", ("d5",), True, False),
        ("d^5, d^7 relaxing with d^3", ("d5", "d7"), True, False),
        ("d^2, d^4, d^5 (one-sided)", ("d2", "d4", "d5"), False, True),
        ("d^2, d^4, d^5 relaxing with d^3 (one-sided)", ("d2", "d4", "d5"), True, True))

# with a gauge length (Record.laws): stretch-based laws in place of d, d^3 in the long-time
# force, the relaxation kept on d and d^3 (label, bases)
STRETCH_LAWS = (("Mooney-Rivlin in stretch", ("neo_hooke", "mooney")),
                ("Yeoh in stretch", ("neo_hooke", "yeoh2", "yeoh3")),
                # both invariants: the C01 term stiffens small stretches that Yeoh's I1 terms,
                # fitted over a wide range, leave too soft
                ("Yeoh with a Mooney term in stretch", ("neo_hooke", "mooney", "yeoh2", "yeoh3")))


HIGHER = ("d5", "d7", "d4", "neo_hooke", "mooney", "yeoh2", "yeoh3")


class ElasticLaw(ExtraElastic):
    """One elastic law: its extra bases in the long-time force and, if `relaxing`, in every
    mode group that holds d^3 (the same time constants); `replacing`: its bases take the
    place of the long-time force's own (d, d^3)."""

    def __init__(self, law, bases, relaxing, replacing=False):
        super().__init__(bases[0])
        self.law, self.bases, self.relaxing, self.replacing = law, bases, relaxing, replacing
        self.name = "elastic_nonlinearity"

    def extend(self, s):
        modes = s.modes
        if self.relaxing and self.replacing:
            # every time constant relaxes the whole law (quasi-linear viscoelasticity)
            modes = tuple(self.bases for _g in s.modes)
        elif self.relaxing:
            modes = tuple(g + self.bases if "d3" in g else g for g in s.modes)
        elastic = self.bases if self.replacing else s.elastic + self.bases
        return s.extended(elastic=elastic, modes=modes)

    def present(self, s):
        return any(b in s.elastic for b in HIGHER)

    def report(self, fit, before):
        a = fit.amplitudes
        out = {f"g_inf_{b}_SI": a[f"{b}.g_inf"] for b in self.bases}
        for key, v in a.items():
            b = key.split(".")[0]
            if b in self.bases and "@tau" in key:
                out[f"g_{b}_SI@{key.split('@')[1]}"] = v
        return out


class ElasticLawChoice(ElasticLaw):
    """The candidate: the d^5 law, with the others as variants chosen on held-out tests."""

    def __init__(self):
        super().__init__(*LAWS[0][:3])

    def variants(self, structure, rec):
        one_sided = not (len(rec.d) and float(np.min(rec.d)) < 0.0)
        out = []
        for law, bases, relaxing, sided in LAWS:
            if sided and not one_sided or any(b in structure.elastic for b in bases):
                continue
            v = ElasticLaw(law, bases, relaxing)
            v.adds = self.adds
            out.append(v)
        for law, bases in STRETCH_LAWS if getattr(rec, "laws", None) else ():
            length = rec.laws[bases[0]].gauge_length_m
            for relaxing in (False, True):
                label = (f"{law} (L = {length * 1e3:.4g} mm)"
                         + (", every mode on it (quasi-linear)" if relaxing else ""))
                v = ElasticLaw(label, bases, relaxing, replacing=True)
                v.adds = self.adds
                out.append(v)
        return out or [self]


def describe(ctx):
    step = ctx.step
    if step.law:
        ctx.parts.append(f"elastic law chosen on the held-out tests: {step.law}")
    names = {"d5": "d^5"}
    for key, v in ctx.p.items():
        if key.startswith("g_inf_") and key.endswith("_SI"):
            b = key[len("g_inf_"):-len("_SI")]
            power = b[1:] if b[1:].isdigit() else "1"
            label = names.get(b, f"d^{power}" if b[1:].isdigit() else f"{b} (stretch)")
            ctx.add(f"fitted {label} term g_inf_{b}", v, f"N/m^{power}" if power != "1"
                    else "N/m", "fitted model", f"fitted {label} term {{}}")
    for row in step.compared:
        ctx.add(f"held-out error with {row['law']} ({row['parameters']} parameters)",
                row["heldout_error_pct"], "%", "held-out residuals",
                f"{row['law']} ({row['parameters']} parameters) {{}} held out")


ADAPTER = Adapter(ElasticLawChoice(), describe=describe, check=hold_check)

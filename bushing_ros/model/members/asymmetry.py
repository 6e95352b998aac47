"""asymmetry: an even term, so that F(-d) != -F(d) (tension and compression differ).

In a parameter file: `model.basis: [d, d3, d2]` (and optionally `d_abs_d`); the diagnosis offers
a d^2 term.
"""

from ..member import Member

MEMBER = Member(
    name="asymmetry", kind="structure",
    where="the negative-displacement tests",
    adds="an even d^2 term: force not odd in d (tension and compression differ)")

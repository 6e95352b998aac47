"""elastic_nonlinearity: the long-time (elastic) law beyond the paper's d, d^3, chosen from data.

In a parameter file: `model.basis: [d, d3, d5]` (also `d7`, `d4`, `d2`), or the smooth
hardening law `sinh` with `model.sinh.d_ref`. The diagnosis offers higher odd powers, elastic
only or relaxing with d^3's modes (on a record with no negative displacement also every power up
to d^5), chosen on the held-out tests (`LAWS` in diagnosis/members/elastic_nonlinearity.py).
"""

from ..member import Member

MEMBER = Member(
    name="elastic_nonlinearity", kind="structure",
    where="the long-time force versus d, largest at the ends of the d range",
    adds="a higher-order elastic law (d^5 and beyond) in the long-time force")

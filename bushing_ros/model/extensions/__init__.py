"""The extended bushing model family as one import: every member's kernel class and model helpers.

The members are declared in `model/members/` and listed by the registry `model/family.py`
(docs/model_family.md); this module adds nothing to them. It gives every registered member's
kernel class by its class name (`from bushing_ros.model.extensions import DahlFriction`) and
the helpers that switch members on and off: `with_member(model, name, kernel)`,
`without_member(model, name)`, `material_model(model)` (drops the instrument: what the
specimen itself feels).
"""

from .. import family
from ..family import material_model, with_member, without_member


def __getattr__(name):
    for member in family.with_kernel():
        if member.kernel.__name__ == name:
            return member.kernel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["material_model", "with_member", "without_member"]

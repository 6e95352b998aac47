"""The model core: relaxation functions, the exact recursive hereditary integral, parameter files.

Nothing in this package imports rclpy.
"""

from .pipkin_rogers import (
    BushingModel,
    BushingState,
    PronySeries,
    ViscoelasticTerm,
    paper_model,
    simulate,
)
from .sample_guard import NonFiniteForce, SampleRejected

__all__ = ["BushingModel", "BushingState", "NonFiniteForce", "PronySeries", "SampleRejected",
           "ViscoelasticTerm", "paper_model", "simulate"]

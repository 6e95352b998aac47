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

__all__ = ["BushingModel", "BushingState", "PronySeries", "ViscoelasticTerm", "paper_model",
           "simulate"]

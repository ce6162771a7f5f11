"""Parameters shared by the generic gradient-flow models (Allen–Cahn, Cahn–Hilliard)."""
from __future__ import annotations

from pydantic import Field

from ..config import StrictModel


class DoubleWellConfig(StrictModel):
    """f(u) = height (u − a)² (b − u)²."""

    height: float = Field(1.0, gt=0, description="W, energy density scale [model units]")
    a: float = Field(0.0, description="first minimum")
    b: float = Field(1.0, description="second minimum")

    @property
    def curvature_max(self) -> float:
        """max f″ over [a, b] (at the minima): 2W(b − a)², for the stability limit."""
        return 2.0 * self.height * (self.b - self.a) ** 2


class GradientFlowParams(StrictModel):
    """Mobility, gradient energy and double well of a generic model's section."""

    mobility: float = Field(1.0, gt=0, description="L (Allen–Cahn, 1/(time x energy density)) or "
                            "M (Cahn–Hilliard, length²/(time x energy density)) [model units]")
    kappa: float = Field(1.0, gt=0, description="gradient energy coefficient κ [energy density x length²]")
    well: DoubleWellConfig = Field(default_factory=DoubleWellConfig)

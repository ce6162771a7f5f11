"""Coupling of SPH particles and phase-field grids (thesis ch. 5).

Owns the transfers between particles and grid cells (:mod:`.transfer`): normalised SPH
interpolation of intensive particle fields (velocity, temperature, solute) onto cell
centres, and conservative exchange of extensive quantities (solute amount, energy, latent
heat) in both directions, such that totals are unchanged to round-off.
"""
from .transfer import Transfer

__all__ = ["Transfer"]

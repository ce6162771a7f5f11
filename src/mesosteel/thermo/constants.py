"""Defaults of the thermodynamics area (no heavy imports: the CLI reads them at start-up)."""

#: Physical molar volume of steel [m³ per mole of Fe] (docs/thesis-notes.md §1.4); the thesis' numbers use 1.0e-6.
MOLAR_VOLUME_M3 = 7.1e-6
#: Stored energy of bainitic ferrite for T0′ [J per mole of atoms] (docs/thesis-notes.md §1.5).
BAINITE_STORED_ENERGY = 400.0

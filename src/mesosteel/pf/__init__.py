"""Phase-field models on uniform grids: the engine (grid, boundaries, stencils, explicit
time stepping), generic Allen–Cahn and Cahn–Hilliard models, and the martensite and
bainite models of the thesis (§3.3, §3.4).

Grid convention: every field is a 3D float64 array padded with one ghost layer on each
side, shape ``(nx+2, ny+2, nz+2)``, indexed ``[i, j, k]`` with ``i`` along x. A 2D grid has
``nz = 1`` and its z "boundary" is periodic, so 7-point stencils reduce to 5-point ones.
Ghosts are filled by :meth:`Grid.fill` before each stencil pass.
"""

"""
Spatial grids for the beam: where the unknowns sit and how the ends close.

Both closures share the fourth-difference stencil in the interior and give
a symmetric stiffness, so the discrete equations derive from a discrete
energy (strain sum_i w_i (delta^2 v_i)^2, kinetic sum_i m_i v_i'^2) and
the power balance holds step by step.

- "published": the thesis's matrix (eq. 5.4.5, Appendix A) exactly: v0 = v1 = 0
  at the clamp, rows [1, -4, a-1, -2] and [1, -2, a-5] at the free end, every
  unknown carrying a full cell of mass.  Two readings of where the nodes
  are: "nodal" (node i at x = i dx, tip at node N, as the thesis's program
  places its loads) and "staggered" (clamp half a cell past node 0, so node
  i at x = (i - 1/2) dx and the tip half a cell beyond node N).
  The staggered reading is the right one: the matrix's mode shapes match
  the cantilever's at (i - 1/2) dx to O(dx^2), at i dx only to O(dx).
- "ghost": our closure: the clamp at node 0 with a mirrored ghost node
  (v0 = 0, v_-1 = v_1, central slope), the free end at node N with the
  central conditions v'' = v''' = 0, and half a cell of mass at the tip node,
  which is what makes the end rows symmetric.
"""
from __future__ import annotations

from dataclasses import dataclass

from flexbeam_sim.model.banded import Banded
import numpy as np
from scipy import sparse

CLOSURES = ('ghost', 'published')
READINGS = ('nodal', 'staggered')


@dataclass(frozen=True)
class Nodes:
    """
    Where a discrete beam's unknowns sit on x in [0, 1] (nondimensional).

    What every beam model's grid has, and what the plant and the engine draw
    the beam with; the finite-difference `Grid` adds its closure and stencil.
    """

    cells: int                 # N, dx = 1/N
    position: np.ndarray       # x of each unknown
    fixed_position: np.ndarray  # x of the clamp-side nodes held at zero
    tip: np.ndarray            # tip deflection = tip @ v

    @property
    def dx(self) -> float:
        return 1.0 / self.cells

    @property
    def size(self) -> int:
        return len(self.position)


@dataclass(frozen=True, kw_only=True)
class Grid(Nodes):
    """Finite-difference beam: the nodes, how the ends close, and the stencil."""

    closure: str
    reading: str
    mass_weight: np.ndarray    # cell fraction of each unknown (mass = dx * weight)
    fixed_weight: np.ndarray   # mass fractions of the fixed nodes (they still turn with the hub)
    stencil: Banded            # symmetric difference stencil; stiffness = I*/dx^3 * stencil
    root_curvature: np.ndarray  # v''(0) ~ root_curvature @ v


def make_grid(cells: int, closure: str = 'ghost', reading: str = 'nodal') -> Grid:
    if closure not in CLOSURES:
        raise ValueError(f'closure must be one of {CLOSURES}, got {closure!r}')
    if reading not in READINGS:
        raise ValueError(f'reading must be one of {READINGS}, got {reading!r}')
    minimum = 4 if closure == 'ghost' else 5
    if not isinstance(cells, (int, np.integer)) or cells < minimum:
        raise ValueError(
            f'grid_points (N) must be an integer >= {minimum} for the {closure} closure '
            f'(the fourth-difference stencil needs five nodes), got {cells!r}')
    return _ghost(cells) if closure == 'ghost' else _published(cells, reading)


def _interior_stencil(n: int):
    """[1, -4, 6, -4, 1] as a sparse matrix whose end rows can be edited."""
    coefficients = (1.0, -4.0, 6.0, -4.0, 1.0)
    return sparse.diags([np.full(n - abs(k), c) for k, c in zip(range(-2, 3), coefficients)],
                        list(range(-2, 3)), shape=(n, n), format='lil')


def _free_end(s) -> None:
    """
    Close the stencil at the free end.

    v'' = 0 at the last node and a third difference of v''' = 0 close the
    stencil as rows [1, -4, 5, -2] and [1, -2, 1].
    """
    n = s.shape[0]
    s[n - 2, n - 2], s[n - 2, n - 1] = 5.0, -2.0
    s[n - 1, n - 3], s[n - 1, n - 2], s[n - 1, n - 1] = 1.0, -2.0, 1.0


def _ghost(cells: int) -> Grid:
    dx = 1.0 / cells
    n = cells                               # unknowns v_1..v_N
    s = _interior_stencil(n)
    s[0, 0] = 7.0                           # v_-1 = v_1 folds onto the diagonal
    _free_end(s)
    weight = np.ones(n)
    weight[-1] = 0.5
    tip = np.zeros(n)
    tip[-1] = 1.0
    root = np.zeros(n)
    root[0] = 2.0 / dx ** 2                 # (v_1 - 2 v_0 + v_-1)/dx^2
    return Grid(cells, dx * np.arange(1, n + 1), np.array([0.0]), tip, closure='ghost',
                reading='nodal', mass_weight=weight, fixed_weight=np.array([0.5]),
                stencil=Banded.from_sparse(s), root_curvature=root)


def _published(cells: int, reading: str) -> Grid:
    dx = 1.0 / cells
    n = cells - 1                           # unknowns v_2..v_N
    s = _interior_stencil(n)
    _free_end(s)
    nodes = np.arange(2, cells + 1, dtype=float)
    tip = np.zeros(n)
    root = np.zeros(n)
    if reading == 'nodal':
        position = dx * nodes
        fixed_position = np.array([dx])
        tip[-1] = 1.0
        root[0] = 1.0 / dx ** 2             # (v_2 - 2 v_1 + v_0)/dx^2 at node 1
    else:
        position = dx * (nodes - 0.5)
        fixed_position = np.array([0.5 * dx])
        tip[-2:] = (-0.5, 1.5)              # linear to x = 1, consistent with v''(N) = 0
        # curvature at nodes 1 and 2 (x = dx/2, 3dx/2), extrapolated to the clamp
        root[:2] = (2.5 / dx ** 2, -0.5 / dx ** 2)
    return Grid(cells, position, fixed_position, tip, closure='published', reading=reading,
                mass_weight=np.ones(n), fixed_weight=np.array([1.0]),
                stencil=Banded.from_sparse(s), root_curvature=root)

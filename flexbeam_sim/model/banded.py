"""Banded matrices: assembled once, multiplied and solved in O(n) per step."""
from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.linalg import lapack

try:
    # scipy's compiled CSR kernel without the operator's dispatch, which costs
    # several times the product itself at these sizes (the step's hot path)
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:     # pragma: no cover - another scipy layout: use the public operator
    _csr_matvec = None


def csr_product(csr, x: np.ndarray) -> np.ndarray:
    """Multiply a float CSR matrix (sorted indices) by x, with the kernel where it applies."""
    if _csr_matvec is None or x.dtype != np.float64 or x.ndim != 1 or not x.flags.c_contiguous:
        return csr @ x
    rows, cols = csr.shape
    y = np.zeros(rows)
    _csr_matvec(rows, cols, csr.indptr, csr.indices, csr.data, x, y)
    return y


class Banded:
    """A square matrix stored by its diagonals (offset -> values)."""

    def __init__(self, n: int, diagonals: dict[int, np.ndarray] | None = None):
        self.n = n
        self.diagonals = {k: np.asarray(v, dtype=float).copy()
                          for k, v in (diagonals or {}).items()}
        self._csr = None    # built on the first product: the step's hot path

    @classmethod
    def from_dense(cls, dense: np.ndarray, tol: float = 0.0) -> 'Banded':
        n = dense.shape[0]
        diagonals = {}
        for k in range(-n + 1, n):
            d = np.diagonal(dense, k)
            if np.any(np.abs(d) > tol):
                diagonals[k] = d
        return cls(n, diagonals)

    @classmethod
    def from_sparse(cls, matrix, tol: float = 0.0) -> 'Banded':
        """
        Collect a scipy sparse matrix by its diagonals, in O(nonzeros).

        Assembly goes through sparse matrices so that no n x n array is ever
        formed: at fine grids a dense intermediate costs more than the run.
        """
        coo = sparse.coo_matrix(matrix)
        n = coo.shape[0]
        offsets = coo.col - coo.row
        diagonals = {}
        for k in np.unique(offsets):
            chosen = offsets == k
            d = np.zeros(n - abs(int(k)))
            np.add.at(d, np.minimum(coo.row[chosen], coo.col[chosen]), coo.data[chosen])
            if np.any(np.abs(d) > tol):
                diagonals[int(k)] = d
        return cls(n, diagonals)

    @classmethod
    def diagonal(cls, values) -> 'Banded':
        values = np.asarray(values, dtype=float)
        return cls(len(values), {0: values})

    @property
    def lower(self) -> int:
        return max([-k for k in self.diagonals if k < 0], default=0)

    @property
    def upper(self) -> int:
        return max([k for k in self.diagonals if k > 0], default=0)

    def scaled(self, factor: float) -> 'Banded':
        return Banded(self.n, {k: factor * v for k, v in self.diagonals.items()})

    def __add__(self, other: 'Banded') -> 'Banded':
        out = {k: v.copy() for k, v in self.diagonals.items()}
        for k, v in other.diagonals.items():
            out[k] = out[k] + v if k in out else v.copy()
        return Banded(self.n, out)

    def __sub__(self, other: 'Banded') -> 'Banded':
        return self + other.scaled(-1.0)

    def to_dense(self) -> np.ndarray:
        dense = np.zeros((self.n, self.n))
        for k, v in self.diagonals.items():
            dense += np.diag(v, k)
        return dense

    def sparse(self):
        """Return the matrix as scipy CSR (built once, shared with matvec)."""
        if self._csr is None:
            offsets = sorted(self.diagonals)
            if offsets:
                bands = [self.diagonals[k] for k in offsets]
                self._csr = sparse.csr_matrix(sparse.diags(bands, offsets,
                                                           shape=(self.n, self.n)))
            else:
                self._csr = sparse.csr_matrix((self.n, self.n))
            self._csr.sort_indices()
        return self._csr

    def matvec(self, x: np.ndarray) -> np.ndarray:
        # one compiled sparse product costs less than a Python loop over the diagonals
        return csr_product(self.sparse(), x)

    def factor(self) -> 'BandedLU':
        return BandedLU(self)


class BandedLU:
    """LU factors of a banded matrix (LAPACK gbtrf), for repeated solves."""

    def __init__(self, matrix: Banded):
        kl, ku = matrix.lower, matrix.upper
        n = matrix.n
        ab = np.zeros((2 * kl + ku + 1, n))
        for k, d in matrix.diagonals.items():
            # A[i, j] sits at ab[kl + ku + i - j, j]
            j = np.arange(max(k, 0), max(k, 0) + len(d))
            ab[kl + ku - k, j] = d
        lu, piv, info = lapack.dgbtrf(ab, kl, ku)
        if info != 0:
            raise np.linalg.LinAlgError(f'banded matrix is singular (LAPACK gbtrf info={info})')
        self.kl, self.ku, self._lu, self._piv = kl, ku, lu, piv

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x, info = lapack.dgbtrs(self._lu, self.kl, self.ku, rhs, self._piv)
        if info != 0:
            raise np.linalg.LinAlgError(f'banded solve failed (LAPACK gbtrs info={info})')
        return x

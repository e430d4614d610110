"""Sparse direct solvers for the Newton systems, behind one small interface.

Backends, in the order ``"auto"`` tries them:

``pardiso``
    Intel MKL PARDISO through ``pypardiso`` (MKL wheels, x86_64 only; MKL is under the Intel
    Simplified Software Licence, redistributable but not OSI). The symbolic analysis (fill-in
    reordering) is done once per sparsity pattern and reused; each Newton iteration only runs
    the numerical factorisation and the solve. Symmetric systems use the symmetric indefinite
    factorisation (``mtype=-2``, upper triangle only, about half the work of the general one);
    systems with friction use the general factorisation (``mtype=11``).
``umfpack``
    SuiteSparse UMFPACK through ``scikit-umfpack`` (BSD; it needs the system SuiteSparse, e.g.
    Debian/Ubuntu ``libsuitesparse-dev`` or Homebrew ``suite-sparse``). This is the documented
    fallback for machines without MKL (Apple silicon, aarch64 Linux). Optional, not a declared
    dependency.
``cvxopt``
    UMFPACK bundled in ``cvxopt`` wheels (no system library needed). cvxopt is GPL-3, so it is
    never a dependency of this MIT package: it is used only if the user has installed it.
``superlu``
    ``scipy.sparse.linalg.splu`` with COLAMD ordering: always available, adequate for the coarse
    mesh (about 20-30 k dofs), but 30x slower than PARDISO and memory-hungry at the default mesh.
"""

from __future__ import annotations

import os

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

BACKENDS = ("auto", "pardiso", "umfpack", "cvxopt", "superlu")
"""Names accepted by :func:`make_linear_solver`."""


class LinearSolver:
    """Solve ``K x = b`` for successive matrices with one sparsity pattern.

    Attributes:
        name: backend name.
    """

    name = "base"

    def solve(self, matrix: sparse.csr_matrix, rhs: np.ndarray, *, symmetric_upper: bool) -> np.ndarray:
        """Factor ``matrix`` and solve.

        Args:
            matrix: CSR matrix; when ``symmetric_upper`` it holds only the upper triangle of a
                symmetric matrix.
            rhs: right-hand side.
            symmetric_upper: the storage convention of ``matrix``.
        """
        raise NotImplementedError

    def resolve(self, rhs: np.ndarray) -> np.ndarray | None:
        """Solve with the last factorisation again (a back-substitution only), or None when the
        backend keeps no factorisation."""
        return None

    def release(self) -> None:
        """Free factorisation memory."""


def _full_from_upper(upper: sparse.csr_matrix) -> sparse.csr_matrix:
    diag = sparse.diags(upper.diagonal())
    return (upper + upper.T - diag).tocsr()


class PardisoSolver(LinearSolver):
    """MKL PARDISO with reuse of the symbolic analysis."""

    name = "pardiso"

    def __init__(self) -> None:
        import pypardiso  # the fem extra

        self._solvers = {}
        self._pattern = {}
        self._cls = pypardiso.PyPardisoSolver

    def _solver(self, mtype: int):
        if mtype not in self._solvers:
            s = self._cls(mtype=mtype)
            self._solvers[mtype] = s
        return self._solvers[mtype]

    def _same_pattern(self, mtype: int, a: sparse.csr_matrix) -> bool:
        """Whether ``a`` has the sparsity pattern of the last symbolic analysis for ``mtype``."""
        known = self._pattern.get(mtype)
        if known is None:
            return False
        indptr, indices = known
        if a.indptr is indptr and a.indices is indices:
            return True
        return (
            a.indptr.shape == indptr.shape
            and a.indices.shape == indices.shape
            and np.array_equal(a.indptr, indptr)
            and np.array_equal(a.indices, indices)
        )

    def solve(self, matrix, rhs, *, symmetric_upper):
        mtype = -2 if symmetric_upper else 11
        s = self._solver(mtype)
        a = matrix if matrix.has_sorted_indices else matrix.sorted_indices()
        b = np.asfortranarray(np.asarray(rhs, dtype=float).reshape(-1, 1))
        if not self._same_pattern(mtype, a):
            s.set_phase(11)
            s._call_pardiso(a, b)
            # keep the pattern arrays alive: the model reuses them, so the next call is an identity check
            self._pattern[mtype] = (a.indptr, a.indices)
        s.set_phase(23)  # numerical factorisation + solve (+ iterative refinement)
        x = s._call_pardiso(a, b)
        self._last = (mtype, a)
        return x.ravel()

    def resolve(self, rhs):
        last = getattr(self, "_last", None)
        if last is None:
            return None
        mtype, a = last
        s = self._solver(mtype)
        s.set_phase(33)  # solve with the stored factors
        b = np.asfortranarray(np.asarray(rhs, dtype=float).reshape(-1, 1))
        return s._call_pardiso(a, b).ravel()

    def release(self) -> None:
        for s in self._solvers.values():
            s.free_memory(everything=True)
        self._solvers.clear()
        self._pattern.clear()
        self._last = None


class UmfpackSolver(LinearSolver):
    """SuiteSparse UMFPACK via scikit-umfpack."""

    name = "umfpack"

    def __init__(self) -> None:
        import scikits.umfpack  # noqa: F401

    def solve(self, matrix, rhs, *, symmetric_upper):
        import scikits.umfpack as um  # an optional solver backend

        a = _full_from_upper(matrix) if symmetric_upper else matrix
        return um.spsolve(a.tocsc(), np.asarray(rhs, dtype=float))


class CvxoptSolver(LinearSolver):
    """UMFPACK as bundled by cvxopt (GPL-3; used only when the user has installed it)."""

    name = "cvxopt"

    def __init__(self) -> None:
        import cvxopt  # noqa: F401

    def solve(self, matrix, rhs, *, symmetric_upper):
        import cvxopt  # an optional solver backend
        import cvxopt.umfpack  # an optional solver backend

        a = (_full_from_upper(matrix) if symmetric_upper else matrix).tocoo()
        m = cvxopt.spmatrix(a.data, a.row.astype(int), a.col.astype(int), size=a.shape)
        b = cvxopt.matrix(np.asarray(rhs, dtype=float))
        cvxopt.umfpack.linsolve(m, b)
        return np.array(b).ravel()


class SuperLUSolver(LinearSolver):
    """scipy SuperLU with COLAMD (coarse meshes only)."""

    name = "superlu"

    def solve(self, matrix, rhs, *, symmetric_upper):

        a = _full_from_upper(matrix) if symmetric_upper else matrix
        lu = splu(a.tocsc(), permc_spec="COLAMD")
        self._lu = lu
        return lu.solve(np.asarray(rhs, dtype=float))

    def resolve(self, rhs):
        lu = getattr(self, "_lu", None)
        return None if lu is None else lu.solve(np.asarray(rhs, dtype=float))

    def release(self) -> None:
        self._lu = None


_CLASSES = {
    "pardiso": PardisoSolver,
    "umfpack": UmfpackSolver,
    "cvxopt": CvxoptSolver,
    "superlu": SuperLUSolver,
}


def make_linear_solver(backend: str = "auto") -> LinearSolver:
    """The requested backend, or the first available one for ``"auto"``.

    Args:
        backend: one of :data:`BACKENDS`; the environment variable ``SOFTGRIP_FEM_SOLVER``
            overrides ``"auto"``.

    Raises:
        ValueError: unknown backend name.
        ImportError: an explicitly requested backend is not installed.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is invalid: valid values are {BACKENDS}")
    if backend == "auto":
        env = os.environ.get("SOFTGRIP_FEM_SOLVER", "")
        if env not in BACKENDS and env != "":
            raise ValueError(f"SOFTGRIP_FEM_SOLVER={env!r} is invalid: valid values are {BACKENDS}")
        if env not in ("", "auto"):
            return _CLASSES[env]()
        for name in ("pardiso", "umfpack", "cvxopt"):
            try:
                return _CLASSES[name]()
            except (ImportError, OSError):
                continue
        return SuperLUSolver()
    return _CLASSES[backend]()

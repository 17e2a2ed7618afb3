"""Small dense linear algebra without numpy's per-call wrapper, for the IK step's hot path.

An IK step factors a 2x3 to 6x7 Jacobian once or twice, and a PMKE window a few matrices of that
size an iteration; there ``numpy.linalg.svd`` spends two thirds of its time on input checks, type
promotion and switching the floating-point error state, not in LAPACK (27 against 9 us a call on a
slow machine, docs/benchmarks.md). The functions here call the
same LAPACK gufuncs numpy's wrappers call, with the same signature, so they return the same bits;
where numpy's private module is missing (a numpy that moved it) they are numpy's public functions.

They take C- or F-ordered float64 arrays, as the planners' are. A factorisation that fails
(LAPACK's ``info != 0``, which numpy's wrapper turns into ``LinAlgError``) fills its result with
NaN; then the call is repeated through numpy's wrapper, so the error raised is numpy's own (the failed
call also sets the floating-point invalid flag, so numpy warns once first: only a matrix holding NaN or
inf fails, which no checked motion reaches).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import get_lapack_funcs

try:  # numpy's own gufuncs (numpy >= 1.8 keeps them in numpy.linalg._umath_linalg)
    from numpy.linalg import _umath_linalg as _lapack

    _SVD_FULL, _SVD_THIN, _SVD_VALUES = _lapack.svd_f, _lapack.svd_s, _lapack.svd
    _CHOLESKY, _SOLVE1 = _lapack.cholesky_lo, _lapack.solve1
except (ImportError, AttributeError):  # pragma: no cover - a numpy without the private module
    _SVD_FULL = _SVD_THIN = _SVD_VALUES = _CHOLESKY = _SOLVE1 = None


def full_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.svd(a)`` for a float64 matrix: (U, s, Vt) with U and Vt square, s descending."""
    if _SVD_FULL is None:  # pragma: no cover
        return tuple(np.linalg.svd(a))
    u, s, vt = _SVD_FULL(a, signature="d->ddd")
    if s.size and s[-1] != s[-1]:
        return tuple(np.linalg.svd(a))
    return u, s, vt


def thin_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.svd(a, full_matrices=False)`` for a float64 matrix: (U, s, Vt), s descending."""
    if _SVD_THIN is None:  # pragma: no cover
        return tuple(np.linalg.svd(a, full_matrices=False))
    u, s, vt = _SVD_THIN(a, signature="d->ddd")
    if s.size and s[-1] != s[-1]:  # NaN: LAPACK failed (or the input held NaN): numpy's verdict
        return tuple(np.linalg.svd(a, full_matrices=False))
    return u, s, vt


def singular_values(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.svd(a, compute_uv=False)`` for a float64 matrix: its singular values, descending."""
    if _SVD_VALUES is None:  # pragma: no cover
        return np.linalg.svd(a, compute_uv=False)
    s = _SVD_VALUES(a, signature="d->d")
    if s.size and s[-1] != s[-1]:
        return np.linalg.svd(a, compute_uv=False)
    return s


def cholesky_lower(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.cholesky(a)`` for a symmetric positive definite float64 matrix: its lower factor
    (``LinAlgError`` as numpy raises it where ``a`` is not positive definite)."""
    if _CHOLESKY is None:  # pragma: no cover
        return np.linalg.cholesky(a)
    L = _CHOLESKY(a, signature="d->d")
    if L.size and L[-1, -1] != L[-1, -1]:
        return np.linalg.cholesky(a)
    return L


def try_cholesky(a: np.ndarray) -> np.ndarray | None:
    """:func:`cholesky_lower`, or None where ``a`` is not positive definite: for a caller that expects that
    (a damping loop), with no warning and no exception."""
    if _CHOLESKY is None:  # pragma: no cover
        try:
            return np.linalg.cholesky(a)
        except np.linalg.LinAlgError:
            return None
    with np.errstate(invalid="ignore"):  # LAPACK's failure flag: the NaN says it
        L = _CHOLESKY(a, signature="d->d")
    return None if L.size and L[-1, -1] != L[-1, -1] else L


def solve_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` for a square float64 ``a`` and a vector ``b`` (LU with partial pivoting)."""
    if _SOLVE1 is None:  # pragma: no cover
        return np.linalg.solve(a, b)
    x = _SOLVE1(a, b, signature="dd->d")
    if x.size and x[-1] != x[-1]:
        return np.linalg.solve(a, b)
    return x


_TRTRS = get_lapack_funcs(("trtrs",), (np.zeros((1, 1)),))[0]


def solve_triangular(a: np.ndarray, b: np.ndarray, lower: bool) -> np.ndarray:
    """``scipy.linalg.solve_triangular(a, b, lower=lower)`` without its input checks, which cost more than the
    solve on the IK step's small systems: the same LAPACK call (``trtrs``, on ``a`` or its transpose as scipy
    chooses), so the same bits."""
    if a.flags.f_contiguous:
        x, info = _TRTRS(a, b, lower=lower)
    else:
        x, info = _TRTRS(a.T, b, lower=not lower, trans=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular factor (trtrs info {info})")
    return x

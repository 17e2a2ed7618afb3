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

import functools

import numpy as np

try:  # numpy's own gufuncs (numpy >= 1.8 keeps them in numpy.linalg._umath_linalg)
    from numpy.linalg import _umath_linalg as _lapack

    _SVD_FULL, _SVD_THIN, _SVD_VALUES = _lapack.svd_f, _lapack.svd_s, _lapack.svd
    _CHOLESKY, _SOLVE1 = _lapack.cholesky_lo, _lapack.solve1
except (ImportError, AttributeError):  # pragma: no cover - a numpy without the private module
    _SVD_FULL = _SVD_THIN = _SVD_VALUES = _CHOLESKY = _SOLVE1 = None

# numpy's public forms of the thin SVD and the singular values, the fallbacks
_NUMPY_THIN = functools.partial(np.linalg.svd, full_matrices=False)
_NUMPY_VALUES = functools.partial(np.linalg.svd, compute_uv=False)


def _call(gufunc, signature: str, public, *args):  # noqa: ANN001 - a numpy gufunc and its numpy.linalg twin
    """``gufunc(*args)`` with numpy's signature; numpy's ``public(*args)`` where the module is missing or the
    call failed (its last output NaN-filled), so the answer or the error is numpy's own."""
    if gufunc is None:  # pragma: no cover
        return public(*args)
    out = gufunc(*args, signature=signature)
    last = out[1] if isinstance(out, tuple) else out  # an SVD's singular values, else the one output
    failed = last.size and last.item(-1) != last.item(-1)  # NaN: LAPACK failed (or the input held NaN)
    return public(*args) if failed else out


def full_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.svd(a)`` for a float64 matrix: (U, s, Vt) with U and Vt square, s descending."""
    return tuple(_call(_SVD_FULL, "d->ddd", np.linalg.svd, a))


def thin_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.svd(a, full_matrices=False)`` for a float64 matrix: (U, s, Vt), s descending."""
    return tuple(_call(_SVD_THIN, "d->ddd", _NUMPY_THIN, a))


def singular_values(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.svd(a, compute_uv=False)`` for a float64 matrix: its singular values, descending."""
    return _call(_SVD_VALUES, "d->d", _NUMPY_VALUES, a)


def cholesky_lower(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.cholesky(a)`` for a symmetric positive definite float64 matrix: its lower factor
    (``LinAlgError`` as numpy raises it where ``a`` is not positive definite)."""
    return _call(_CHOLESKY, "d->d", np.linalg.cholesky, a)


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
    return _call(_SOLVE1, "dd->d", np.linalg.solve, a, b)

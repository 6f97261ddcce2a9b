"""Scrambled Sobol' points, as ``scipy.stats.qmc.Sobol(d, scramble=True, seed=seed)``
draws them, bit for bit, without importing scipy.stats (about 0.4 s on a quiet machine, more than the rest of a
tolerance run). The direction numbers are Joe and Kuo's (new-joe-kuo-6.21201, the table scipy ships) for the first
64 dimensions; more dimensions are drawn by scipy itself. Scrambling: a random lower-triangular binary matrix per
dimension (linear matrix scrambling) and a random digital shift, drawn in scipy's order.
"""
from __future__ import annotations

import numpy as np

BITS = 30
#: (primitive polynomial, initial direction numbers m_1..m_s) of dimensions 2..64; dimension 1 has every m = 1
DIRECTIONS = (
    (3, (1,)), (7, (1, 3)), (11, (1, 3, 1)), (13, (1, 1, 1)), (19, (1, 1, 3, 3)), (25, (1, 3, 5, 13)), (37, (1, 1, 5, 5,
    17)), (41, (1, 1, 5, 5, 5)), (47, (1, 1, 7, 11, 19)), (55, (1, 1, 5, 1, 1)), (59, (1, 1, 1, 3, 11)), (61, (1, 3, 5,
    5, 31)), (67, (1, 3, 3, 9, 7, 49)), (91, (1, 1, 1, 15, 21, 21)), (97, (1, 3, 1, 13, 27, 49)), (103, (1, 1, 1, 15, 7,
    5)), (109, (1, 3, 1, 15, 13, 25)), (115, (1, 1, 5, 5, 19, 61)), (131, (1, 3, 7, 11, 23, 15, 103)), (137, (1, 3, 7,
    13, 13, 15, 69)), (143, (1, 1, 3, 13, 7, 35, 63)), (145, (1, 3, 5, 9, 1, 25, 53)), (157, (1, 3, 1, 13, 9, 35, 107)),
    (167, (1, 3, 1, 5, 27, 61, 31)), (171, (1, 1, 5, 11, 19, 41, 61)), (185, (1, 3, 5, 3, 3, 13, 69)), (191, (1, 1, 7,
    13, 1, 19, 1)), (193, (1, 3, 7, 5, 13, 19, 59)), (203, (1, 1, 3, 9, 25, 29, 41)), (211, (1, 3, 5, 13, 23, 1, 55)),
    (213, (1, 3, 7, 3, 13, 59, 17)), (229, (1, 3, 1, 3, 5, 53, 69)), (239, (1, 1, 5, 5, 23, 33, 13)), (241, (1, 1, 7, 7,
    1, 61, 123)), (247, (1, 1, 7, 9, 13, 61, 49)), (253, (1, 3, 3, 5, 3, 55, 33)), (285, (1, 3, 1, 15, 31, 13, 49,
    245)), (299, (1, 3, 5, 15, 31, 59, 63, 97)), (301, (1, 3, 1, 11, 11, 11, 77, 249)), (333, (1, 3, 1, 11, 27, 43, 71,
    9)), (351, (1, 1, 7, 15, 21, 11, 81, 45)), (355, (1, 3, 7, 3, 25, 31, 65, 79)), (357, (1, 3, 1, 1, 19, 11, 3, 205)),
    (361, (1, 1, 5, 9, 19, 21, 29, 157)), (369, (1, 3, 7, 11, 1, 33, 89, 185)), (391, (1, 3, 3, 3, 15, 9, 79, 71)),
    (397, (1, 3, 7, 11, 15, 39, 119, 27)), (425, (1, 1, 3, 1, 11, 31, 97, 225)), (451, (1, 1, 1, 3, 23, 43, 57, 177)),
    (463, (1, 3, 7, 7, 17, 17, 37, 71)), (487, (1, 3, 1, 5, 27, 63, 123, 213)), (501, (1, 1, 3, 5, 11, 43, 53, 133)),
    (529, (1, 3, 5, 5, 29, 17, 47, 173, 479)), (539, (1, 3, 3, 11, 3, 1, 109, 9, 69)), (545, (1, 1, 1, 5, 17, 39, 23, 5,
    343)), (557, (1, 3, 1, 5, 25, 15, 31, 103, 499)), (563, (1, 1, 1, 11, 11, 17, 63, 105, 183)), (601, (1, 1, 5, 11, 9,
    29, 97, 231, 363)), (607, (1, 1, 5, 15, 19, 45, 41, 7, 383)), (617, (1, 3, 7, 7, 31, 19, 83, 137, 221)), (623, (1,
    1, 1, 3, 23, 15, 111, 223, 83)), (631, (1, 1, 5, 13, 31, 15, 55, 25, 161)), (637, (1, 1, 3, 13, 25, 47, 39, 87,
    257)),
)


def _directions(d: int) -> np.ndarray:
    """v[d, j]: the direction numbers of the first d dimensions as BITS-bit integers (Bratley and Fox's
    recurrence)."""
    v = np.zeros((d, BITS), dtype=np.int64)
    v[0] = 1
    for i, (p, m0) in enumerate(DIRECTIONS[:d - 1], start=1):
        s = len(m0)
        v[i, :s] = m0
        for j in range(s, BITS):
            new = v[i, j - s]
            for k in range(s):
                if (p >> (s - 1 - k)) & 1:
                    new ^= v[i, j - k - 1] << (k + 1)
            v[i, j] = new
    return v << (BITS - 1 - np.arange(BITS))


def _parity(x: np.ndarray) -> np.ndarray:
    return np.bitwise_count(x) & 1


def sobol(d: int, n: int, seed: int) -> np.ndarray:
    """The first n points (n × d, in [0, 1)) of the scrambled Sobol' sequence scipy draws for this seed."""
    if d > len(DIRECTIONS) + 1:
        import warnings

        from scipy.stats import qmc
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance for n not a power of 2
            return qmc.Sobol(d, scramble=True, seed=seed).random(n)
    rng = np.random.default_rng(seed)
    weights = 2 ** np.arange(BITS, dtype=np.int64)
    shift = rng.integers(2, size=(d, BITS), dtype=np.uint32).astype(np.int64) @ weights
    ltm = np.tril(rng.integers(2, size=(d, BITS, BITS), dtype=np.uint32)).astype(np.int64)
    ltm[:, np.arange(BITS), np.arange(BITS)] = 1
    lsm = ltm @ weights[::-1]  # (d, BITS): row p of each matrix as an integer
    v = _directions(d)
    # bit BITS-1-p of a scrambled direction number is the parity of (row p) AND (the number)
    bit = _parity(lsm[:, None, :] & v[:, :, None])  # (d, j, p)
    v = bit @ weights[::-1]
    k = np.arange(n, dtype=np.int64)
    gray = k ^ (k >> 1)
    q = np.broadcast_to(shift, (n, d)).copy()
    for b in range(BITS):
        q ^= ((gray >> b) & 1)[:, None] * v[:, b]
    return q * 2.0 ** -BITS

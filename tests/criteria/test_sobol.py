"""Our scrambled Sobol' points against scipy.stats.qmc.Sobol, which they replace so that a tolerance run does not
import scipy.stats."""
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy.stats import qmc

from synth.analysis.sobol import DIRECTIONS, sobol


@pytest.mark.parametrize("d", [1, 2, 3, 7, 16, 64, 65])
@pytest.mark.parametrize("seed", [0, 20261218])
def test_the_points_are_scipys_bit_for_bit(d, seed):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # n not a power of 2
        for n in (1, 2, 5, 1000):
            theirs = qmc.Sobol(d, scramble=True, seed=seed).random(n)
            assert np.array_equal(sobol(d, n, seed), theirs), (d, seed, n)


def test_the_table_holds_64_dimensions_of_primitive_polynomials_of_rising_degree():
    degrees = [p.bit_length() - 1 for p, _ in DIRECTIONS]
    assert len(DIRECTIONS) == 63 and degrees == sorted(degrees)
    assert all(len(m) == s and all(x % 2 == 1 and x < 2 ** (i + 1) for i, x in enumerate(m))
               for (p, m), s in zip(DIRECTIONS, degrees, strict=True))


def test_tolerance_samples_do_not_import_scipy_stats():
    code = ("import sys, numpy as np\nfrom synth.synthesis.tolerance import box_samples\n"
            "box_samples(np.zeros(3), -np.ones(3), np.ones(3), ['uniform', 'normal', 'uniform'], 100)\n"
            "assert 'scipy.stats' not in sys.modules, 'scipy.stats imported'\n")
    subprocess.run([sys.executable, "-c", code], check=True)

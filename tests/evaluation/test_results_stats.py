"""The success statistics that every results table reports."""

import pytest

from srlab.evaluation.results import wilson_interval


# 95% Wilson score intervals, worked out by hand from
#   centre = (p + z^2 / 2n) / (1 + z^2 / n),  half = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n)
# with z = 1.959964; e.g. 0 of 20: the upper end is z^2 / (n + z^2) = 3.8415 / 23.8415 = 0.1611.
@pytest.mark.parametrize("successes, n, low, high", [
    (0, 20, 0.0, 0.1611),
    (20, 20, 0.8389, 1.0),
    (10, 20, 0.2993, 0.7007),
    (19, 20, 0.7639, 0.9911),
    (1, 10, 0.0179, 0.4042),
])
def test_wilson_interval_matches_known_values(successes, n, low, high):
    assert wilson_interval(successes, n) == (pytest.approx(low, abs=5e-5),
                                             pytest.approx(high, abs=5e-5))


def test_wilson_interval_stays_inside_zero_and_one_exactly():
    assert wilson_interval(0, 20)[0] == 0.0
    assert wilson_interval(20, 20)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.parametrize("successes", [0, 3, 7, 10])
def test_wilson_interval_of_failures_mirrors_that_of_successes(successes):
    low, high = wilson_interval(successes, 20)
    mirrored_low, mirrored_high = wilson_interval(20 - successes, 20)
    assert (low, high) == (pytest.approx(1 - mirrored_high, abs=1e-12),
                           pytest.approx(1 - mirrored_low, abs=1e-12))

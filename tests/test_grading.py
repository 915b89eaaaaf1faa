"""Grading curves against Table I and analytic distributions."""

import numpy as np
import pytest

from sedflow import Grading


def test_table1_is_by_number_at_discrete_radii(table1, table1_measured):
    # The measured specific surfaces of Dexter & Tanner follow from reading F(r) by number with
    # all probability at the tabulated radii: S = 3 (1 - phi) sum p r^2 / sum p r^3.
    for name, (r, F) in table1.items():
        g = Grading.tabulated(r, F)
        p = np.diff(np.concatenate([[0.0], g.cdf]))
        phi, s_meas = table1_measured[name]
        s = 3 * (1 - phi) * np.sum(p * g.radii**2) / np.sum(p * g.radii**3)
        assert s == pytest.approx(s_meas, rel=0.01), name


def test_tabulated_sampling_frequencies(table1):
    r, F = table1["D"]
    g = Grading.tabulated(r, F)
    x = g.sample(200_000, np.random.default_rng(1))
    assert set(np.unique(x)) <= set(r)
    freq = np.array([(x == rk).mean() for rk in r])
    p = np.diff(np.concatenate([[0.0], F]))
    # binomial standard error < 1.1e-3 for every class: 5 sigma
    assert np.abs(freq - p).max() < 5.5e-3


def test_mass_basis_conversion_discrete():
    # equal mass in two classes r and 2r -> 8 times more grains of radius r
    g = Grading.tabulated([1.0, 2.0], [0.5, 1.0], basis="mass")
    assert g.cdf[0] == pytest.approx(8 / 9)


def test_fractal_inverse_cdf_matches_eq9():
    g = Grading.fractal(1e-4, 1e-3, 1.6)
    x = g.sample(100_000, np.random.default_rng(2))
    assert x.min() >= 1e-4 and x.max() <= 1e-3
    for r in (1.5e-4, 3e-4, 6e-4):
        F = (1 - (r / 1e-4) ** -1.6) / (1 - 10 ** -1.6)
        assert (x <= r).mean() == pytest.approx(F, abs=5 * np.sqrt(F * (1 - F) / 1e5))


def test_fractal_mass_basis_half_mass_radius():
    # mass basis: the sampled grains' mass below the radius where F_mass = 1/2 is one half
    g = Grading.fractal(1e-4, 1e-3, 1.6, basis="mass")
    x = g.sample(400_000, np.random.default_rng(3))
    rho = 10 ** -1.6
    r_half = 1e-4 * (1 - 0.5 * (1 - rho)) ** (-1 / 1.6)
    m = x**3
    assert m[x <= r_half].sum() / m.sum() == pytest.approx(0.5, abs=0.01)


def test_lognormal_median_and_moments():
    g = Grading.lognormal(1e-3, 0.3)
    assert g.moments()["median_radius"] == pytest.approx(1e-3, rel=1e-3)
    # <r> = median exp(sigma^2 / 2)
    assert g.moments()["mean_radius"] == pytest.approx(1e-3 * np.exp(0.045), rel=1e-3)


def test_same_seed_same_radii():
    g = Grading.uniform(1.0, 2.0)
    a = g.sample(1000, np.random.default_rng(5))
    b = g.sample(1000, np.random.default_rng(5))
    assert np.array_equal(a, b)


def test_csv(tmp_path):
    p = tmp_path / "g.csv"
    p.write_text("# sieve curve\nradius_m,F\n0.001,0.2\n0.002,1.0\n")
    g = Grading.from_csv(p)
    assert g.radii.tolist() == [0.001, 0.002] and g.cdf[0] == pytest.approx(0.2)


@pytest.mark.parametrize("kwargs, match", [
    (dict(radii=[1.0, 0.5], cumulative=[0.5, 1.0]), "strictly increasing"),
    (dict(radii=[1.0, 2.0], cumulative=[0.5, 0.9]), "non-decreasing from >= 0 to 1"),
    (dict(radii=[1.0, 2.0], cumulative=[0.5, 1.0], basis="volume"), "not one of number, mass"),
])
def test_bad_tabulated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Grading.tabulated(**kwargs)


def test_bad_fractal():
    with pytest.raises(ValueError, match="r_max"):
        Grading.fractal(1e-3, 1e-4, 1.6)

"""First-order convergence in 1/n: Richardson extrapolation from n and 2n, and the segment
count for a requested accuracy (pecfin.analysis.convergence; docs/model.md, Numerics)."""
import pytest

import pecfin
from pecfin.analysis.convergence import converged_point, richardson, segments_for
from pecfin.analysis.points import run_batch
from pecfin.errors import ConfigError


def test_richardson_is_exact_on_its_error_model():
    for q in (1.0, 2.0):
        x = {n: 2.43 - 0.18 / n ** q for n in (6, 12)}
        assert richardson(x[6], x[12], q) == pytest.approx(2.43, rel=1e-14)
    # first order: C = 0.18, |C| / (n X) <= 1 % from n = 0.18 / (0.01 2.43) = 7.4
    x = {n: 2.43 - 0.18 / n for n in (3, 6)}
    assert segments_for(x[3], x[6], 3, 0.01) == 8


def test_richardson_on_the_convergence_table():
    """Speeds at n = 3, 6, 12 (forward, 1.5 Hz): the two extrapolations agree to a small
    fraction of the change they remove, as a first-order error implies."""
    cfg = pecfin.preset("aim2013")
    u3, u6, u12 = (m["speed_m_s"] for m in
                   run_batch([cfg.replace({"fins.segments": n}) for n in (3, 6, 12)]))
    assert u3 < u6 < u12                                  # refining the chain speeds it up
    assert abs(richardson(u6, u12) - richardson(u3, u6)) < 0.25 * (u12 - u6)
    assert 0.5 < (u6 - u3) / (u12 - u6) / 2.0 < 1.5       # successive changes halve


def test_converged_point_meets_its_accuracy_and_checks_it():
    m = converged_point(pecfin.preset("aim2013"), "forward", 1.5, accuracy=0.05, probe=3)
    assert m["segments"] == 6 and m["speed_m_s_error"] <= 0.05
    assert m["speed_m_s"] < m["speed_m_s_limit"] < 1.05 * m["speed_m_s"]
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ConfigError):
            converged_point(pecfin.preset(), "forward", 1.5, accuracy=bad)
    with pytest.raises(ConfigError):
        converged_point(pecfin.preset(), "backward", 1.5)
    with pytest.raises(ConfigError):
        converged_point(pecfin.preset(), "forward", 1.5, probe=40)

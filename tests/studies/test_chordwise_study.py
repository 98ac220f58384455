"""The chordwise study (``pecfin reproduce --study chordwise``,
:mod:`pecfin.studies.cases.chordwise`) on its quick grid: it runs, writes its report and
figures, its command line works, and its numbers obey what the physics requires."""
import csv
import math

import numpy as np
import pytest

from pecfin.app.cases import chordwise as app
from pecfin.app.cli import main


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("chordwise")
    res, paths = app.run(out, quick=True)
    return res, paths, out


def test_report_figures_and_csv_are_written(written):
    res, paths, out = written
    for name in app.FIGURES.values():
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"]({name})" in (out / "report.md").read_text()
    rows = list(csv.DictReader(open(out / "chordwise.csv")))
    nf, ns = len(res.frequencies), len(res.sweep_frequencies)
    assert len(rows) == 2 * nf + len(res.convergence) + ns * (len(res.ratios)
                                                              + len(res.ei_scales))
    two = next(iter(k for k in res.designs if k.startswith("two")))
    speeds = [float(r["speed_m_s"]) for r in rows if r["design"] == two]
    np.testing.assert_allclose(speeds, res.designs[two]["speed"], rtol=1e-9)


def test_cli_writes_the_report(tmp_path, capsys):
    assert main(["reproduce", "--study", "chordwise", "--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "report.md").is_file()
    assert "wrote" in capsys.readouterr().out


def test_every_point_is_steady_and_small_deflection(written):
    """Every speed, period and radius settled; the chord turns by less than 10 deg, the
    small-deflection model's range (docs/model.md §12.1)."""
    res = written[0]
    for d in res.designs.values():
        for k in ("speed", "cot", "turn_period", "turn_radius"):
            assert np.all(np.isfinite(d[k])) and np.all(d[k] > 0), k
    for grid in (res.ratio_grid, res.ei_grid):
        assert np.all(np.isfinite(grid["speed"])) and np.all(grid["speed"] > 0)
    from pecfin.studies.cases.chordwise import largest_rotation
    assert 0 < largest_rotation(res) < math.radians(10.0)


def test_the_second_direction_is_a_small_correction_that_grows_with_frequency(written):
    """The chain and the two-direction fin of the same sheet swim within 3 %, and the
    difference grows with the frequency (the fin's loads, and so its chordwise bending, grow
    with the stroke speed); the chordwise rotation grows with it."""
    res = written[0]
    (_, chain), (_, two) = res.designs.items()
    change = two["speed"] / chain["speed"] - 1
    assert np.all(np.abs(change) < 0.03)
    assert np.all(np.diff(np.abs(change)) > 0) and np.all(np.diff(two["rotation"]) > 0)


def test_a_softer_chord_bends_more_and_a_stiffer_span_swims_faster(written):
    """A chord 100 times softer turns further (E2/E1 = 0.01 against 1); at 1.5 Hz a stiffer EI
    swims faster (the chain's trend at this frequency, Tangorra et al.'s for ray stiffness)."""
    res = written[0]
    assert np.all(np.diff(res.ratio_grid["rotation"], axis=1) < 0)
    assert np.all(np.diff(res.ei_grid["speed"], axis=1) > 0)

"""Every plot function follows matplotlib's guidance for libraries: it draws on the ``ax=``
(or ``fig=``) it is given, makes a pyplot figure only when given none, never changes the
backend, and returns the Figure. The functions are found by introspection and checked
against pecfin._public, so a new one cannot be left out."""
import importlib
import inspect
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

import pecfin
from pecfin import _public
from pecfin.control.loop import ClosedLoopResult
from pecfin.figures import agg_figure

#: the modules whose plot_* / draw_* functions are checked (the app's plots, the case
#: studies', the figures layer's)
MODULES = ("pecfin.app.plotting", "pecfin.app.cases.caudal", "pecfin.app.cases.passive_joint",
           "pecfin.app.cases.chordwise", "pecfin.figures", "pecfin.figures.topview")


@pytest.fixture(scope="module")
def run():
    return pecfin.simulate(pecfin.preset("aim2013"), mode="turn-left", duration=2.5)


def _fit():
    rows = [SimpleNamespace(quantity=q, mode=m, frequency_hz=f)
            for q, m in (("speed_m_s", "forward"), ("turn_radius_m", "turn-left"))
            for f in (1.0, 1.5)]
    v = np.array([0.02, 0.03, 0.1, 0.08])
    return SimpleNamespace(data=rows, observed=v, std=0.1 * v, initial_predicted=1.2 * v,
                           predicted=1.05 * v, estimates={"body.drag_coefficient": 0.4})


def _optimum():
    var = SimpleNamespace(name="actuation.frequency", log=False)
    return SimpleNamespace(scans={var.name: (np.array([1.0, 1.5, 2.0]),
                                             np.array([-0.02, -0.03, -0.025]))},
                           values={var.name: 1.5}, objective=-0.03, variables=[var],
                           objective_name="speed")


def _reproduce():
    rows = [{"formulation": form, "mode": mode, "frequency_hz": f, "speed_m_s": 0.02 * f,
             "turn_period_s": 10 / f, "turn_radius_m": 0.1 / f}
            for form in ("coupled", "paper") for mode in ("forward", "turn-left")
            for f in (1.0, 1.5)]
    data = [{"quantity": "speed_m_s", "frequency_hz": 1.0, "value": 0.021, "std": 0.002}]
    return SimpleNamespace(config=pecfin.preset("aim2013"), formulations=("coupled", "paper"),
                           rows=rows, data=data)


def _caudal():
    f, a = [1.0, 1.5], [20.0, 30.0]
    grid = np.array([[0.02, 0.03], [0.03, 0.04]])
    steer = [{"case": f"case {i}", "direction": d, "radius_m": r, "period_s": 20 * r}
             for i, (d, r) in enumerate(((1, 0.06), (-1, 5.0), (1, 0.3)))]
    return SimpleNamespace(
        tail_frequencies=f, amplitudes=a, speed=grid, speed_blade=0.9 * grid,
        speed_friction=0.8 * grid, speed_former=grid, pectoral_frequencies=[1.0, 1.5],
        pectoral=np.array([0.01, 0.02]), combined=np.array([0.03, 0.05]),
        share={"ratio": [0.2, 0.3]},
        turning=[{"bias_deg": b, "radius_m": 0.5 / b, "period_s": 30 / b} for b in (10, 30)],
        steering=steer,
        interaction={"tow_speeds": [0.0, 0.05], "held": [1e-3, 5e-4], "beating": [1e-3, 5e-4],
                     "reactive": [4e-4, 2e-4], "pectoral_thrust": [2e-4, 1e-4],
                     "free": {"tail alone": {"speed": 0.04, "thrust_free": 3e-4}}})


def _passive():
    f = [0.5, 1.5]
    return SimpleNamespace(
        frequencies=f, designs={"rigid joint, AIM 2013 stroke (ratio 5)": np.array([0.01, 0.02]),
                                "tro2016": np.array([0.02, 0.03])},
        stiffnesses=[1e-4, 1e-3], lengths=[5e-3, 1e-2],
        speed_k=np.array([[0.01, 0.02], [0.02, 0.025]]),
        speed_l=np.array([[0.01, 0.015], [0.02, 0.021]]),
        stroke={1.5: (np.linspace(0, 1, 5), np.linspace(0, 1, 5), np.linspace(0, 0.5, 5))})


def _chordwise():
    f = (0.5, 1.5)
    curve = {k: np.array([1.0, 2.0]) for k in ("speed", "cot", "turn_period", "turn_radius",
                                                "rotation")}
    grid = {k: np.array([[1.0, 2.0]]) for k in ("speed", "cot", "rotation")}
    return SimpleNamespace(frequencies=f, designs={"chain": curve, "two directions": curve},
                           ratios=(0.1, 1.0), ei_scales=(0.5, 2.0), sweep_frequencies=(1.5,),
                           ratio_grid=grid, ei_grid=grid)


def _loop(run):
    t = run.t[::10]
    n = t.size
    cmds = {p: np.column_stack([np.full(n, 1.5), np.full(n, 0.1), np.full(n, 1.2)])
            for p in run.parts}
    return ClosedLoopResult(t, run.state[::10], run.model.layout, cmds,
                            np.where(t > 0.5, 0.3, np.nan), "duration")


#: function name -> (the result it draws, extra arguments, the axes it takes (None: one))
CASES = {
    "pecfin.app.plotting.plot_run": (lambda r: r, {}, 4),
    "pecfin.app.plotting.plot_fin_shapes": (lambda r: r, {}, 2),
    "pecfin.app.plotting.plot_fit": (lambda r: _fit(), {}, 2),
    "pecfin.app.plotting.plot_optimum": (lambda r: _optimum(), {}, 1),
    "pecfin.app.plotting.plot_quantity": (lambda r: _reproduce(), {"quantity": "speed_m_s"},
                                          None),
    "pecfin.app.plotting.plot_closed_loop": (_loop, {}, 2),
    "pecfin.app.cases.caudal.plot_speed": (lambda r: _caudal(), {}, 2),
    "pecfin.app.cases.caudal.plot_bias": (lambda r: _caudal(), {}, None),
    "pecfin.app.cases.caudal.plot_steering": (lambda r: _caudal(), {}, 2),
    "pecfin.app.cases.caudal.plot_interaction": (lambda r: _caudal(), {}, None),
    "pecfin.app.cases.passive_joint.plot_speed": (lambda r: _passive(), {}, 2),
    "pecfin.app.cases.passive_joint.plot_optimum": (lambda r: _passive(), {}, 4),
    "pecfin.app.cases.passive_joint.plot_stroke": (lambda r: _passive(), {}, None),
    "pecfin.app.cases.chordwise.plot_figs": (lambda r: _chordwise(), {}, 3),
    "pecfin.app.cases.chordwise.plot_sweeps": (lambda r: _chordwise(), {}, 4),
}
#: the plot functions that are not of the kind above, each tested on its own below
OTHERS = {"pecfin.app.plotting.reproduce_figures", "pecfin.app.plotting.plot_figures",
          "pecfin.figures.topview.draw_frame"}


#: functions taking ``ax`` that draw nothing themselves
HELPERS = {"subplots", "plot_doc"}


def _plot_functions():
    found = set()
    for mod in MODULES:
        m = importlib.import_module(mod)
        for name, obj in vars(m).items():
            if (inspect.isfunction(obj) and obj.__module__ == mod and name not in HELPERS
                    and not name.startswith("_") and (name.startswith(("plot", "draw"))
                         or "ax" in inspect.signature(obj).parameters)):
                found.add(f"{mod}.{name}")
    return found


def test_every_plot_function_is_covered_and_public_ones_are_listed():
    found = _plot_functions()
    assert found == set(CASES) | OTHERS
    public = set()
    for mod, names in _public.MODULES.items():
        for n in names or ():
            obj = getattr(importlib.import_module(mod), n)
            if inspect.isfunction(obj) and n not in HELPERS and (n.startswith(("plot", "draw"))
                                            or "ax" in inspect.signature(obj).parameters):
                public.add(f"{obj.__module__}.{obj.__name__}")     # re-exports: where defined
    assert public <= found, public - found


def _function(name):
    mod, fn = name.rsplit(".", 1)
    return getattr(importlib.import_module(mod), fn)


def _call(name, run, **kw):
    make, extra, _ = CASES[name]
    return _function(name)(make(run), **extra, **kw)


def _drawn(ax):
    return len(ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.containers)


@pytest.mark.parametrize("name", sorted(CASES))
def test_plot_draws_on_the_given_axes(name, run):
    import matplotlib.pyplot as plt
    backend = matplotlib.get_backend()
    before = plt.get_fignums()
    n = CASES[name][2]
    fig = agg_figure(figsize=(8, 6))
    axes = fig.subplots(1, n or 1, squeeze=False).ravel()
    got = _call(name, run, ax=axes[0] if n is None else axes)
    assert got is fig
    assert all(_drawn(a) > 0 for a in axes)
    assert plt.get_fignums() == before and matplotlib.get_backend() == backend
    assert tuple(fig.get_size_inches()) == (8, 6)          # the caller's figure kept its size
    if n is not None and n > 1:
        with pytest.raises(pecfin.ConfigError, match="ax"):
            _call(name, run, ax=axes[:-1])


@pytest.mark.parametrize("name", sorted(CASES))
def test_plot_without_axes_makes_a_pyplot_figure(name, run, tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    backend = matplotlib.get_backend()
    fig = _call(name, run)
    try:
        assert isinstance(fig, Figure) and fig.number in plt.get_fignums()
        assert fig.canvas.manager is not None            # fig.show() can show it
        assert matplotlib.get_backend() == backend
    finally:
        plt.close(fig)
    # a writer's figure: no pyplot, sized by the plot (an agg_figure made without a size),
    # saved
    before = plt.get_fignums()
    takes_fig = "fig" in inspect.signature(_function(name)).parameters
    writer = agg_figure()
    got = _call(name, run, path=tmp_path / "f.png",
                **({"fig": writer} if takes_fig else {"ax": writer.subplots()}))
    assert got is writer and writer.canvas.manager is None and plt.get_fignums() == before
    assert (tmp_path / "f.png").stat().st_size > 0
    if takes_fig:
        assert tuple(writer.get_size_inches()) != tuple(matplotlib.rcParams["figure.figsize"])


def test_result_plot_takes_axes_and_shows_by_pyplot(run):
    import matplotlib.pyplot as plt
    fig = agg_figure()
    axes = fig.subplots(2, 2)
    assert run.plot("run", ax=axes) is fig
    shown = run.plot("fin_shapes")
    try:
        assert shown.number in plt.get_fignums()
    finally:
        plt.close(shown)
    loop = _loop(run)
    fig2 = agg_figure()
    assert loop.plot(ax=fig2.subplots(1, 2)) is fig2


def test_reproduce_figures_and_the_writer(tmp_path):
    import matplotlib.pyplot as plt
    from pecfin.app import plotting
    fig = agg_figure()
    axes = fig.subplots(1, 3)
    figs = plotting.reproduce_figures(_reproduce(), ax=axes)
    assert list(figs) == list(plotting.FIGURES) and all(f is fig for f in figs.values())
    assert all(_drawn(a) for a in axes)
    before = plt.get_fignums()
    paths = plotting.plot_figures(_reproduce(), tmp_path)
    assert plt.get_fignums() == before and all((tmp_path / p).is_file() for p in paths.values())


def test_draw_frame_draws_on_the_given_axes(run):
    from pecfin.figures.topview import draw_frame
    fig = agg_figure()
    ax = fig.subplots()
    draw_frame(ax, run.model, run.state[-1], run.t[-1])
    assert _drawn(ax) > 0


def test_labels_name_their_quantity(run):
    """No axis label is a bare unit ("[%]", "[deg]"); the optimiser's figure shows the speed
    (positive, in m/s), not the objective's negative; the steering figure is linear."""
    import matplotlib.pyplot as plt
    figs = [_call(name, run, **({} if CASES[name][2] is None else {"fig": agg_figure()}))
            for name in CASES]
    try:
        for fig in figs:
            for ax in fig.axes:
                for label in (ax.get_xlabel(), ax.get_ylabel()):
                    assert not label.strip().startswith("["), label
        opt = _call("pecfin.app.plotting.plot_optimum", run, fig=agg_figure())
        ax = opt.axes[0]
        assert "speed" in ax.get_ylabel() and "[m/s]" in ax.get_ylabel()
        assert np.allclose(ax.lines[0].get_ydata(), [0.02, 0.03, 0.025])
        steer = _call("pecfin.app.cases.caudal.plot_steering", run, fig=agg_figure())
        assert all(a.get_xscale() == "linear" for a in steer.axes)
        assert "radius" in steer.axes[0].get_xlabel()
    finally:
        plt.close("all")

"""pyfc.plot writes valid PNGs, one set per run / comparison, named by agent and order."""
import os

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="matplotlib not installed (pip install 'pyfc[plot]')")

from pyfc.plot import _reduce, plot_compare, plot_run  # noqa: E402
from pyfc.sim import Result  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def synthetic(quantizer="hysteresis", steps=200, N=3, n=2, M=5, dt=0.05, theta_zero=False):
    rng = np.random.default_rng(0)
    t = np.arange(steps + 1) * dt
    yr = 2.0 + 0.0 * t
    x = np.empty((steps + 1, N, n))
    for i in range(N):
        x[:, i, 0] = 2.0 + (0.5 + 0.1 * i) * np.exp(-t) * np.cos(t)
        for k in range(1, n):
            x[:, i, k] = np.gradient(x[:, i, k - 1], t)
    u = -np.exp(-t[:-1])[:, None] * (1.0 + np.arange(N))[None, :] + 0.01 * rng.standard_normal((steps, N))
    qu = u.copy() if quantizer == "none" else np.round(u * 4) / 4
    theta = np.zeros((steps + 1, N, n, M))
    if not theta_zero:
        theta[:, :, n - 1, :] = 0.2 + 0.1 * (1 - np.exp(-t))[:, None, None] * np.arange(M)[None, None, :]
    lam = np.repeat((0.2 + 0.05 * (1 - np.exp(-t)))[:, None, None], N, axis=1).repeat(n, axis=2)
    return Result(scenario="synthetic", quantizer=quantizer, dt=dt, t=t, x=x, u=u, qu=qu, theta=theta,
                  lam=lam, yr=yr, steps=steps, planned_steps=steps, failure=None)


def assert_pngs(paths, outdir, expected):
    assert sorted(os.path.basename(p) for p in paths) == sorted(expected)
    assert sorted(os.listdir(outdir)) == sorted(expected)
    for p in paths:
        with open(p, "rb") as f:
            data = f.read()
        assert data[:8] == PNG_SIGNATURE, p
        assert len(data) > 5000, p  # a real figure, not an empty canvas


@pytest.mark.parametrize("n", [2, 3])
def test_plot_run_writes_one_png_per_figure(tmp_path, n):
    out = tmp_path / "new" / "dir"  # created on demand
    paths = plot_run(synthetic(n=n), str(out))
    expected = (["outputs.png", "theta.png", "control.png"] + [f"states_x{k}.png" for k in range(2, n + 1)]
                + [f"lambda_{q}.png" for q in range(1, n + 1)])
    assert_pngs(paths, out, expected)


def test_plot_run_skips_theta_when_all_zero_and_handles_unquantized(tmp_path):
    paths = plot_run(synthetic(quantizer="none", theta_zero=True), str(tmp_path))
    assert_pngs(paths, tmp_path, ["outputs.png", "states_x2.png", "lambda_1.png", "lambda_2.png", "control.png"])


def test_plot_compare_one_control_figure_per_agent(tmp_path):
    results = {q: synthetic(quantizer=q, N=4) for q in ("hysteresis", "log", "none")}
    paths = plot_compare(results, str(tmp_path))
    assert_pngs(paths, tmp_path, [f"control_agent{i}.png" for i in range(1, 5)] + ["outputs_compare.png"])


def test_reduce_keeps_every_jump_of_a_held_signal():
    k = np.arange(100_000)
    t = k * 0.01
    q = np.floor(k / 37.0)  # 2,703 jumps: more than fits as raw samples, exact as change points
    tt, qq, style = _reduce(t, q, max_points=20_000, step=True)
    assert style == "steps-post" and len(qq) <= 20_000
    # rebuild the held signal from the change points: identical to the original
    rebuilt = qq[np.searchsorted(tt, t, side="right") - 1]
    np.testing.assert_array_equal(rebuilt, q)


def test_reduce_envelope_keeps_extremes():
    t = np.linspace(0.0, 1.0, 100_001)
    y = np.sin(40 * t)
    y[54_321] = 5.0  # a single-sample spike must survive
    tt, yy, style = _reduce(t, y, max_points=2_000)
    assert style == "default" and len(yy) <= 2_100
    assert yy.max() == 5.0 and yy.min() == y.min()
    assert np.all(np.diff(tt) > 0)


def test_plot_run_draws_a_decimated_record(tmp_path):
    from pyfc import scenario
    from pyfc.sim import simulate

    r = simulate(scenario.load("example1"), duration=3.01, record_every=7)  # the last sample off the grid
    assert len(r.u) == len(r.t_u) and r.t_u[-1] < r.t[-1]
    paths = plot_run(r, str(tmp_path))
    assert_pngs(paths, tmp_path, ["outputs.png", "states_x2.png", "theta.png", "lambda_1.png", "lambda_2.png",
                                  "control.png"])


# ----------------------------------------------------------------------------- readable figures (issue 14)

from pyfc.plot import compare_figures, run_figures, settled_limits, zoom_window  # noqa: E402


def spiky(quantizer="hysteresis", steps=20_000, dt=0.01, peak=12.3, t_peak=0.4):
    """A 200 s run: y_1 and u_1 spike to `peak` at t_peak, then settle to a small oscillation; q(u) switches."""
    r = synthetic(quantizer=quantizer, steps=steps, N=2, n=2, dt=dt)
    t = r.t
    k = int(round(t_peak / dt))
    bump = peak * np.exp(-(((t - t_peak) / 0.3) ** 2))
    for i in range(2):
        r.x[:, i, 0] = 2.0 + 0.05 * np.sin(0.7 * t + i) + (bump if i == 0 else 0.0)
        r.x[k, i, 0] = 2.0 + 0.05 * np.sin(0.7 * t[k] + i) + (peak if i == 0 else 0.0)
    tu = t[:-1]
    u = 0.1 + 0.01 * np.sin(2 * np.pi * 1.3 * tu)[:, None] + np.zeros((1, 2))
    u[:, 0] += bump[:-1]
    u[k, 0] = peak
    r.u = u
    r.qu = u.copy() if quantizer == "none" else np.round(u / 0.008) * 0.008
    return r


def figures(gen):
    return dict(gen)


def zoom_axes(fig):
    return [ax for ax in fig.axes if ax.get_title().startswith("zoom")]


def full_axes(fig):
    return [ax for ax in fig.axes if not ax.get_title().startswith("zoom") and ax.get_ylabel() != "jumps/s"]


def notes(ax):
    return [tx.get_text() for tx in ax.texts if "clipped" in tx.get_text()]


def test_y_range_comes_from_the_settled_part_and_the_clipped_peak_is_named():
    r = spiky()
    figs = figures(run_figures(r))
    (ax,) = figs["outputs.png"].axes
    lo, hi = ax.get_ylim()
    settled = r.t >= 0.1 * r.t[-1]
    y = r.x[:, :, 0]
    assert hi < 12.3 / 2, "the spike must not set the scale"
    assert lo <= y[settled].min() and hi >= y[settled].max(), "the settled range is shown whole"
    assert (hi - lo) < 4 * (y[settled].max() - y[settled].min()), "the settled part fills the panel"
    (note,) = notes(ax)
    true_max = y.max()
    assert f"initial peak {true_max:.3g}" in note and "$y_{1}$" in note and "t = 0.4 s" in note
    assert true_max > 14.0 - 0.1  # 2 + 12.3 + the oscillation: the note names the true max, not the limit


def test_a_panel_without_a_spike_is_not_clipped():
    r = spiky(peak=0.0)
    figs = figures(run_figures(r))
    (ax,) = figs["outputs.png"].axes
    lo, hi = ax.get_ylim()
    assert lo <= r.x[:, :, 0].min() and hi >= r.x[:, :, 0].max() and not notes(ax)


def test_settled_limits_clip_both_sides_and_keep_small_excursions():
    t = np.linspace(0.0, 100.0, 10_001)
    y = np.sin(t)
    y[5] = 40.0
    y[9] = -30.0
    (lo, hi), clipped = settled_limits([(t, y, "y")], 0.0, 100.0)
    assert -1.2 < lo < -1.0 and 1.0 < hi < 1.2
    assert sorted((side, v) for side, v, _, _ in clipped) == [(-1, -30.0), (1, 40.0)]
    y[5], y[9] = 1.3, -1.0  # a transient only a little beyond the settled range: shown, not clipped
    (lo, hi), clipped = settled_limits([(t, y, "y")], 0.0, 100.0)
    assert clipped == [] and hi >= 1.3


def _drawn_switches(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert line.get_drawstyle() == "steps-post"
    x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    a, b = ax.get_xlim()
    inside = (x[1:] > a) & (x[1:] < b)
    return int(np.count_nonzero((y[1:] != y[:-1]) & inside))


def _title_window(ax):
    import re
    a, b = (float(v) for v in re.search(r"t = ([\d.]+)–([\d.]+) s", ax.get_title()).groups())
    return a, b


def test_control_zoom_shows_individual_switches_in_the_steady_state():
    r = spiky()
    fig = figures(run_figures(r))["control.png"]
    zooms, fulls = zoom_axes(fig), full_axes(fig)
    assert len(zooms) == 2 and len(fulls) == 2
    T = r.t[-1]
    for i, (ax, axz) in enumerate(zip(fulls, zooms)):
        a, b = axz.get_xlim()
        assert a >= 0.9 * T and b == pytest.approx(T) and b - a <= 0.05 * T, (a, b)
        n = _drawn_switches(axz, f"$q(u_{{{i + 1}}})$")
        assert n >= 10
        assert f"{n} switches" in axz.get_title()
        ta, tb = _title_window(axz)
        assert ta == pytest.approx(a, abs=0.01) and tb == pytest.approx(b, abs=0.01)
        # the full panel: whole horizon, y-range from the settled part, spike of agent 1 clipped and named
        assert ax.get_xlim() == pytest.approx((0.0, T))
        if i == 0:
            assert ax.get_ylim()[1] < 1.0 and f"initial peak {r.u[:, 0].max():.3g}" in notes(ax)[0]


def test_zoom_window_counts_switches_and_falls_back_without_them():
    t = np.arange(50_000) * 0.01
    q = np.floor(t * 4.0)  # a switch every 0.25 s
    a, b, n = zoom_window(t, 500.0, q, 0.01)
    assert n == 20 and b == 500.0 and 494.0 < a < 495.25
    a, b, n = zoom_window(t, 500.0, np.zeros_like(t), 0.01)  # never switches: the last 1 %
    assert n == 0 and a == pytest.approx(495.0)
    a, b, n = zoom_window(t, 500.0, None, 0.01)
    assert n == 0 and a == pytest.approx(495.0)
    q = np.floor(t / 200.0)  # switches at 200 and 400 s only, none in the last 10 %: the last 1 %
    a, b, n = zoom_window(t, 500.0, q, 0.01)
    assert n == 0 and a == pytest.approx(495.0)
    q = (t >= 300.0) * 1.0 + (t >= 460.0) + (t >= 480.0)  # rare switches: back to them, not before 90 %
    a, b, n = zoom_window(t, 500.0, q, 0.01)
    assert n == 2 and 450.0 <= a < 460.0
    q = np.floor(t * 4.0)
    q[-1000:] = np.nan  # a run that blew up at 490 s: its non-finite tail holds no switches,
    a, b, n = zoom_window(t, 500.0, q, 0.01)  # the window reaches back to the 20 before it
    assert n == 20 and 484.75 < a < 485.0
    q = np.floor(t / 0.02)  # a switch every other sample: still about 20 of them, over 20+ periods
    a, b, n = zoom_window(t, 500.0, q, 0.01)
    assert 20 <= n <= 21 and b - a >= 0.2


def test_compare_control_figures_zoom_each_quantizer():
    from pyfc import scenario
    from pyfc.sim import simulate

    results = {q: simulate(scenario.load("example1"), duration=60.0, quantizer=q) for q in ("log", "hysteresis")}
    figs = figures(compare_figures(results))
    assert sorted(figs) == ["control_agent1.png", "control_agent2.png", "control_agent3.png", "outputs_compare.png"]
    fig = figs["control_agent1.png"]
    zooms = zoom_axes(fig)
    assert len(zooms) == 2
    for q, axz in zip(("log", "hysteresis"), zooms):
        r = results[q]
        a, b = axz.get_xlim()
        assert a >= 0.9 * 60.0 and b == pytest.approx(r.t[-1])
        assert _drawn_switches(axz, "$q(u_{1})$") >= 10
        # the drawn steps are the record's: q(u_1) at each drawn step equals the record's value then
        (line,) = [ln for ln in axz.get_lines() if ln.get_label() == "$q(u_{1})$"]
        x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        j = np.searchsorted(r.t_u, x[:-1], side="right") - 1
        np.testing.assert_array_equal(y[:-1], r.qu[j, 0])


def test_jump_rate_strip_counts_every_jump_of_the_transmitted_signal():
    from matplotlib.patches import StepPatch

    from pyfc.plot import jump_rate

    r = spiky()
    s = r.qu[:, 0]
    total = int(np.count_nonzero(np.abs(np.diff(s)) > 1e-6))
    rate, edges, n = jump_rate(r.t_u, r.t[-1], s)
    assert n == total > 100 and len(rate) == 100
    assert np.sum(rate * np.diff(edges)) == pytest.approx(total)
    fig = figures(run_figures(r))["control.png"]
    strips = [ax for ax in fig.axes if ax.get_ylabel() == "jumps/s"]
    assert len(strips) == 2
    (patch,) = [p for p in strips[0].patches if isinstance(p, StepPatch)]
    values, e, _ = patch.get_data()
    assert np.sum(values * np.diff(e)) == pytest.approx(total)
    assert any(f"{total} jumps" in tx.get_text() for tx in strips[0].texts)

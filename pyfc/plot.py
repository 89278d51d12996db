"""PNG figures of a run, like Figures 2-19 of Liu, Ma & Wang (Actuators 2025, 14, 552).

``plot_run(result, outdir)`` draws one run (outputs, states, fuzzy estimates, lambda estimates,
control inputs); ``plot_compare(results, outdir)`` draws the quantizer comparison (the paper's
Figs 7-9 / 17-19: u_i and q(u_i), Log-quantizer above, hysteresis quantizer below).

Needs matplotlib (``pip install 'pyfc[plot]'``); importing this module without it raises
ImportError, which the CLI turns into a clear message.  Only the non-interactive Agg canvas is
used (figures are built with ``matplotlib.figure.Figure``, not pyplot), so the caller's pyplot
backend and state are left alone.

Long runs: a line with more than ``MAX_POINTS`` samples is reduced before drawing, faithfully:
a piecewise-constant signal (q(u)) is kept exactly by its change points, drawn with
``drawstyle="steps-post"``; anything else becomes a min/max envelope per bin (each bin keeps its
extreme samples in time order), which at figure resolution looks the same as the full line and
still shows every spike. A run recorded with ``record_every`` K > 1 holds only every K-th sample
(and the last): the figures draw those samples, so spikes between them are not shown.

Readable at a glance: every time-series panel takes its y-range from the settled part (the samples
after the first SETTLE_FRACTION of the horizon, padded), so that an initial spike does not flatten
the rest; a clipped spike is marked by an arrow and the note "initial peak V of LINE at t = T s,
clipped" ("initial minimum" below; V is the true extreme). Control panels (u_i and q(u_i)) have
a zoom beside them: a short window at the end of the run, chosen from the record to hold about
ZOOM_SWITCHES switches of q(u_i), drawn as steps, with its span and switch count in its title
(``zoom_window``); and a strip under them with the jumps per second of q(u_i) over the whole run
(``jump_rate``), which stays readable where 500 s of switching fill the signal's panel in.
``run_figures`` / ``compare_figures`` yield the Figure objects (for tests and notebooks).
"""
from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 120
MAX_POINTS = 20_000  # per drawn line, after reduction
SETTLE_FRACTION = 0.1  # the settled part: t >= t_0 + 10 % of the horizon, where y-ranges come from
PAD = 0.08  # of the settled span, above and below
CLIP_RATIO = 0.5  # a transient going further than half the settled span beyond it is clipped
ZOOM_SWITCHES = 20  # the control zoom reaches back to about this many switches of q(u)
ZOOM_MIN_PERIODS = 20  # and is at least this many control periods long
ZOOM_MAX_FRACTION = 0.1  # and at most the last 10 % of the horizon
ZOOM_DEFAULT_FRACTION = 0.01  # without switches there: the last 1 %
RATE_BINS = 100  # the jump-rate strip under each full control panel: jumps per second in 100 bins
_QNAME = {"hysteresis": "hysteresis quantizer (proposed)", "log": "Log-quantizer", "none": "unquantized"}


# ----------------------------------------------------------------------------- data reduction

def _envelope(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Min/max per bin, each bin's two extremes in time order, plus the last sample."""
    n = len(y)
    bins = max(1, max_points // 2)
    size = int(np.ceil(n / bins))
    nb = n // size
    body = y[: nb * size].reshape(nb, size)
    base = np.arange(nb) * size
    imin = base + np.argmin(body, axis=1)
    imax = base + np.argmax(body, axis=1)
    idx = np.sort(np.concatenate([imin, imax, np.arange(nb * size, n), [0, n - 1]]))
    idx = np.unique(idx)
    return t[idx], y[idx]


def _reduce(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS, step: bool = False):
    """(t, y, drawstyle) to draw; exact for piecewise-constant ``step`` signals with few changes."""
    t, y = np.asarray(t), np.asarray(y)
    if len(y) <= max_points or not np.all(np.isfinite(y)):
        return t, y, ("steps-post" if step else "default")
    if step:
        change = np.flatnonzero(y[1:] != y[:-1]) + 1
        if len(change) + 2 <= max_points:
            idx = np.concatenate([[0], change, [len(y) - 1]])
            return t[idx], y[idx], "steps-post"
    tt, yy = _envelope(t, y, max_points)
    return tt, yy, "default"


def _held(t_s: np.ndarray, t_end: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A signal held from each sample time t_s[k] to the next, the last one until t_end."""
    s = np.asarray(s)
    if len(s) == 0:
        return t_s[:0], s
    return np.append(t_s, t_end), np.append(s, s[-1])


# ----------------------------------------------------------------------------- y-range from the settled part

def _series(ax) -> list:
    """The (t, y, label) of every line drawn on ax through _line, for the y-range."""
    if not hasattr(ax, "_pyfc_series"):
        ax._pyfc_series = []
    return ax._pyfc_series


def settled_limits(series, t_start: float, t_end: float):
    """(ylim, clipped) for the lines ``series`` [(t, y, label), ...] over [t_start, t_end].

    The range is that of the settled part, the samples at t >= t_start + SETTLE_FRACTION of the
    horizon, padded by PAD of its span. A side where the transient goes further than CLIP_RATIO of
    that span beyond it is clipped, and ``clipped`` lists it as (side, value, t, label), side +1 for
    a peak above, -1 below; a smaller excursion is shown whole. ylim is None with no finite sample.
    """
    t_settled = t_start + SETTLE_FRACTION * (t_end - t_start)
    s_lo = s_hi = f_lo = f_hi = None
    for t, y, label in series:
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        ok = np.isfinite(y)
        if not ok.any():
            continue
        late = ok & (t >= t_settled)
        if late.any():
            lo, hi = float(y[late].min()), float(y[late].max())
            s_lo = lo if s_lo is None else min(s_lo, lo)
            s_hi = hi if s_hi is None else max(s_hi, hi)
        yk = np.where(ok, y, np.nan)
        k_lo, k_hi = int(np.nanargmin(yk)), int(np.nanargmax(yk))
        if f_lo is None or y[k_lo] < f_lo[0]:
            f_lo = (float(y[k_lo]), float(t[k_lo]), label)
        if f_hi is None or y[k_hi] > f_hi[0]:
            f_hi = (float(y[k_hi]), float(t[k_hi]), label)
    if f_lo is None:
        return None, []
    if s_lo is None:  # nothing after the transient (a run stopped early): the whole range
        s_lo, s_hi = f_lo[0], f_hi[0]
    span = s_hi - s_lo
    if span <= 0.0:
        span = abs(s_hi) * 0.1 or 1.0
    lo, hi = s_lo - PAD * span, s_hi + PAD * span
    clipped = []
    if f_hi[0] > s_hi + CLIP_RATIO * span:
        clipped.append((1, *f_hi))
    else:
        hi = max(hi, f_hi[0] + PAD * span)
    if f_lo[0] < s_lo - CLIP_RATIO * span:
        clipped.append((-1, *f_lo))
    else:
        lo = min(lo, f_lo[0] - PAD * span)
    return (lo, hi), clipped


def _num(v: float) -> str:
    return f"{v:.3g}"


def _settle_ylim(ax, t_start: float, t_end: float) -> None:
    """Set ax's y-range from its lines' settled part; mark a clipped transient peak with a note."""
    ylim, clipped = settled_limits(_series(ax), t_start, t_end)
    if ylim is None:
        return
    ax.set_ylim(*ylim)
    width = (t_end - t_start) or 1.0
    for side, value, t_pk, label in clipped:
        who = f" of {label}" if label else ""
        kind = "peak" if side > 0 else "minimum"
        note = f"initial {kind} {_num(value)}{who} at t = {_num(t_pk)} s, clipped"
        xf = (t_pk - t_start) / width
        ax.annotate(note, xy=(t_pk, ylim[1] if side > 0 else ylim[0]), xycoords="data",
                    xytext=(min(max(xf, 0.0) + 0.04, 0.45), 0.82 if side > 0 else 0.18),
                    textcoords="axes fraction", ha="left", va="center", fontsize="x-small", color="0.25",
                    arrowprops=dict(arrowstyle="->", color="0.35", lw=0.8), annotation_clip=False,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7", alpha=0.9))


# ----------------------------------------------------------------------------- figure helpers

def _figure(rows: int = 1, cols: int = 1, height: float | None = None, sharex: bool = True,
            width: float = 8.0, width_ratios=None):
    fig = Figure(figsize=(width, height if height is not None else (4.2 if rows == 1 else 2.6 * rows + 0.6)),
                 dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False,
                        gridspec_kw=None if width_ratios is None else {"width_ratios": width_ratios})
    return fig, [ax for row in axes for ax in row]


def _save(fig, outdir: str, name: str, written: list[str]) -> None:
    path = os.path.join(outdir, name)
    fig.savefig(path, dpi=DPI)
    fig.clear()
    written.append(path)


def _tag(result) -> str:
    s = f"{result.scenario}, {_QNAME.get(result.quantizer, result.quantizer)}"
    if result.failure:
        s += " (stopped early)"
    return s


def _line(ax, t, y, step=False, **kw):
    _series(ax).append((np.asarray(t), np.asarray(y), kw.get("label")))
    tt, yy, ds = _reduce(t, y, step=step)
    return ax.plot(tt, yy, drawstyle=ds, **kw)


def _finish(ax, t, ylabel: str, xlabel: bool = True, legend: bool = True, ncol: int = 1) -> None:
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel("time (s)")
    if len(t):
        t0, t1 = float(t[0]), float(t[-1] if t[-1] > t[0] else t[0] + 1.0)
        ax.set_xlim(t0, t1)
        _settle_ylim(ax, t0, t1)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize="small", ncol=ncol, framealpha=0.85)


# ----------------------------------------------------------------------------- control: full horizon + zoom

def zoom_window(t_u: np.ndarray, t_end: float, q: np.ndarray | None, period: float) -> tuple[float, float, int]:
    """(a, b, switches): a short steady-state window at the end of the record where q's switches are seen.

    The window ends at the record's end and reaches back to the ZOOM_SWITCHES-th last switch of q
    (a little before it), so that it shows about that many switches, drawn as steps; at least
    ZOOM_MIN_PERIODS control periods long, and within the settled part (t >= SETTLE_FRACTION of
    the horizon) and the last ZOOM_MAX_FRACTION of it. Without switches there (or without q):
    the last ZOOM_DEFAULT_FRACTION of the horizon. switches counts those inside [a, b].
    """
    t_u = np.asarray(t_u, dtype=float)
    t0 = float(t_u[0]) if len(t_u) else 0.0
    horizon = max(t_end - t0, 0.0)
    earliest = t0 + max(SETTLE_FRACTION, 1.0 - ZOOM_MAX_FRACTION) * horizon
    shortest = min(ZOOM_MIN_PERIODS * period, t_end - earliest)
    sw_t = np.empty(0)
    if q is not None and len(q) > 1:
        q = np.asarray(q, dtype=float)
        ok = np.isfinite(q[1:]) & np.isfinite(q[:-1])  # a run stopped early may end in inf / nan
        sw_t = t_u[np.flatnonzero(ok & (q[1:] != q[:-1])) + 1]  # the times q takes a new value
    late = sw_t[sw_t >= earliest]
    if len(late):
        first = max(len(late) - ZOOM_SWITCHES, 0)
        k = late[first]  # a little before it, but after the switch before it
        margin = 0.05 * (t_end - k) + period
        if first > 0:
            margin = min(margin, 0.5 * (k - late[first - 1]))
        length = t_end - k + margin
    else:
        length = ZOOM_DEFAULT_FRACTION * horizon
    length = min(max(length, shortest), t_end - earliest)
    a = t_end - length
    return a, t_end, int(np.count_nonzero((sw_t > a) & (sw_t <= t_end)))


def _fmt_window(a: float, b: float) -> str:
    length = b - a
    d = max(0, int(np.ceil(-np.log10(length))) + 2) if length > 0 else 2
    return f"{a:.{d}f}–{b:.{d}f} s"


def _control_axes(ax, ax_zoom, result, i: int, title: str | None = None) -> None:
    """u_i (a line) and q(u_i) (held, steps-post) of agent i: the whole run on ax, a zoom on ax_zoom.

    The zoom is a short window at the end (zoom_window), with u_i and q(u_i) both drawn as the
    held signals they are; its span and the switches of q(u_i) it holds are stated in its title,
    and the span is shaded on the full panel.
    """
    t_u, t_end = result.t_u, float(result.t[-1])  # u[k] holds from t_u[k] (every K-th sample when decimated)
    quant = result.quantizer != "none"
    tu, u = _held(t_u, t_end, result.u[:, i])
    _line(ax, tu, u, step=False, color="C0", lw=1.0, label=f"$u_{{{i + 1}}}$")
    if quant:
        tq, q = _held(t_u, t_end, result.qu[:, i])
        _line(ax, tq, q, step=True, color="C3", lw=0.9, alpha=0.85, label=f"$q(u_{{{i + 1}}})$")
    if title:
        ax.set_title(title, fontsize="medium")
    if len(t_u) == 0:
        return
    period = result.dt * max(int(getattr(result, "record_every", 1) or 1), 1)
    a, b, n_sw = zoom_window(t_u, t_end, result.qu[:, i] if quant else None, period)
    j = max(int(np.searchsorted(t_u, a, side="right")) - 1, 0)  # the sample held at a
    zt, zu = _held(t_u[j:], t_end, result.u[j:, i])
    zt = zt.copy()
    zt[0] = max(zt[0], a)
    ax_zoom.plot(zt, zu, drawstyle="steps-post", color="C0", lw=1.0, label=f"$u_{{{i + 1}}}$")
    lines = [zu]
    if quant:
        _, zq = _held(t_u[j:], t_end, result.qu[j:, i])
        ax_zoom.plot(zt, zq, drawstyle="steps-post", color="C3", lw=1.2, label=f"$q(u_{{{i + 1}}})$")
        lines.append(zq)
    ax_zoom.set_xlim(a, b)
    vals = np.concatenate(lines)
    vals = vals[np.isfinite(vals)]
    if len(vals):
        lo, hi = float(vals.min()), float(vals.max())
        span = (hi - lo) or (abs(hi) * 0.1 or 1.0)
        ax_zoom.set_ylim(lo - PAD * span, hi + PAD * span)
    what = f"{n_sw} switches of $q(u_{{{i + 1}}})$" if quant else "steady state"
    ax_zoom.set_title(f"zoom: t = {_fmt_window(a, b)}\n{what}", fontsize="small")
    ax_zoom.grid(True, alpha=0.3)
    ax_zoom.tick_params(axis="x", labelsize="small")
    ax_zoom.ticklabel_format(axis="x", useOffset=False)
    ax.axvspan(a, b, color="0.6", alpha=0.35, lw=0)


def jump_rate(t_u: np.ndarray, t_end: float, s: np.ndarray, bins: int = RATE_BINS):
    """(rate, edges, total): the jumps of the transmitted signal s per second, in ``bins`` equal bins.

    A jump is a sample k >= 1 with |s_k - s_{k-1}| > JUMP_THRESHOLD (the ``jumps`` metric), at t_u[k];
    a decimated record (K > 1) sees only the changes between the samples it kept.
    """
    from .record import JUMP_THRESHOLD

    t_u, s = np.asarray(t_u, dtype=float), np.asarray(s, dtype=float)
    t0 = float(t_u[0]) if len(t_u) else 0.0
    edges = np.linspace(t0, t_end if t_end > t0 else t0 + 1.0, bins + 1)
    jt = t_u[1:][np.abs(np.diff(s)) > JUMP_THRESHOLD] if len(s) > 1 else t_u[:0]
    counts, _ = np.histogram(jt, bins=edges)
    return counts / np.diff(edges), edges, int(len(jt))


def _rate_axes(ax, result, i: int) -> None:
    """Beside the full control panel, below it: how often the transmitted signal jumps (jumps/s)."""
    s = result.u[:, i] if result.quantizer == "none" else result.qu[:, i]
    rate, edges, total = jump_rate(result.t_u, float(result.t[-1]), s)
    ax.stairs(rate, edges, fill=True, color="0.45", alpha=0.7, lw=0)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(0.0, max(float(rate.max()) * 1.15, 1e-9) if len(rate) else 1.0)
    ax.set_ylabel("jumps/s", fontsize="small")
    ax.tick_params(axis="y", labelsize="x-small")
    what = f"$u_{{{i + 1}}}$" if result.quantizer == "none" else f"$q(u_{{{i + 1}}})$"
    ax.text(0.99, 0.9, f"{total} jumps of {what}, bins of {_num(edges[1] - edges[0])} s", transform=ax.transAxes,
            ha="right", va="top", fontsize="x-small", color="0.25",
            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.grid(True, alpha=0.3)


def _control_figure(rows: int, height: float):
    """Per row: the full horizon (wide, sharing x) over its jump rate, and the zoom (narrow, its own x)."""
    fig = Figure(figsize=(10.0, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2 * rows, 2, width_ratios=(2.3, 1.0), height_ratios=(3.2, 1.0) * rows)
    full, rate, zoom = [], [], []
    for r in range(rows):
        full.append(fig.add_subplot(gs[2 * r, 0], sharex=full[0] if full else None))
        rate.append(fig.add_subplot(gs[2 * r + 1, 0], sharex=full[0]))
        zoom.append(fig.add_subplot(gs[2 * r: 2 * r + 2, 1]))
        full[-1].tick_params(labelbottom=False)
    return fig, full, rate, zoom


# ----------------------------------------------------------------------------- public API

def _agents_figure(t, series, label: str, title: str, ylabel: str):
    """One line per agent of series (steps, N); label is a TeX pattern with {i} for the agent."""
    fig, (ax,) = _figure()
    for i in range(series.shape[1]):
        _line(ax, t, series[:, i], color=f"C{i}", lw=1.1, label="$" + label.format(i=i + 1) + "$")
    ax.set_title(title, fontsize="medium")
    _finish(ax, t, ylabel, ncol=min(series.shape[1], 4))
    return fig


def run_figures(result):
    """Yield (file name, Figure) for one run, one figure at a time (see plot_run)."""
    t = result.t
    N, n = result.x.shape[1], result.x.shape[2]
    tag = _tag(result)

    # outputs y_i = x_{i,1} against y_r (Figs 2 / 10)
    fig, (ax,) = _figure()
    _line(ax, t, result.yr, color="k", lw=1.6, ls="--", label="$y_r$")
    for i in range(N):
        _line(ax, t, result.x[:, i, 0], color=f"C{i}", lw=1.1, label=f"$y_{{{i + 1}}}$")
    ax.set_title(f"Outputs $y_i$ and reference $y_r$ ({tag})", fontsize="medium")
    _finish(ax, t, "output", ncol=min(N + 1, 4))
    yield "outputs.png", fig

    # states x_{i,k}, k = 2..n (Figs 3 / 11, 12)
    for k in range(1, n):
        yield f"states_x{k + 1}.png", _agents_figure(
            t, result.x[:, :, k], "x_{{{i},%d}}" % (k + 1), f"States $x_{{i,{k + 1}}}$ ({tag})", f"$x_{{i,{k + 1}}}$")

    # fuzzy estimates theta_{i,n} (Figs 4 / 13), one subplot per agent
    th = result.theta[:, :, n - 1, :] if result.theta.ndim == 4 and result.theta.shape[2] >= n else None
    if th is not None and th.size and np.any(th != 0):
        M = th.shape[2]
        fig, axes = _figure(N, 1)
        for i, ax in enumerate(axes):
            for w in range(M):
                _line(ax, t, th[:, i, w], color=f"C{w % 10}", lw=1.0, label=f"$\\hat\\theta_{{{i + 1},{n}}}[{w + 1}]$")
            ax.set_title(f"agent {i + 1}", fontsize="small")
            _finish(ax, t, f"$\\hat\\theta_{{{i + 1},{n}}}$", xlabel=(i == N - 1), ncol=min(M, 5))
        fig.suptitle(f"Fuzzy estimates $\\hat\\theta_{{i,{n}}}$ ({tag})", fontsize="medium")
        yield "theta.png", fig

    # lambda estimates lambda_{i,q}, q = 1..n (Figs 5, 6 / 14-16)
    for q in range(n):
        yield f"lambda_{q + 1}.png", _agents_figure(
            t, result.lam[:, :, q], "\\hat\\lambda_{{{i},%d}}" % (q + 1),
            f"Estimates $\\hat\\lambda_{{i,{q + 1}}}$ ({tag})", f"$\\hat\\lambda_{{i,{q + 1}}}$")

    # control u_i and q(u_i), one row per agent: the whole run, and a zoom on its end
    fig, axes, rates, zooms = _control_figure(N, 3.2 * N + 0.8)
    for i, (ax, axr, axz) in enumerate(zip(axes, rates, zooms)):
        _control_axes(ax, axz, result, i, title=f"agent {i + 1}")
        _finish(ax, t, "control", xlabel=False, ncol=2)
        _rate_axes(axr, result, i)
        if i == N - 1:
            axr.set_xlabel("time (s)")
            axz.set_xlabel("time (s)")
    label = "$u_i$" if result.quantizer == "none" else "$u_i$ and $q(u_i)$"
    fig.suptitle(f"Control inputs {label} ({tag})", fontsize="medium")
    yield "control.png", fig


def plot_run(result, outdir: str) -> list[str]:
    """Write the figures of one run into ``outdir`` (created if missing); return the paths written.

    outputs.png, states_x2.png .. states_x{n}.png, theta.png (skipped when the last step's fuzzy
    estimates are all zero), lambda_1.png .. lambda_{n}.png, control.png (per agent, the whole run
    and, beside it, a zoom on a short window at its end).
    """
    os.makedirs(outdir, exist_ok=True)
    written: list[str] = []
    for name, fig in run_figures(result):
        _save(fig, outdir, name, written)
    return written


def compare_figures(results: dict):
    """Yield (file name, Figure) for a quantizer comparison, one figure at a time (see plot_compare)."""
    if not results:
        return
    first = next(iter(results.values()))
    N = first.x.shape[1]
    panels = [q for q in ("log", "hysteresis") if q in results]
    if panels:
        for i in range(N):
            fig, axes, rates, zooms = _control_figure(len(panels), 4.0 * len(panels) + 0.8)
            for j, (q, ax, axr, axz) in enumerate(zip(panels, axes, rates, zooms)):
                r = results[q]
                _control_axes(ax, axz, r, i, title=_QNAME[q] + (" (stopped early)" if r.failure else ""))
                _finish(ax, r.t, "control", xlabel=False, ncol=2)
                _rate_axes(axr, r, i)
                if j == len(panels) - 1:
                    axr.set_xlabel("time (s)")
                    axz.set_xlabel("time (s)")
            top = max(axr.get_ylim()[1] for axr in rates)  # one rate scale: the quantizers side by side
            for axr in rates:
                axr.set_ylim(0.0, top)
            fig.suptitle(f"Control input $u_{{{i + 1}}}$ and $q(u_{{{i + 1}}})$ ({first.scenario})",
                         fontsize="medium")
            yield f"control_agent{i + 1}.png", fig

    # top: y_1 and y_r (the curves often coincide); bottom: what tells them apart, y_1 minus the
    # unquantized run's y_1 when there is one (over the common time span), else the tracking error
    fig, (ax, ax_d) = _figure(2, 1, height=6.4)
    longest = max(results.values(), key=lambda r: len(r.t))
    _line(ax, longest.t, longest.yr, color="k", lw=1.6, ls="--", label="$y_r$")
    styles = {"hysteresis": ("C0", "-"), "log": ("C1", "-."), "none": ("C2", ":")}
    base = results.get("none")
    for j, (q, r) in enumerate(results.items()):
        color, ls = styles.get(q, (f"C{3 + j}", "-"))
        label = _QNAME.get(q, q) + (" (stopped early)" if r.failure else "")
        _line(ax, r.t, r.x[:, 0, 0], color=color, ls=ls, lw=1.2, label=f"$y_1$, {label}")
        if base is None:
            _line(ax_d, r.t, r.x[:, 0, 0] - r.yr, color=color, ls=ls, lw=1.2, label=label)
        elif q != "none":
            k = min(len(r.t), len(base.t))
            _line(ax_d, r.t[:k], r.x[:k, 0, 0] - base.x[:k, 0, 0], color=color, ls=ls, lw=1.2, label=label)
    ax.set_title(f"Output $y_1$ under each quantizer ({first.scenario})", fontsize="medium")
    _finish(ax, longest.t, "output", xlabel=False)
    ax_d.axhline(0.0, color="k", lw=0.8, alpha=0.6)
    if base is None:
        ax_d.set_title("tracking error $y_1 - y_r$", fontsize="small")
        _finish(ax_d, longest.t, "$y_1 - y_r$")
    else:
        ax_d.set_title("difference from the unquantized run: $y_1 - y_1^{\\mathrm{unq}}$", fontsize="small")
        _finish(ax_d, longest.t, "$\\Delta y_1$")
    yield "outputs_compare.png", fig


def plot_compare(results: dict, outdir: str) -> list[str]:
    """Write the quantizer comparison into ``outdir``; return the paths written.

    control_agent{i}.png per agent (top: Log-quantizer, bottom: hysteresis quantizer, each with
    u_i and q(u_i) over the whole run and a zoom on its end, as Figs 7-9 / 17-19) and
    outputs_compare.png (y_1 and y_r under every quantizer given, above; below, y_1 minus the
    unquantized run's y_1, where the curves can be told apart, or the tracking error y_1 - y_r when
    there is no "none" run).
    """
    os.makedirs(outdir, exist_ok=True)
    written: list[str] = []
    for name, fig in compare_figures(results):
        _save(fig, outdir, name, written)
    return written

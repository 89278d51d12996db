"""The ``pyfc`` command: run scenarios, compare quantizers."""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from . import scenario as scenario_mod
from ._backend import REALS
from .sim import Progress, Result, simulate

QUANTIZERS = ("hysteresis", "log", "none")
ENCODINGS = ("int16", "int24", "float32")


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _positive(text: str) -> float:
    v = _float(text)
    if not (v > 0) or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def _nonnegative(text: str) -> float:
    v = _float(text)
    if not (0 <= v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return v


def _int_in(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer in {lo}..{hi}, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in {lo}..{hi}, got {text}")
        return v
    return parse


def _record_every(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return v


def _agent_time(text: str, n: int, what: str) -> tuple:
    parts = text.split(":")
    if len(parts) != n:
        raise argparse.ArgumentTypeError(f"expected {n} fields separated by ':', got {text!r}")
    try:
        out = (int(parts[0]),) + tuple(float(p) for p in parts[1:])
    except ValueError:
        raise argparse.ArgumentTypeError(f"agent must be an integer and times numbers, got {text!r}") from None
    if not all(0 <= t < float("inf") for t in out[1:]):
        raise argparse.ArgumentTypeError(f"times must be finite seconds >= 0, got {text!r}")
    if n == 3 and not out[1] < out[2]:
        raise argparse.ArgumentTypeError(f"the window AGENT:FROM:TO needs FROM < TO, got {text!r}")
    return out


def _probability(text: str) -> float:
    v = _float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {text}")
    return v


ATTACKS = ("forge", "replay", "preempt")


def _attacks(text: str) -> tuple[str, ...]:
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in kinds if k not in ATTACKS]
    if not kinds or bad:
        raise argparse.ArgumentTypeError(f"--attack takes a comma list of {', '.join(ATTACKS)}, got {text!r}")
    return kinds


def _fault_text(entry) -> str:
    return ":".join([str(entry[0])] + [f"{t:g}" for t in entry[1:]])


def _check_args(sc, args, record_every: int = 1) -> int:
    """Every flag checked against the scenario before anything runs or is written: the run's ticks."""
    from .record import RunTooLarge, check_memory
    from .sim import rules_of

    N, n = sc.n_agents, sc.order
    dt = args.dt or sc.dt
    duration = args.duration or sc.duration
    if args.dt is not None:
        scenario_mod.check_period(sc, args.dt, "--dt")
    steps = scenario_mod.ticks(duration, dt, "--duration" if args.duration else "--dt")
    end = steps * dt
    for flag, entries in (("--silent", getattr(args, "silent", [])), ("--restart", getattr(args, "restart", []))):
        for e in entries:
            if not 1 <= e[0] <= N:
                raise ValueError(f"{flag}: agent must be in 1..{N}, the scenario's agents (got {e[0]} in "
                                 f"{_fault_text(e)})")
            if not e[1] < end:
                raise ValueError(f"{flag}: {'the window must start' if flag == '--silent' else 'AT must lie'} "
                                 f"before the run ends at t = {end:g} s (got {_fault_text(e)})")
    if hasattr(args, "state_lsb"):
        _check_lsb(sc, args)
        if args.event_threshold > 0 and not args.timeout > args.event_max_interval:
            raise ValueError(f"--timeout: with event-triggered sending (--event-threshold > 0) the link timeout must "
                             f"exceed --event-max-interval ({args.event_max_interval:g} s), or neighbours flap to lost "
                             f"(got {args.timeout:g})")
    rules = rules_of(sc.configs, n)
    try:
        check_memory(steps, N, n, record_every, int(rules.max(initial=0)),
                     int(np.count_nonzero(rules.max(axis=0) > 0)))
    except RunTooLarge as exc:  # named by what set the horizon: a flag, or the file's keys
        given = [f"{f} {v:g}" for f, v in (("--duration", args.duration), ("--dt", args.dt)) if v is not None]
        where = ", ".join(given) if given else f"{sc.source}: simulation.duration / simulation.dt"
        raise RunTooLarge(f"{where}: {exc}") from None
    if args.plot:
        _check_plot_dir(args.plot)
    return steps


def _check_lsb(sc, args) -> None:
    """--state-lsb / --reference-lsb: a fixed-point encoding whose full scale reaches the scenario's values
    and whose lsb resolves them (float32 has no lsb)."""
    from .can.encoding import BITS

    ref = sc.reference
    ref_scale = max(1.0, abs(ref.offset) + abs(ref.amplitude))
    state_scale = max(ref_scale, float(np.max(np.abs(sc.x0))))
    for flag, lsb, enc_flag, enc, scale, what in (
            ("--state-lsb", args.state_lsb, "--state-encoding", args.state_encoding or sc.can.state.encoding,
             state_scale, "the largest |x(0)| or |y_r|"),
            ("--reference-lsb", args.reference_lsb, "--reference-encoding",
             args.reference_encoding or sc.can.reference.encoding, ref_scale, "|y_r|'s")):
        if lsb is None:
            continue
        if enc not in BITS:
            raise ValueError(f"{flag}: a {enc} group has no lsb (IEEE-754 binary32); with {enc_flag} int16 or "
                             f"int24 it applies (got {lsb:g})")
        top = 2 ** (BITS[enc] - 1) - 1
        lo, hi = scale / top, scale
        if not lo <= lsb <= hi:
            raise ValueError(f"{flag}: with {enc} and {what} scale {scale:g} the lsb must lie in [{lo:.3g}, {hi:g}]: "
                             f"a finer one cannot reach the values (sent as not available), a coarser one rounds "
                             f"them away (got {lsb:g})")
    given = [f for f, v in (("--state-encoding", args.state_encoding), ("--state-lsb", args.state_lsb),
                            ("--reference-encoding", args.reference_encoding), ("--reference-lsb", args.reference_lsb))
             if v is not None]
    if given:  # the C codec's own rules
        from .can.encoding import check
        try:
            check(_link(args).encoding(sc), sc.order)
        except ValueError as exc:
            raise ValueError(f"{', '.join(given)}: {exc}") from None


def _check_plot_dir(path: str) -> None:
    """--plot DIR: a folder that is or can be made, before the run (the figures come after it)."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"--plot: {path!r} exists and is not a folder (figures are written into a folder)")
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValueError(f"--plot: cannot make the folder {path!r}: {parent!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"--plot: cannot write into {parent!r}: no permission")
    import pyfc.plot  # noqa: F401 - an ImportError (no matplotlib) now, not after the run


def _faults(args):
    from .can.faults import Faults
    return Faults(loss=args.loss, delay_ticks=args.delay, duplicate=args.duplicate, corrupt=args.corrupt,
                  silent=[tuple(s) for s in args.silent], restart=[tuple(r) for r in args.restart],
                  seed=args.seed).validate()


def _link(args):
    from .can.node import LinkConfig
    return LinkConfig(state_encoding=args.state_encoding, state_lsb=args.state_lsb,
                      reference_encoding=args.reference_encoding, reference_lsb=args.reference_lsb,
                      timeout=args.timeout, event_threshold=args.event_threshold,
                      event_max_interval=args.event_max_interval, bitrate=args.bitrate, data_bitrate=args.data_bitrate)


def _auth(sc, args):
    """The run's Auth (pyfc.can.auth): the scenario's [can] auth and --auth-key FILE (alone, it turns
    authentication on); the key from the file or PYFC_AUTH_KEY, never from the scenario."""
    from .can.auth import resolve
    return resolve(sc.can.auth, args.auth_key)


def _bus_report(sc, dt: float, args, stats: dict | None) -> dict:
    """The bus model's load for this scenario and encoding, plus frame statistics when frames were sent."""
    from .can import busload
    from .can.codec import Codec

    enc = _link(args).encoding(sc)
    auth = getattr(args, "auth", None)
    rep = busload.load(sc.n_agents, sc.order, dt, args.bitrate, cdc=Codec(sc.order, enc, auth=auth),
                       data_bitrate=args.data_bitrate)
    rep["encoding"] = enc.describe()
    rep["auth"] = None if auth is None else auth.describe()  # the MAC and its length, never the key
    if stats is not None:
        stats = dict(stats)
        if "measured" in stats:  # the SIL's: from the traffic, beside the model
            rep["measured"] = stats.pop("measured")
        stats.pop("realtime", None)  # the report's own key
        rep["frames"] = stats
    return rep


def _bus_line(rep: dict) -> str:
    line = (f"bus: {rep['frames_per_s']:.0f} frames/s, {rep['bits_per_s'] / 1000:.1f} kbit/s worst case, "
            f"{rep['load_percent']:.1f} % of {rep['bitrate'] / 1e6:g} Mbit/s"
            + (f" (CAN FD, data {rep['data_bitrate'] / 1e6:g} Mbit/s)" if rep.get("fd") else "")
            + f"; {rep['encoding']}"
            + (f"; authenticated (AES-128-CMAC, {rep['auth']['mac_bytes']}-byte MAC)" if rep.get("auth") else ""))
    if not rep["fits"]:
        line += "  WARNING: this scenario does not fit on the bus at this bitrate"
    return line


def _table(m: dict) -> str:
    lines = [f"scenario {m['scenario']}  quantizer {m['quantizer']}  real {m['real']}  dt {m['dt']}  "
             f"steps {m['steps']}  bounded {'yes' if m['bounded'] else 'NO'}",
             f"{'agent':>5} {'final |y-yr|':>13} {'tail max |y-yr|':>16} {'jumps':>8} {'max |u|':>12}"]
    for a in m["agents"]:
        lines.append(f"{a['id']:>5} {_e(a['final_abs_error']):>13} {_e(a['tail_max_abs_error']):>16} "
                     f"{a['jumps']:>8d} {_g(a['max_abs_u']):>12}")
    lines.append(f"{'total':>5} {'':>13} {'':>16} {m['total_jumps']:>8d}")
    lines.append(_steady_line(m))
    drift = _drift_line(m)
    if drift:
        lines.append(drift)
    return "\n".join(lines)


def _e(v) -> str:
    return "-" if v is None else f"{v:.4e}"


def _g(v, spec: str = ".4g") -> str:
    return "-" if v is None else format(v, spec)


def _window(w) -> str:
    return f"t = {w[0]:g}-{w[1]:g} s"


def _steady_line(m: dict) -> str:
    """Jumps per second over the tail window, per agent and in total."""
    rates = "  ".join(_g(a["steady_jumps_per_s"], ".1f") for a in m["agents"])
    total = _g(m["steady_jumps_per_s"], ".1f")
    return f"jumps/s over the last 10 % ({_window(m['tail_window_s'])}): {rates}  (total {total})"


def _drift_line(m: dict) -> str | None:
    """The largest drift per 10^4 s of each kind of estimate, or None when the estimates were not seen."""
    if m.get("drift_window_s") is None:
        return None
    parts = []
    for key, label in (("lambda", "lambda"), ("theta_norm", "|theta|")):
        best = None
        for a in m["agents"]:
            for q, v in enumerate(a["drift_per_1e4_s"][key]):
                if v is not None and (best is None or abs(v) > abs(best[0])):
                    best = (v, a["id"], q + 1)
        if best:
            parts.append(f"{label} {best[0]:+.3g} (agent {best[1]}, step {best[2]})")
    return f"largest estimate drift per 1e4 s ({_window(m['drift_window_s'])}): " + ", ".join(parts)


def _json_safe(v):
    """No NaN or Infinity tokens in the JSON: null instead."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def _dumps(obj) -> str:
    return json.dumps(_json_safe(obj), allow_nan=False)


class _OutFile:
    """--out, checked before the run: a missing folder or no permission fails at once.
    Opened for appending, so an existing file is not touched until the run has a record;
    a file this check created is removed again if the run does not get that far.
    A name without .npz gets it (numpy's rule for savez), and the note says so."""

    def __init__(self, path: str | None):
        self.path, self.created, self.given = path, False, path
        if path is None:
            return
        if os.path.isdir(path):
            raise ValueError(f"--out: {path!r} is a folder; give a file name, FILE.npz")
        if not path.endswith(".npz"):
            self.path = path = path + ".npz"
        self.created = not os.path.exists(path)
        try:
            with open(path, "ab"):
                pass
        except OSError as exc:
            folder = os.path.dirname(os.path.abspath(path))
            raise ValueError(f"--out: cannot write {path!r}: {exc.strerror or exc} (the folder {folder!r} must "
                             f"exist and be writable)") from None

    def save(self, result: Result) -> None:
        if self.path is not None:
            _save(result, self.path)
            self.created = False
            if self.path != self.given:
                print(f"pyfc: wrote {self.path} (--out {self.given}: the .npz suffix added)", file=sys.stderr)

    def discard(self) -> None:
        if self.path is not None and self.created:
            try:
                os.remove(self.path)
            except OSError:
                pass


def _save(result: Result, path: str) -> None:
    np.savez_compressed(path, t=result.t, x=result.x, u=result.u, qu=result.qu, theta=result.theta,
                        lam=result.lam, yr=result.yr, t_u=result.t_u, record_every=result.record_every)


def _run_one(sc, args, quantizer=None) -> Result:  # the direct path
    steps = scenario_mod.ticks(args.duration or sc.duration, args.dt or sc.dt)
    bar = Progress(steps, mode=args.progress)
    try:
        return simulate(sc, quantizer=quantizer, duration=args.duration, dt=args.dt, progress=bar,
                        record_every=args.record_every, real=args.real)
    finally:
        bar.close()


def cmd_run(args) -> int:
    # state_resolution = "auto": the rounding of the controllers' arithmetic (the virtual bus's
    # encoding is not counted in, as before --real)
    sc = scenario_mod.load(args.scenario).deployed(args.real)
    if args.quantizer:
        sc = sc.with_quantizer(args.quantizer)
    dt = args.dt or sc.dt
    stats = None
    steps = _check_args(sc, args, args.record_every)
    args.auth = _auth(sc, args)
    if args.auth is not None and args.bus not in ("virtual", "codec"):
        raise ValueError("authenticated frames need frames: use --bus virtual or codec (or pyfc sil)")
    if args.attack and args.bus != "virtual":
        raise ValueError("--attack runs on the in-process bus: use --bus virtual")
    out = _OutFile(args.out)
    try:
        if args.bus in ("virtual", "codec"):
            from .can.cloop import run_codec
            from .can.inprocess import run_virtual
            bar = Progress(steps, mode=args.progress)
            try:
                extra = {}
                if args.attack:
                    from .can.attack import Attacker
                    attacks = args.attack
                    extra["attacker"] = lambda bus: Attacker(bus, sc, _link(args).encoding(sc), attacks,
                                                             real=args.real, auth_like=args.auth)
                run = run_virtual if args.bus == "virtual" else run_codec
                result, stats = run(sc, steps, dt, _link(args), _faults(args), progress=bar,
                                    record_every=args.record_every, real=args.real, auth=args.auth, **extra)
            finally:
                bar.close()
        else:
            if _faults(args).active or args.event_threshold:
                raise ValueError("faults and event-triggered sending need frames: use --bus codec or virtual "
                                 "(or pyfc sil)")
            result = _run_one(sc, args)
        if args.plot:
            from .plot import plot_run
            _wrote(plot_run(result, args.plot))
        return _report(sc, result, stats, args, dt, out)
    finally:
        out.discard()


def _report(sc, result: Result, stats: dict | None, args, dt: float, out: _OutFile, extra: str | None = None,
            top: dict | None = None) -> int:
    """Print a run's metrics and the bus model (a table, or --json), save --out; the exit code.
    top: more keys of the JSON object (pyfc pil's "firmware")."""
    m = {"real": args.real, **result.metrics(), **(top or {})}
    m["bus"] = _bus_report(sc, dt, args, stats)
    if stats is not None and "realtime" in stats:
        m["realtime"] = stats["realtime"]
    if result.failure:
        m["failure"] = result.failure
    out.save(result)
    if args.json:
        print(_dumps(m))
    else:
        print(_table(m) + (f"\nstopped early: {result.failure}" if result.failure else ""))
        print(_bus_line(m["bus"]))
        if extra:
            print(extra)
    if not m["bus"]["fits"]:
        print("pyfc: warning: the scenario's frames exceed the bus capacity at this bitrate", file=sys.stderr)
    return 0 if result.bounded else 3


def _wrote(paths: list[str]) -> None:
    """Where --plot wrote, on stderr (stdout stays the report's, or the JSON)."""
    if paths:
        print(f"pyfc: wrote {len(paths)} figure{'s' if len(paths) != 1 else ''} into "
              f"{os.path.dirname(os.path.abspath(paths[0]))}: {', '.join(os.path.basename(p) for p in paths)}",
              file=sys.stderr)


def version_text() -> str:
    """pyfc's version and what it runs on: the C cores built, python-can's version."""
    import can

    from . import __version__, _core
    cores = ["double (pyfc._core)"]
    try:
        from . import _core_f32  # noqa: F401
        cores.append("float32 (pyfc._core_f32)")
    except ImportError:
        pass
    return (f"pyfc {__version__}: C core FC_MAX_ORDER {_core.lib.FC_MAX_ORDER}, fc_real {' and '.join(cores)}; "
            f"python-can {can.__version__}")


class _Version(argparse.Action):
    """--version, its text made only when asked for (it imports python-can)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())  # stdout, as argparse's own version action
        parser.exit(0)


def cmd_compare(args) -> int:
    sc = scenario_mod.load(args.scenario)
    _check_args(sc, args, args.record_every)
    rows, results = {}, {}
    for q in QUANTIZERS:
        results[q] = _run_one(sc, args, q)
        rows[q] = {"real": args.real, **results[q].metrics()}
        if results[q].failure:
            rows[q]["failure"] = results[q].failure
    code = 0 if all(r["bounded"] for r in rows.values()) else 3
    if args.plot:
        from .plot import plot_compare
        _wrote(plot_compare(results, args.plot))
    if args.json:
        print(_dumps({"scenario": sc.name, "real": args.real, "runs": rows, "paper": sc.paper}))
        return code
    N = sc.n_agents
    print(f"scenario {sc.name} ({args.real}): jump counts of the transmitted control (|s_k - s_(k-1)| > 1e-6)")
    print(f"{'method':<11} {'agent':>5} {'pyfc':>8} {'paper':>8} {'tail max |y-yr|':>16} {'bounded':>8}")
    for q in QUANTIZERS:
        m, paper = rows[q], sc.paper.get(q)
        for i in range(N):
            a = m["agents"][i]
            pv = f"{paper[i]:d}" if paper else "-"
            print(f"{q if i == 0 else '':<11} {a['id']:>5} {a['jumps']:>8d} {pv:>8} {_e(a['tail_max_abs_error']):>16} "
                  f"{('yes' if m['bounded'] else 'NO') if i == 0 else '':>8}")
        ptot = f"{sum(paper):d}" if paper else "-"
        print(f"{'':<11} {'total':>5} {m['total_jumps']:>8d} {ptot:>8}")
        print(f"{'':<11} {_steady_line(m)}")
        if m.get("failure"):
            print(f"{'':<11} stopped early: {m['failure']}")
    return code


def cmd_sil(args) -> int:
    from .can.sil import run_sil

    sc = scenario_mod.load(args.scenario)
    steps = _check_args(sc, args)
    args.auth = _auth(sc, args)
    out = _OutFile(args.out)
    try:
        bar = Progress(steps, mode=args.progress)
        try:
            result, stats = run_sil(args.scenario, args.bus, args.quantizer, args.duration, args.dt, _link(args),
                                    _faults(args), wait=args.wait, progress=bar, real=args.real,
                                    master_loss=args.master_loss, realtime=args.realtime, auth=args.auth)
        finally:
            bar.close()
        return _report(sc, result, stats, args, args.dt or sc.dt, out, _sil_lines(stats))
    finally:
        out.discard()


def cmd_pil(args) -> int:
    from .can import pil
    from .can.sil import run_sil

    sc = scenario_mod.load(args.scenario)
    if args.real != "float32":
        raise ValueError("--real: the firmware computes in float32; pyfc pil runs every agent in float32")
    steps = _check_args(sc, args)
    if not 1 <= args.agent <= sc.n_agents:
        raise ValueError(f"--agent must be in 1..{sc.n_agents}, the scenario's agents (got {args.agent})")
    if any((args.loss, args.delay, args.duplicate, args.corrupt, args.silent, args.restart, args.event_threshold)):
        raise ValueError("pyfc pil runs the network fault-free (faults and event-triggered sending: pyfc sil)")
    link = _link(args)
    fw = pil.prepare(args.scenario, args.agent, link, args.dt, args.quantizer, args.firmware_dir, args.build_dir)
    out = _OutFile(args.out)
    try:
        bar = Progress(steps)
        try:
            result, stats = run_sil(args.scenario, args.bus, args.quantizer, args.duration, args.dt, link,
                                    _faults(args), wait=args.wait, progress=bar, real="float32", pil=fw)
        finally:
            bar.close()
        firmware = stats.pop("firmware")
        if firmware.get("steps") != steps and not result.failure:
            result.failure = f"the firmware stepped {firmware.get('steps')} of {steps} ticks"
        line = (f"firmware (agent {firmware['agent']}, Cortex-M4F in qemu mps2-an386): instructions per step "
                + _ips(firmware.get("instructions_per_step"))
                + f", stack {firmware.get('stack_bytes')} bytes, UART {firmware['uart_bytes_per_tick']:.1f} bytes/tick"
                if firmware.get("uart_bytes_per_tick") is not None else "firmware: no report")
        return _report(sc, result, stats, args, args.dt or sc.dt, out, _sil_lines(stats) + "\n" + line,
                       top={"firmware": firmware})
    finally:
        out.discard()


def _ips(d) -> str:
    if not d:
        return "-"
    return f"min {d['min']} median {d['median']:g} max {d['max']}"


def _sil_lines(stats: dict) -> str:
    """The SIL's own figures under the table: frames, the measured load, the pacing."""
    bus = stats["measured"]
    rej = ", ".join(f"{k} {v}" for k, v in stats["master_rejected"].items() if v) or "none"
    lines = [f"frames: master sent {stats['master_sent']}, heard {stats['master_received']} (rejected: {rej}); "
             f"ticks with a missing state: {stats['ticks_with_missing_states']}",
             f"measured: {bus['frames_per_s']:.0f} frames/s, {bus['load_percent']:.2f} % of the bus over "
             f"{bus['seconds']:.2f} s of wall time ({'paced at dt' if bus['paced'] else 'lockstep, unpaced'})"]
    if "realtime" in stats:
        rt = stats["realtime"]
        lines.append(f"realtime: period {rt['period_ms']:g} ms, overruns {rt['overruns']}, release lateness "
                     f"median/p99/max {_ms(rt['release_lateness_ms'])} ms")
        for r in rt["agents"]:
            lines.append(f"  agent {r['agent']}: deadline misses {r.get('deadline_misses')}, late data "
                         f"{r.get('late_data_ticks')}, SYNC jitter {_ms(r.get('sync_jitter_ms', {}))} ms, "
                         f"step latency {_ms(r.get('step_latency_ms', {}))} ms")
    return "\n".join(lines)


def _ms(s: dict) -> str:
    return "/".join("-" if s.get(k) is None else f"{s[k]:.3g}" for k in ("median", "p99", "max"))


def _check_plot_file(path: str) -> None:
    """--plot FILE (replay): a PNG file in an existing, writable folder, and matplotlib, before the log is read."""
    if os.path.isdir(path):
        raise ValueError(f"--plot: {path!r} is a folder; give a file name, FILE.png")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"--plot: cannot write {path!r}: the folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"--plot: cannot write into {folder!r}: no permission")
    import matplotlib  # noqa: F401 - an ImportError (no matplotlib) now, not after the log is read


def cmd_replay(args) -> int:
    from .can import replay
    from .can.encoding import check

    sc = scenario_mod.load(args.scenario)
    enc = _link(args).encoding(sc)
    given = [f for f, v in (("--state-encoding", args.state_encoding), ("--state-lsb", args.state_lsb),
                            ("--reference-encoding", args.reference_encoding), ("--reference-lsb", args.reference_lsb))
             if v is not None]
    if given:
        try:
            check(enc, sc.order)
        except ValueError as exc:
            raise ValueError(f"{', '.join(given)}: {exc}") from None
    if args.plot:
        _check_plot_file(args.plot)
    rep = replay.replay(replay.read_log(args.log), sc, enc, args.bitrate, args.data_bitrate,
                        source=f"LOG {args.log!r}", auth=_auth(sc, args))
    out = replay.public(rep)
    if args.plot:
        replay.plot(rep, args.plot)
    if args.json:
        print(_dumps(out))
    else:
        print(_replay_table(out))
    if args.plot:
        print(f"pyfc: wrote {args.plot}", file=sys.stderr)
    if out["agents"] and all(a["frames"] == 0 for a in out["agents"]):
        print(f"pyfc: warning: no state frame of agents 1..{sc.n_agents} passed its check: is the log one of "
              f"{sc.name} ({out['bus']['encoding']})? (--scenario, --state-encoding)", file=sys.stderr)
    return 0


def _replay_table(m: dict) -> str:
    b = m["bus"]
    tk, tw = b["ticks"], b["tail_window_ticks"]
    lines = [f"replay of {m['frames']} frames: scenario {b['scenario']}, {b['encoding']}; ticks {tk['first']}.."
             f"{tk['last']} ({tk['count']}), tail window ticks {tw[0]}..{tw[1]}",
             "rejected: " + ", ".join(f"{k} {v}" for k, v in m["rejected"].items()),
             f"{'agent':>5} {'tail max |y-yr|':>16} {'final |y-yr|':>13} {'jumps':>14} {'frames':>8} {'lost':>6} "
             f"{'loss %':>7} {'gaps':>6}"]
    for a in m["agents"]:
        jumps = "not on the bus" if a["jumps"] is None else str(a["jumps"])
        lines.append(f"{a['id']:>5} {_e(a['tail_max_abs_error']):>16} {_e(a['final_abs_error']):>13} {jumps:>14} "
                     f"{a['frames']:>8} {a['lost']:>6} {100 * a['loss']:>7.2f} {a['counter_gaps']:>6}")
    ms = b["master"]
    lines.append(f"master: {ms['sync']} SYNC (counter gaps {ms['sync_counter_gaps']}), reference {ms['reference']} "
                 f"of {ms['reference_expected']} frames (counter gaps {ms['reference_counter_gaps']})")
    if b["frames_per_s"] is None:
        lines.append(f"bus: the log spans no time ({b['span_s']:g} s): no load measured")
    else:
        lines.append(f"bus, measured over {b['span_s']:.6g} s: {b['frames_per_s']:.1f} frames/s, "
                     f"{b['bits_per_s'] / 1000:.1f} kbit/s worst case, {b['load_percent']:.2f} % of "
                     f"{b['bitrate'] / 1e6:g} Mbit/s" + (f" (FD data {b['data_bitrate'] / 1e6:g} Mbit/s)"
                                                          if b["fd_frames"] else "")
                     + f"; the model: {b['model']['frames_per_s']:.0f} frames/s, {b['model']['load_percent']:.2f} %")
    return "\n".join(lines)


def cmd_scenarios(args) -> int:
    for name in scenario_mod.shipped():
        sc = scenario_mod.load(name)
        print(f"{name:<22} n={sc.order} N={sc.n_agents}  {sc.description}")
    return 0


def cmd_matrix(args) -> int:
    from . import matrix
    return matrix.main(args)


def cmd_bench(args) -> int:
    from . import bench
    return bench.main(args)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (exit 2), like every other refusal of pyfc's."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see: {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pyfc", description="Adaptive fuzzy consensus control with quantized inputs.")
    p.add_argument("--version", action=_Version, help="print pyfc's version, its C cores and python-can's, and exit")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("scenario", help="a shipped scenario name (see `pyfc scenarios`) or a TOML file")
        sp.add_argument("--duration", type=_positive, help="simulated seconds (default: the scenario's)")
        sp.add_argument("--dt", type=_positive, help="control period in seconds (default: the scenario's)")
        sp.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
        sp.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR (needs pyfc[plot])")
        sp.add_argument("--progress", choices=Progress.MODES, default="auto",
                        help="on stderr: a bar (a terminal's), a line per tenth of the run (a log's), or none; "
                             "auto: the bar on a terminal, else lines once a run has taken 10 s")
        sp.add_argument("--real", choices=REALS, default="float64",
                        help="the controllers' arithmetic: float64, or float32 (the C core built with "
                             "FC_REAL_FLOAT, the firmware's); the plant runs in double either way")

    def record_every(sp):
        sp.add_argument("--record-every", type=_record_every, default=1, metavar="K",
                        help="keep every K-th sample (and the last) for --out and --plot; the metrics use every "
                             "tick (default 1: every sample)")

    def bus_options(sp):
        g = sp.add_argument_group("CAN", "the protocol, the bus model, faults and event-triggered sending")
        g.add_argument("--bitrate", type=_positive, default=1_000_000, help="bit/s for the bus load (default 1e6)")
        g.add_argument("--data-bitrate", type=_positive, help="bit/s of the CAN FD data phase (default: --bitrate)")
        g.add_argument("--state-encoding", choices=ENCODINGS,
                       help="int16, int24 (classic CAN) or float32 (CAN FD) (default: the scenario's [can])")
        g.add_argument("--state-lsb", type=_positive, help="value of one count of every state signal (fixed point)")
        g.add_argument("--reference-encoding", choices=ENCODINGS, help="as --state-encoding, for y_r^(k)")
        g.add_argument("--reference-lsb", type=_positive, help="value of one count of y_r^(k) (fixed point)")
        g.add_argument("--timeout", type=_positive, default=0.1, help="s before a silent neighbour is lost")
        g.add_argument("--loss", type=_probability, default=0.0, help="probability that a frame is dropped")
        g.add_argument("--delay", type=_int_in(0, 100), default=0, help="ticks every frame is late")
        g.add_argument("--duplicate", type=_probability, default=0.0, help="probability that a frame is doubled")
        g.add_argument("--corrupt", type=_probability, default=0.0, help="probability of one flipped payload bit")
        g.add_argument("--silent", action="append", default=[], metavar="AGENT:FROM:TO",
                       type=lambda t: _agent_time(t, 3, "--silent"), help="an agent sends nothing in [FROM, TO) s")
        g.add_argument("--restart", action="append", default=[], metavar="AGENT:AT",
                       type=lambda t: _agent_time(t, 2, "--restart"), help="an agent's controller restarts at AT s")
        g.add_argument("--seed", type=_int_in(0, 2**64 - 1), default=0, help="seed of the fault draws")
        g.add_argument("--event-threshold", type=_nonnegative, default=0.0,
                       help="send a state only when it moved more than this since the last sent one (0: every tick)")
        g.add_argument("--event-max-interval", type=_positive, default=0.5, help="s: send at least this often")
        g.add_argument("--auth-key", metavar="FILE",
                       help="authenticate every frame (AES-128-CMAC, SecOC style; docs/can.md) with the key in FILE "
                            "(32 hex digits); without it a scenario's [can] auth takes the key from $PYFC_AUTH_KEY")

    r = sub.add_parser("run", help="simulate one scenario and print per-agent metrics")
    common(r)
    r.add_argument("--quantizer", choices=QUANTIZERS, help="override the scenario's quantizer")
    r.add_argument("--out", metavar="FILE.npz", help="write t, x, u, qu, theta, lam, yr (every K-th sample), t_u, "
                                                     "record_every (docs/output.md)")
    record_every(r)
    r.add_argument("--bus", choices=("direct", "virtual", "codec"), default="direct",
                   help="direct: exact doubles, no frames (default); virtual: every state through the C codec "
                        "and python-can's virtual bus; codec: the same frame path inside the C loop (bit-identical "
                        "to virtual, at C speed)")
    bus_options(r)
    r.add_argument("--attack", type=_attacks, default=(), metavar="KINDS",
                   help="with --bus virtual: an attacker on the bus each tick, KINDS a comma list of forge (a state "
                        "of agent 1 under a wrong key), replay (agent 1's frame of 10 ticks before), preempt "
                        "(agent 1's next counter, no key); docs/can.md")
    r.set_defaults(func=cmd_run)
    sil = sub.add_parser("sil", help="lockstep SIL: one process per agent over SocketCAN or UDP multicast")
    common(sil)
    sil.add_argument("--bus", default=None,
                     help="socketcan:IF (e.g. socketcan:vcan0), udp_multicast[:GROUP][@PORT], or INTERFACE[:CHANNEL] "
                          "for any interface python-can knows (pcan, kvaser, vector, slcan:socket://HOST:PORT, ...); "
                          "without it, python-can's own configuration (can.rc, $CAN_INTERFACE/$CAN_CHANNEL)")
    sil.add_argument("--quantizer", choices=QUANTIZERS, help="override the scenario's quantizer")
    sil.add_argument("--out", metavar="FILE.npz", help="write t, x, u, qu (theta and lam stay in the agents)")
    sil.add_argument("--wait", type=_positive, default=2.0, help="s to wait for a tick's frames (lockstep)")
    sil.add_argument("--realtime", action="store_true",
                     help="pace the ticks at dt on the wall clock; count deadline misses and jitter per agent")
    sil.add_argument("--master-loss", type=_probability, default=0.0, metavar="P",
                     help="drop each SYNC and reference frame of the master with probability P (seeded by "
                          "--seed); an agent that misses a SYNC rejoins at the next one")
    bus_options(sil)
    sil.set_defaults(func=cmd_sil)

    pl = sub.add_parser("pil", help="processor-in-the-loop: one agent on the Cortex-M4F firmware in QEMU, "
                                    "the others SIL agents (docs/pil.md)")
    common(pl)
    pl.set_defaults(real="float32")
    pl.add_argument("--agent", type=int, required=True, metavar="I", help="the agent on the firmware (1-based)")
    pl.add_argument("--bus", default="udp_multicast",
                    help="the SIL bus: udp_multicast[:GROUP] (default; inside a network namespace in tests) "
                         "or socketcan:IF")
    pl.add_argument("--quantizer", choices=QUANTIZERS, help="override the scenario's quantizer")
    pl.add_argument("--out", metavar="FILE.npz", help="write t, x, u, qu, as pyfc run --out")
    pl.add_argument("--wait", type=_positive, default=2.0, help="s the master waits for a tick's frames")
    pl.add_argument("--firmware-dir", metavar="DIR", help="c_core/examples/firmware (default: found from the "
                                                           "source tree or the cwd)")
    pl.add_argument("--build-dir", metavar="DIR", help="where to build the firmware (default: a temporary folder)")
    bus_options(pl)
    pl.set_defaults(func=cmd_pil)
    rp = sub.add_parser("replay", help="a recorded bus log (candump -L .log, .asc, .blf, .trc, ...) decoded: "
                                       "tracking, rejected frames, loss per link, measured bus load")
    rp.add_argument("log", metavar="LOG", help="the log file; its suffix picks python-can's reader")
    rp.add_argument("--scenario", required=True,
                    help="the scenario that was recorded (its agents, order, dt and [can] encoding)")
    rp.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    rp.add_argument("--plot", metavar="FILE", help="draw the decoded y_i and y_r into a PNG file (needs pyfc[plot])")
    rp.add_argument("--bitrate", type=_positive, default=1_000_000, help="bit/s for the load (default 1e6)")
    rp.add_argument("--data-bitrate", type=_positive,
                    help="bit/s of the CAN FD data phase of frames with the bit-rate switch (default: --bitrate)")
    rp.add_argument("--state-encoding", choices=ENCODINGS, help="as recorded, if not the scenario's [can]")
    rp.add_argument("--state-lsb", type=_positive, help="value of one count of every state signal (fixed point)")
    rp.add_argument("--reference-encoding", choices=ENCODINGS, help="as --state-encoding, for y_r^(k)")
    rp.add_argument("--reference-lsb", type=_positive, help="value of one count of y_r^(k) (fixed point)")
    rp.add_argument("--auth-key", metavar="FILE",
                    help="the recorded run's authentication key (32 hex digits): every frame's MAC is verified")
    rp.set_defaults(func=cmd_replay, timeout=0.1, event_threshold=0.0, event_max_interval=0.5)
    c = sub.add_parser("compare", help="run all three quantizers; the paper's Table 1/2 beside ours")
    common(c)
    record_every(c)
    c.set_defaults(func=cmd_compare)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=cmd_scenarios)
    mx = sub.add_parser("matrix", help="the deployment matrix: each scenario in float64/float32, exact states or "
                                       "CAN frames with 1 % loss, over a long horizon (docs/long-runs.md)")
    mx.add_argument("--duration", type=_positive, default=86_400.0, help="simulated seconds per cell (default a day)")
    mx.add_argument("--scenario", action="append", help="only this scenario (repeatable; default all shipped three)")
    mx.add_argument("--real", action="append", choices=REALS, help="only this arithmetic (repeatable)")
    mx.add_argument("--transport", action="append", choices=("exact", "can"), help="only these states (repeatable)")
    mx.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    mx.set_defaults(func=cmd_matrix)
    b = sub.add_parser("bench", help="time the controller step and the closed loop (C, cffi, numpy, scipy)")
    b.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    b.add_argument("--quick", action="store_true", help="a short run (< 10 s), less precise")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:  # Ctrl-C: one line and the shell's code for SIGINT, no traceback
        print("pyfc: interrupted", file=sys.stderr)
        return 130
    except MemoryError:  # the estimate (pyfc.record.check_memory) let it through, the machine did not
        print("pyfc: error: out of memory: keep fewer samples (--record-every K) or shorten the run "
              "(--duration)", file=sys.stderr)
        return 2
    except scenario_mod.ScenarioError as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError) as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        print(f"pyfc: error: {exc} (install the plot extra: pip install 'pyfc[plot]')", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Real-time pacing (pyfc/can/pacing.py) on a clock the test drives, and the measured bus
load (pyfc.can.busload.Tally) against the bus model it must agree with."""
import can
import numpy as np
import pytest

from pyfc import scenario
from pyfc.can import busload, pacing
from pyfc.can.codec import Codec
from pyfc.can.node import LinkConfig


class FakeClock:
    """time.monotonic and time.sleep of pacing, advanced only by the test (and by sleep)."""

    def __init__(self, t=100.0):
        self.t = t
        self.slept = []

    def monotonic(self):
        return self.t

    def sleep(self, s):
        self.slept.append(s)
        self.t += s


@pytest.fixture
def clock(monkeypatch):
    c = FakeClock()
    monkeypatch.setattr(pacing.time, "monotonic", c.monotonic)
    monkeypatch.setattr(pacing.time, "sleep", c.sleep)
    return c


def test_summary_is_median_p99_and_max_in_ms():
    s = pacing.summary_ms([0.001 * k for k in range(1, 101)])
    assert s["median"] == pytest.approx(50.5) and s["max"] == pytest.approx(100.0)
    assert s["p99"] == pytest.approx(np.percentile(np.arange(1, 101), 99))
    assert pacing.summary_ms([]) == {"median": None, "p99": None, "max": None}
    assert pacing.summary_ms([None, float("nan"), 0.002])["max"] == pytest.approx(2.0)


def test_schedule_releases_tick_k_at_t0_plus_k_dt_and_records_lateness(clock):
    sch = pacing.Schedule(0.01, lead=0.05)
    assert sch.t0 == pytest.approx(100.05)
    sch.release(0)
    assert clock.t == pytest.approx(100.05) and sch.lateness[-1] == pytest.approx(0.0)
    clock.t += 0.013  # tick 0's work overran into tick 1's period by 3 ms
    sch.release(1)  # no sleep: already late
    assert sch.lateness[-1] == pytest.approx(0.003)
    sch.release(5)  # sleeps to t0 + 5 dt, not 4 dt after the late release
    assert clock.t == pytest.approx(100.10)
    assert sch.end_of(5) == pytest.approx(100.11)
    rep = sch.report()
    assert rep["period_ms"] == pytest.approx(10.0) and rep["overruns"] == 0
    assert rep["release_lateness_ms"]["max"] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        pacing.Schedule(0.0)


def test_agent_clock_counts_misses_late_data_and_jitter(clock):
    ac = pacing.AgentClock(0.01)
    ac.synced(0)
    assert ac.wait_budget(0, wait=2.0) == pytest.approx(clock.t + 0.005)  # half a period, not --wait
    assert ac.wait_budget(0, wait=0.001) == pytest.approx(clock.t + 0.001)
    clock.t += 0.002
    ac.stepped(0, complete=True, overtaken=False)  # on time, all data
    clock.t += 0.010  # SYNC(1) 12 ms after SYNC(0): 2 ms of jitter
    ac.synced(1)
    ac.synced(1)  # a second copy changes nothing
    clock.t += 0.011
    ac.stepped(1, complete=False, overtaken=False)  # 11 ms > dt: a miss, stepped without all data
    clock.t += 0.009
    ac.synced(3)  # SYNC(2) lost: the interval spans two periods (20 ms over 2 ticks: no jitter)
    ac.stepped(2, complete=False, overtaken=False)  # the lost tick: not timed here
    clock.t += 0.001
    ac.stepped(3, complete=True, overtaken=True)  # a later SYNC overtook it: a miss
    rep = ac.report()
    assert rep["deadline_misses"] == 2 and rep["late_data_ticks"] == 1
    assert rep["sync_jitter_ms"]["max"] == pytest.approx(2.0)
    assert rep["sync_jitter_ms"]["median"] == pytest.approx(1.0)  # (2 ms, 0 ms)
    assert rep["step_latency_ms"]["max"] == pytest.approx(11.0)
    assert rep["step_latency_ms"]["median"] == pytest.approx(2.0)  # (2, 11, 1) ms


@pytest.mark.parametrize("name", ["example1", "example2", "order4-ring"])
def test_the_tally_of_k_ticks_of_frames_over_k_dt_is_the_bus_model(name):
    """What the SIL measures from the traffic equals the model when the traffic is the model's:
    one tick's frames, K times, over K periods (classic and FD, with a data bit rate)."""
    sc = scenario.load(name)
    cdc = Codec(sc.order, LinkConfig().encoding(sc))
    frames = [Codec(sc.order, cdc.encoding).sync(0)] + cdc.reference(np.zeros(sc.order + 1), 0)
    for a in range(1, sc.n_agents + 1):
        frames += cdc.state(a, np.zeros(sc.order), 0)
    t = busload.Tally()
    K = 37
    for _ in range(K):
        for m in frames:
            t.add(m)
    model = busload.load(sc.n_agents, sc.order, sc.dt, 500_000, cdc=cdc, data_bitrate=2_000_000)
    got = t.load(K * sc.dt, 500_000, 2_000_000)
    assert got["frames"] == K * len(frames) and got["seconds"] == pytest.approx(K * sc.dt)
    for key in ("frames_per_s", "bits_per_s", "load_percent"):
        assert got[key] == pytest.approx(model[key], rel=1e-12), key
    assert got.get("fd") == model.get("fd")
    with pytest.raises(ValueError, match="seconds must be > 0"):
        t.load(0.0)


def test_a_tally_counts_frames_by_length_and_format():
    t = busload.Tally()
    t.add(can.Message(arbitration_id=0x7FF, data=bytes(8)))
    t.add(can.Message(arbitration_id=0x7FF, data=bytes(8)))
    t.add(can.Message(arbitration_id=0x101, data=bytes(12), is_fd=True))
    assert t.counts == {(8, False): 2, (12, True): 1} and t.frames == 3
    rep = t.load(1.0)
    nominal, data = busload.fd_frame_bits(12)
    assert rep["bits_per_s"] == 2 * busload.frame_bits(8) + nominal + data


def _sysfs(root, name, virtual):
    """A /sys/class/net/NAME as sysfs lays it out: a link into devices/ (virtual/ for vcan)."""
    dev = root / "devices" / ("virtual" if virtual else "platform/can0-ctrl") / "net" / name
    (dev / "statistics").mkdir(parents=True)
    (root / "class" / "net").mkdir(parents=True, exist_ok=True)
    (root / "class" / "net" / name).symlink_to(dev)
    return dev / "statistics"


def _set(stats, tx, rx):
    (stats / "tx_packets").write_text(f"{tx}\n")
    (stats / "rx_packets").write_text(f"{rx}\n")


@pytest.mark.parametrize("virtual", [True, False])
def test_interface_counters_count_the_frames_on_the_bus(tmp_path, virtual):
    """vcan: every frame passes its tx once (rx counts the loopback again); a controller: our
    frames in tx, the other nodes' in rx."""
    stats = _sysfs(tmp_path, "vcan0" if virtual else "can0", virtual)
    _set(stats, 1000, 900)
    c = busload.InterfaceCounters("vcan0" if virtual else "can0", root=str(tmp_path / "class" / "net"))
    _set(stats, 1500, 1300)
    d = c.delta()
    assert (d["tx_packets"], d["rx_packets"]) == (500, 400)
    assert d["frames_on_bus"] == (500 if virtual else 900)


def test_interface_counters_are_none_where_they_cannot_be_read(tmp_path):
    assert busload.InterfaceCounters("nope0", root=str(tmp_path)).delta() is None

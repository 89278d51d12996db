"""The bare-metal firmware example (c_core/examples/firmware, docs/firmware.md).

run.sh builds the host vector generator, the Cortex-M4F firmware (agent 1 of
Example 1 fed with encoded CAN frames) and the insncount TCG plugin, runs the
firmware under qemu-system-arm -M mps2-an386, compares every reported value
with the host float32 build and prints instructions per step. About 1-3 s.
"""
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

RUN_SH = Path(__file__).resolve().parent.parent / "c_core" / "examples" / "firmware" / "run.sh"

pytestmark = pytest.mark.skipif(not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")), reason="needs arm-none-eabi-gcc and qemu-system-arm (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    build = tmp_path_factory.mktemp("firmware")
    proc = subprocess.run(["bash", str(RUN_SH)], env={"PATH": _path(), "B": str(build)},
                          capture_output=True, text=True, timeout=150, stdin=subprocess.DEVNULL)
    return proc


def _path():
    return os.environ.get("PATH", "/usr/bin:/bin")


def test_run_sh_passes(run):
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    assert "run.sh: PASS" in run.stdout
    assert re.search(r"^done$", run.stdout, re.M)


def test_comparison_with_host_passed(run):
    out = run.stdout
    m = re.search(r"^compare: (\d+) checkpoints \(last tick (\d+)\), (\d+) values, (\d+) bit-exact", out, re.M)
    assert m, out[-3000:]
    checkpoints, last, values, exact = map(int, m.groups())
    assert checkpoints == 2000 and last == 1999 and values == 4 * checkpoints
    assert exact > values // 2
    assert re.search(r"^compare: PASS", out, re.M)
    # the plant state stays bit-exact with the host build; u and q(u) within tolerance
    for name in ("x1", "x2", "u", "qu"):
        d = re.search(rf"^compare: {name}\s+max abs diff (\S+)", out, re.M)
        assert d and float(d.group(1)) <= 1e-6, name


def test_instruction_counts_positive(run):
    counts = {}
    for name, lo, med, hi, n in re.findall(r"^insns (\w+) min (\d+) median (\d+) max (\d+) \(n (\d+)\)",
                                           run.stdout, re.M):
        counts[name] = (int(lo), int(med), int(hi), int(n))
    assert set(counts) == {"step_n2", "step_n3", "step_n2_jets", "step_n3_jets", "quant_hyst", "quant_log"}, \
        run.stdout[-3000:]
    for name, (lo, med, hi, n) in counts.items():
        assert 0 < lo <= med <= hi and n == 100, name
    # n = 3 costs more than n = 2; a quantizer step is far cheaper than a controller step
    assert counts["step_n3"][1] > counts["step_n2"][1] > counts["quant_hyst"][2]
    # the closed form is the cheaper kernel (docs/performance.md)
    assert counts["step_n2"][1] < counts["step_n2_jets"][1] and counts["step_n3"][1] < counts["step_n3_jets"][1]


SECOC_SH = RUN_SH.parent / "secoc_run.sh"


def test_authenticated_frames_on_the_m4f_match_cryptography_and_are_counted(tmp_path):
    """secoc_run.sh: fc_secoc on the Cortex-M4F (qemu). Its secured frame carries the MAC that the
    `cryptography` package computes for the layout of docs/can.md, every verify passed ("done"),
    and the instruction counts are reported (docs/can.md, "The cost")."""
    from cryptography.hazmat.primitives.ciphers import algorithms
    from cryptography.hazmat.primitives.cmac import CMAC

    proc = subprocess.run(["bash", str(SECOC_SH)], env={"PATH": _path(), "B": str(tmp_path)},
                          capture_output=True, text=True, timeout=150, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    frame = bytes.fromhex(re.search(r"^frame ([0-9a-f]+)$", proc.stdout, re.M).group(1))
    assert len(frame) == 16 and frame[6] == 1000 % 256  # int24: 8 inner bytes (counter at 6), the 8-byte MAC
    mac = CMAC(algorithms.AES(bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")))
    mac.update((0x101).to_bytes(2, "big") + frame[:8] + (1000).to_bytes(8, "big"))
    assert frame[8:] == mac.finalize()[:8]
    counts = {name: (int(lo), int(med), int(hi), int(n)) for name, lo, med, hi, n in
              re.findall(r"^insns (\w+) min (\d+) median (\d+) max (\d+) \(n (\d+)\)", proc.stdout, re.M)}
    assert set(counts) == {"pack_state", "protect", "unpack", "verify"}
    assert all(0 < lo <= med <= hi and n == 16 for lo, med, hi, n in counts.values())
    # the MAC (two AES blocks) dominates: more than ten times the codec's own work
    assert counts["protect"][1] > 10 * counts["pack_state"][1] and counts["verify"][1] > 10 * counts["unpack"][1]

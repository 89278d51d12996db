"""Same inputs, same bits (docs/determinism.md): two runs in separate processes, the
network step against the agents stepped one by one, and (in C, `make -C c_core
gcc-vs-clang`) two compilers. The C loop against the Python loop is tests/test_sim.py's
test_c_loop_is_the_python_loop_bit_for_bit."""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from pyfc import scenario
from pyfc.agent import Agent
from pyfc.network import Controllers

FIELDS = ("t", "x", "u", "qu", "theta", "lam", "yr", "t_u")


def _run_in_a_process(tmp_path, tag, args, hash_seed):
    exe = shutil.which("pyfc")
    assert exe is not None, "the pyfc console script is not on PATH (is the venv active?)"
    out = tmp_path / f"{tag}.npz"
    env = dict(os.environ, PYTHONHASHSEED=str(hash_seed))  # set iteration order must not matter
    proc = subprocess.run([exe, "run", *args, "--json", "--out", str(out)], capture_output=True, text=True,
                          timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    with np.load(out) as z:
        return json.loads(proc.stdout), {k: z[k].copy() for k in z.files}


@pytest.mark.parametrize("args", [
    ["example1", "--duration", "20"],
    ["example2", "--duration", "10", "--quantizer", "log"],
    ["order4-ring", "--duration", "3"],
    ["example1", "--duration", "10", "--real", "float32"],
    ["example1", "--duration", "5", "--bus", "codec"],
])
def test_two_processes_give_the_same_bits(tmp_path, args):
    m1, a1 = _run_in_a_process(tmp_path, "a", args, 1)
    m2, a2 = _run_in_a_process(tmp_path, "b", args, 2)
    assert m1 == m2
    assert sorted(a1) == sorted(a2) and set(FIELDS) <= set(a1)
    for k in a1:
        assert a1[k].dtype == a2[k].dtype and a1[k].shape == a2[k].shape, k
        # bytes, not values: NaN payloads and the sign of zero count too
        assert a1[k].tobytes() == a2[k].tobytes(), k
    assert a1["x"].shape[0] > 100 and np.any(a1["theta"][-1] != a1["theta"][0])


@pytest.mark.parametrize("name, real, ticks", [("example1", "float64", 1500), ("example2", "float64", 1000),
                                               ("order4-ring", "float64", 500), ("example1", "float32", 1000)])
def test_the_network_step_is_each_agents_step_bit_for_bit(name, real, ticks):
    """Controllers (one fc_network_step per tick) against one Agent per node stepped with
    fc_agent_step on neighbour states gathered here from the graph."""
    sc = scenario.load(name)
    net = Controllers(sc.configs, sc.graph, real=real)
    g = sc.graph
    agents = [Agent(cfg, len(g.neighbours(i)), real=real) for i, cfg in enumerate(sc.configs)]
    idx, w = g.slot_tables()
    dtype = net.dtype
    x_net, x_solo = sc.x0.copy(), sc.x0.copy()
    for k in range(ticks):
        t = k * sc.dt
        yr = sc.reference.derivatives(t, sc.order)
        u_net, qu_net = net.step(x_net, yr, sc.dt)
        xs = x_solo.astype(dtype)
        qu_solo = np.empty(sc.n_agents)
        for i, a in enumerate(agents):
            B = len(g.neighbours(i))
            r = a.step(xs[i], xs[idx[i, :B]], w[i, :B], float(g.pinning[i]), yr, sc.dt)
            assert np.float64(r["u"]).tobytes() == np.float64(u_net[i]).tobytes(), (k, i)
            qu_solo[i] = r["qu"]
        assert qu_solo.astype(dtype).tobytes() == qu_net.tobytes(), k
        x_net = sc.plant.advance(t, sc.dt, sc.substeps, x_net, np.asarray(qu_net, np.float64))
        x_solo = sc.plant.advance(t, sc.dt, sc.substeps, x_solo, qu_solo)
        assert x_net.tobytes() == x_solo.tobytes(), k
    theta = net.theta()
    for i, a in enumerate(agents):
        th, lam = a.estimate_views()
        assert lam.tobytes() == net.lam()[i].tobytes()
        assert th[:, : theta.shape[2]].tobytes() == theta[i].tobytes()

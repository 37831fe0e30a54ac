"""Simulators freed by the garbage collector (in reference cycles) do not crash libode: pyode's
World and Body were cleared in any order, and a Body destroyed after its World is a SIGSEGV."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import gc
from sinav_sim.simulator import Simulator
for round_ in range(5):
    sims = []
    for seed in range(10):
        sim = Simulator("dynamic_1", seed=seed)
        sim.step()
        sim.itself = sim          # a reference cycle: only the collector frees it
        sims.append(sim)
    del sims, sim
    gc.collect()
print("done")
"""


def test_simulators_in_reference_cycles_are_collected_without_a_crash():
    run = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stdout.strip() == "done", (run.returncode, run.stderr[-2000:])


def test_a_closed_simulator_has_no_ode_objects_left():
    from sinav_sim.simulator import Simulator
    sim = Simulator("static_1", seed=0)
    sim.close()
    sim.close()                   # idempotent
    assert not any(hasattr(sim, name) for name in Simulator._ODE_ATTRIBUTES)

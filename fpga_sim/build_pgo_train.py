"""cocotb test module that trains a profile-instrumented sim-harness model.

``fpga_sim.build`` runs it once inside the model it has just built with
``-fprofile-generate`` when profile-guided optimisation is asked for
(``$COV_ACCEL_SIM_PGO=1``); the counts it leaves (``*.gcda``) steer the second compile.
The jobs are what the engine runs in use, sized to the model's own MAX_N / MAX_STATE
(read from its registers): a SLAM-like request (Civera's zero dv columns skipped, the
packed stream, shared Padd) and a dense one (all 13 columns, per-feature Padd). Writes
``$COV_SIM_PGO_DONE`` when both finished without an engine error.
"""

from __future__ import annotations

import os
from pathlib import Path

import cocotb
import numpy as np

from fpga_sim import engine_format as fmt
from fpga_sim.engine_driver import EngineDriver
from fpga_sim.scenarios import bridge_job

DONE_ENV = "COV_SIM_PGO_DONE"


@cocotb.test()
async def train(dut):
    driver = EngineDriver(dut, int(dut.clk_period_ps.value))
    await driver.reset()
    caps = await driver.read_caps()
    rng = np.random.default_rng(7)  # not the seed of bench.engine_simspeed's jobs
    max_n, max_state = caps["max_n"], caps["max_state"]
    jobs = [(max_state, min(8, max_n), True, False),  # SLAM-like: N = MAX_STATE, n = 8
            (min(133, max_state), min(16, max_n), False, True)]  # dense, per-feature Padd
    for N, n, skip, per_feature in jobs:
        P, dydxv, dydhd, padd = bridge_job(rng, N, n, per_feature_padd=per_feature)
        # (engines before 2.0 take no packed stream)
        packed = skip and caps["version"] >= fmt.ENGINE_VERSION
        cols = fmt.dv_cols_of(dydxv) if packed else fmt.ALL_COLS
        if cols != fmt.ALL_COLS:
            words = fmt.input_words(P, dydxv, dydhd, padd, cols)
            register = cols | fmt.DV_PACKED
        else:
            words = fmt.input_words(P, dydxv, dydhd, padd)
            register = fmt.ALL_COLS
        await driver.run_job(N, n, fmt.padd_mode_of(padd), words, fmt.out_words(N, n), register)
    Path(os.environ[DONE_ENV]).write_text("trained\n")

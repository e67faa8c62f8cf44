"""The Verilator build and its cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fpga_sim import build as vbuild

TINY = """
module tiny #(parameter integer W = 8) (input clk, input [W-1:0] d, output reg [W-1:0] q);
  always @(posedge clk) q <= d + 1;
endmodule
"""


def _tiny_spec(folder: Path, width: int = 8, text: str = TINY) -> vbuild.BuildSpec:
    source = folder / "tiny.v"
    if not source.exists() or source.read_text() != text:
        source.write_text(text)
    return vbuild.BuildSpec(toplevel="tiny", sources=(source,), parameters={"W": width})


def test_key_follows_sources_parameters_and_flags(tmp_path):
    spec = _tiny_spec(tmp_path)
    key = spec.key()
    assert _tiny_spec(tmp_path).key() == key
    assert _tiny_spec(tmp_path, width=9).key() != key
    assert vbuild.BuildSpec("tiny", spec.sources, parameters={"W": 8}, opt="-O3").key() != key
    changed = _tiny_spec(tmp_path, text=TINY.replace("+ 1", "+ 2"))
    assert changed.key() != key


def test_cold_build_prints_progress_then_cache_hit_is_fast(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    spec = _tiny_spec(tmp_path)
    messages: list[str] = []
    cold = vbuild.build(spec, cache=cache, log=messages.append)
    assert not cold.cached and cold.executable.is_file()
    text = "\n".join(messages)
    assert "verilator" in text and "c++" in text and "built in" in text
    # slimmed: no objects or precompiled headers left behind
    assert not list(cold.directory.glob("*.o")) and not list(cold.directory.glob("*.gch"))

    def no_build(*args, **kwargs):
        raise AssertionError("the cached configuration was rebuilt")

    monkeypatch.setattr(vbuild, "_run_build", no_build)
    t0 = time.perf_counter()
    warm = vbuild.build(spec, cache=cache, log=messages.append)
    assert time.perf_counter() - t0 < 1.0
    assert warm.cached and warm.executable == cold.executable and warm.key == cold.key


def test_build_command_uses_the_cache_without_verilator(tmp_path, small_cop):
    """`python -m fpga_sim.build` on a configuration the session already built:
    under a second, and Verilator is not run (a fake one on PATH would fail)."""
    fake_bin = tmp_path / "bin"
    fake_bin.mkdir()
    marker = tmp_path / "verilator_was_run"
    for tool in ("verilator", "verilator_bin", "make"):
        script = fake_bin / tool
        script.write_text(f"#!/bin/sh\ntouch {marker}\nexit 1\n")
        script.chmod(0o755)
    env = dict(os.environ, PATH=f"{fake_bin}{os.pathsep}{os.environ['PATH']}")
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "fpga_sim.build", "--lanes", "6", "--max-n", "16",
                          "--max-state", "133", "--json"], env=env, check=True,
                         capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - t0
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["cached"] is True and info["seconds"] < 1.0
    assert not marker.exists()
    assert elapsed < 10  # the whole command, Python start-up included
    assert Path(info["executable"]) == small_cop.model.executable


def test_engine_build_failure_is_reported(tmp_path):
    broken = _tiny_spec(tmp_path, text=TINY.replace("endmodule", ""))
    with pytest.raises(RuntimeError, match="building tiny failed"):
        vbuild.build(broken, cache=tmp_path / "cache", log=lambda m: None)


def _children_of(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(entry))
    return found


def test_cancel_ends_a_running_build_and_its_processes(tmp_path):
    import threading

    cache = tmp_path / "cache"
    spec = _tiny_spec(tmp_path, width=11)
    cancel = threading.Event()
    messages: list[str] = []

    def log(message: str) -> None:
        messages.append(message)
        if "building tiny" in message:  # the first command is about to run
            threading.Timer(1.0, cancel.set).start()

    before = set(_children_of(os.getpid()))  # e.g. the simulators of other tests' fixtures
    t0 = time.monotonic()
    with pytest.raises(vbuild.BuildCancelled):
        vbuild.build(spec, cache=cache, log=log, cancel=cancel)
    assert time.monotonic() - t0 < 30
    left = set(_children_of(os.getpid())) - before
    assert not left, f"build process(es) {left} outlived the cancel"
    assert vbuild.lookup(spec, cache=cache) is None
    assert not any(p.is_dir() for p in cache.iterdir()), "the half-built folder was kept"
    # cancelled before it starts: nothing runs at all
    with pytest.raises(vbuild.BuildCancelled):
        vbuild.build(spec, cache=cache, log=lambda m: None, cancel=cancel)


def test_profile_guided_build_is_opt_in_and_keyed(monkeypatch):
    config = vbuild.EngineConfig(lanes=6, max_n=16, max_state=133)
    monkeypatch.delenv(vbuild.PGO_ENV, raising=False)
    plain = vbuild.engine_spec(config, harness=True)
    monkeypatch.setenv(vbuild.PGO_ENV, "1")
    pgo = vbuild.engine_spec(config, harness=True)
    assert plain.pgo_trainer is None and pgo.pgo_trainer == vbuild.PGO_TRAINER
    assert pgo.key() != plain.key()
    assert vbuild.engine_spec(config, harness=False).pgo_trainer is None  # harness only


@pytest.mark.slow  # an instrumented build, a training run and a second compile (~2 min)
def test_profile_guided_model_computes_the_same(monkeypatch, small_cop, rng):
    """The PGO model (trained on its own jobs) gives the regular model's results, bit for
    bit, in the same simulated cycles."""
    from bridge_jobs import SMALL_LIMITS, assert_bit_identical, random_job

    from fpga_sim.coprocessor import Coprocessor

    monkeypatch.setenv(vbuild.PGO_ENV, "1")
    jobs = [random_job(rng, 20, 16), random_job(rng, 3, 5, per_feature_padd=True)]
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=60.0, log=lambda m: None) as cop:
        assert cop.model.key == vbuild.engine_spec(
            vbuild.EngineConfig(lanes=6, max_n=16, max_state=133), harness=True).key()
        assert "-fprofile-use" in (cop.model.directory / "build.log").read_text()
        for job in jobs:
            r, ref = cop.compute(*job), small_cop.compute(*job)
            assert_bit_identical(r.covariance, job)
            assert (r.sim_cycles, r.total_cycles) == (ref.sim_cycles, ref.total_cycles)


def test_model_threads_are_opt_in_and_keyed(monkeypatch):
    """$COV_ACCEL_SIM_THREADS reaches Verilator's flags of both engine models (--threads N)
    and the key; unset and 1 are the single-threaded model; nonsense is refused."""
    config = vbuild.EngineConfig(lanes=6, max_n=16, max_state=133)
    monkeypatch.delenv(vbuild.THREADS_ENV, raising=False)
    monkeypatch.delenv(vbuild.EXTRA_ARGS_ENV, raising=False)
    plain = {harness: vbuild.engine_spec(config, harness=harness) for harness in (True, False)}
    assert all("--threads" not in spec.verilator_args for spec in plain.values())
    monkeypatch.setenv(vbuild.THREADS_ENV, "1")
    assert vbuild.engine_spec(config, harness=True).key() == plain[True].key()
    monkeypatch.setenv(vbuild.THREADS_ENV, "2")
    for harness, spec in plain.items():
        threaded = vbuild.engine_spec(config, harness=harness)
        args = threaded.verilator_args
        assert args[args.index("--threads") + 1] == "2"
        assert threaded.key() != spec.key()
    for bad in ("0", "two", "-2"):
        monkeypatch.setenv(vbuild.THREADS_ENV, bad)
        with pytest.raises(ValueError, match=vbuild.THREADS_ENV):
            vbuild.engine_spec(config, harness=True)


def test_extra_verilator_args_reach_the_flags_and_the_key(monkeypatch):
    config = vbuild.EngineConfig(lanes=6, max_n=16, max_state=133)
    monkeypatch.delenv(vbuild.THREADS_ENV, raising=False)
    monkeypatch.delenv(vbuild.EXTRA_ARGS_ENV, raising=False)
    plain = vbuild.engine_spec(config, harness=True)
    monkeypatch.setenv(vbuild.EXTRA_ARGS_ENV, '--inline-mult 0 -LDFLAGS "-O3 -flto"')
    extra = vbuild.engine_spec(config, harness=True)
    at = extra.verilator_args.index("--inline-mult")
    assert extra.verilator_args[at:at + 4] == ("--inline-mult", "0", "-LDFLAGS", "-O3 -flto")
    assert extra.key() != plain.key()


MTASK = b"root__nba_mtask"  # a symbol of the multithreaded model's evaluation


@pytest.mark.slow  # a build of the small threaded model (~1 min)
def test_threaded_model_computes_the_same(monkeypatch, small_cop, rng):
    """The --threads 2 model gives the single-threaded model's results, bit for bit, in the
    same simulated cycles, and it is the threaded build."""
    from bridge_jobs import SMALL_LIMITS, assert_bit_identical, random_job

    from fpga_sim.coprocessor import Coprocessor

    monkeypatch.setenv(vbuild.THREADS_ENV, "2")
    jobs = [random_job(rng, 20, 16), random_job(rng, 3, 5, per_feature_padd=True)]
    with Coprocessor(lanes=6, limits=SMALL_LIMITS, timeout_s=60.0, log=lambda m: None) as cop:
        assert cop.model.key == vbuild.engine_spec(
            vbuild.EngineConfig(lanes=6, max_n=16, max_state=133), harness=True).key()
        # the evaluation split into tasks for the threads (Verilator's "mtask" functions)
        assert MTASK in cop.model.executable.read_bytes()
        assert MTASK not in small_cop.model.executable.read_bytes()
        for job in jobs:
            r, ref = cop.compute(*job), small_cop.compute(*job)
            assert_bit_identical(r.covariance, job)
            assert (r.sim_cycles, r.total_cycles) == (ref.sim_cycles, ref.total_cycles)
            assert np.array_equal(r.covariance, ref.covariance)

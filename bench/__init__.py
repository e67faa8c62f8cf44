"""The project's benchmarks: ``cov_accel_bench`` (``bench.main``) and the smaller ones
(``bench.bridge``, ``bench.latency``, ``bench.engine_cocotb``). Nothing imports bench."""

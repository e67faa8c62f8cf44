"""Build the Verilator model of the covariance engine, once per configuration.

The model is built through ``cocotb_tools.runner`` (Verilator 5, VPI) into a cache
folder outside git (``$COV_ACCEL_SIM_CACHE``, default ``~/.cache/cov_accel/sim``),
one sub-folder per *key*: a hash of the HDL sources' contents, the parameters,
the build flags and the tool versions. A configuration whose key already has a
finished build is never rebuilt; looking it up reads and hashes the sources and
nothing else (no Verilator, no compiler), well under a second.

Lean on purpose (docs/design.md §6): no ``--public-flat-rw`` (the runner adds it; we
remove it and make only the top module's ports visible to VPI through a control
file), no tracing, ``--x-assign fast``, a modest C++ optimisation level.

Command::

    python -m fpga_sim.build                       # the Coprocessor's default config
    python -m fpga_sim.build --lanes 6 --max-n 16 --max-state 133
    python -m fpga_sim.build --direct              # the bare engine (harness=False)
    python -m fpga_sim.build --force               # rebuild even if cached
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import functools
import hashlib
import importlib.metadata
import json
import os
import platform
import re
import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fpga_sim.build_cache import STAMP, cache_root, prune, slim
from fpga_sim.build_steps import BuildCancelled, follow_build_log, run_cancellable

PACKAGE_DIR = Path(__file__).resolve().parent
SHARE_NAME = "cov_accel"  # setup.py installs rtl/ and hdl/ into share/cov_accel/


def _hdl_dir(checkout: Path, installed: str) -> Path:
    """``checkout`` when it exists (a clone, an editable install), else the installed
    share/cov_accel/<installed> of the prefix this package lives in (a colcon or pip
    install: <prefix>/lib/pythonX.Y/site-packages/fpga_sim) or of AMENT_PREFIX_PATH."""
    if checkout.is_dir():
        return checkout
    prefixes = [PACKAGE_DIR.parents[3]] if len(PACKAGE_DIR.parents) > 3 else []
    prefixes += [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    for prefix in prefixes:
        candidate = prefix / "share" / SHARE_NAME / installed
        if candidate.is_dir():
            return candidate
    return checkout  # reported as missing by engine_spec


RTL_DIR = _hdl_dir(PACKAGE_DIR.parent / "rtl", "rtl")
HARNESS_DIR = _hdl_dir(PACKAGE_DIR / "hdl", "hdl")
ENGINE_TOP = "cov_engine"
# Only the ports are made visible to VPI: a public signal inside a module stops Verilator
# from optimising around it (the whole top module public costs ~60 % more per cycle).
ENGINE_PORTS = ("clk", "rst", "s_axil_*", "s_axis_*", "m_axis_*", "irq", "busy")
HARNESS_PORTS = ("rst", "irq", "busy", "clk_period_ps", "axil_*", "dma_*", "bp_*")
# The harness generates its clock (a delay loop: Verilator --timing, delays in ps) and
# moves the streams through DPI-C buffers (cov_sim_dma.cpp) that the cocotb driver fills
# and drains through ctypes: the executable exports those functions to the embedded Python.
HARNESS_ARGS = ("--timing", "--timescale", "1ps/1ps")
HARNESS_LDFLAGS = "-Wl,--export-dynamic-symbol=cov_dma_*"

# Bump when the recipe below changes in a way the key would not otherwise see.
RECIPE_VERSION = 7
# -O3: Verilator's own slow optimisations. Measured at LANES = 6, MAX_N 64 / MAX_STATE 613, in
# the harness: an idle cycle 780-846 CPU ns against 952-977 without (five runs each,
# alternated); a busy SLAM-sized job 1,221 against 1,252 ns per cycle (within the noise)
DEFAULT_VERILATOR_ARGS = ("-O3", "--x-assign", "fast", "--x-initial", "fast", "-Wno-fatal",
                          "-Wno-lint", "-Wno-style")
# C++ optimisation of the generated model (OPT_FAST / OPT_SLOW); $COV_ACCEL_SIM_OPT overrides
# (-O3 -march=native: about 20 % fewer CPU us per simulated cycle than -O1/-O2 here, the
# same build time; the key includes the CPU's flags, so a shared cache stays safe)
DEFAULT_OPT = os.environ.get("COV_ACCEL_SIM_OPT", "-O3 -march=native")
KEEP_BUILDS = 16  # builds kept in the cache beyond a day without use

Log = Callable[[str], None]


def _default_log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class EngineConfig:
    """The engine parameters one model is built for (rtl/README.md, Parameters)."""

    lanes: int = 36
    max_n: int = 64
    max_state: int = 613
    out_words: int = 4  # 64-bit words per output beat
    in_words: int = 1  # 64-bit words per input beat (IN_WORDS: 1, 2 or 4)
    ofifo_words: int | None = None  # None: the RTL default

    def parameters(self) -> dict[str, int]:
        if self.in_words not in (1, 2, 4):
            raise ValueError(f"in_words (IN_WORDS, 64-bit words per input beat) must be "
                             f"1, 2 or 4, got {self.in_words}")
        params = {"LANES": self.lanes, "MAX_N": self.max_n, "MAX_STATE": self.max_state,
                  "OUT_WORDS": self.out_words, "IN_WORDS": self.in_words}
        if self.ofifo_words is not None:
            params["OFIFO_WORDS"] = self.ofifo_words
        return params

    def describe(self) -> str:
        return (f"LANES={self.lanes} MAX_N={self.max_n} MAX_STATE={self.max_state} "
                f"OUT_WORDS={self.out_words} IN_WORDS={self.in_words}")


@dataclass(frozen=True)
class BuildSpec:
    """Everything that decides what a build produces."""

    toplevel: str
    sources: tuple[Path, ...]
    includes: tuple[Path, ...] = ()
    parameters: Mapping[str, int] = field(default_factory=dict)
    public_ports: tuple[str, ...] = ("*",)  # glob(s) of the top's signals made visible to VPI
    verilator_args: tuple[str, ...] = DEFAULT_VERILATOR_ARGS
    cpp_sources: tuple[Path, ...] = ()  # C++ compiled into the model (DPI-C)
    ldflags: str = ""  # extra linker flags of the executable
    opt: str = DEFAULT_OPT

    def key(self) -> str:
        h = hashlib.sha256()

        def feed(label: str, data: bytes) -> None:
            h.update(label.encode() + b"\0" + len(data).to_bytes(8, "little") + data)

        feed("recipe", str(RECIPE_VERSION).encode())
        feed("toplevel", self.toplevel.encode())
        for path in self.sources + self.cpp_sources:
            feed("source:" + path.name, path.read_bytes())
        for folder in self.includes:
            for path in sorted(folder.glob("*.vh")) + sorted(folder.glob("*.svh")):
                feed("include:" + path.name, path.read_bytes())
        feed("parameters", json.dumps(dict(sorted(self.parameters.items()))).encode())
        feed("public", json.dumps(list(self.public_ports)).encode())
        feed("args", json.dumps(list(self.verilator_args) + [self.opt, self.ldflags]).encode())
        feed("tools", json.dumps(_tool_versions()).encode())
        return h.hexdigest()[:20]


@dataclass(frozen=True)
class BuiltModel:
    """A finished build: run ``executable`` with the cocotb environment."""

    toplevel: str
    directory: Path
    executable: Path
    key: str
    cached: bool  # True when it was found in the cache (nothing was built)
    seconds: float  # time spent in build_model()
    parameters: Mapping[str, int]


def _tool_versions() -> dict[str, str]:
    versions = {}
    for dist in ("verilator", "cocotb"):
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[dist] = "?"
    root = os.environ.get("VERILATOR_ROOT", "")
    versions["verilator_root"] = root
    versions["cxx"] = shutil.which("g++") or shutil.which("c++") or "?"
    versions["cpu"] = _cpu_signature()
    return versions


@functools.lru_cache(maxsize=1)
def _cpu_signature() -> str:
    """The machine and its CPU flags (the model is built with -march=native)."""
    flags = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                flags = line.split(":", 1)[1].strip()
                break
    return platform.machine() + ":" + hashlib.sha256(flags.encode()).hexdigest()[:12]


def rtl_sources(rtl_dir: Path = RTL_DIR) -> tuple[Path, ...]:
    """All Verilog files of rtl/ (the top is picked by name; unused modules cost nothing)."""
    return tuple(sorted(rtl_dir.glob("*.v")))


def engine_spec(config: EngineConfig = EngineConfig(), *, harness: bool = False) -> BuildSpec:
    """The build of the engine (or of the sim harness around it) for ``config``."""
    sources = rtl_sources()
    if not any(p.name == f"{ENGINE_TOP}.v" for p in sources):
        raise FileNotFoundError(f"{RTL_DIR / (ENGINE_TOP + '.v')} does not exist (yet)")
    params = config.parameters()
    if harness:
        args = DEFAULT_VERILATOR_ARGS + HARNESS_ARGS
        if not re.search(rb"parameter\s+integer\s+IN_WORDS\b",
                         (RTL_DIR / f"{ENGINE_TOP}.v").read_bytes()):
            if config.in_words != 1:
                raise ValueError("this engine's input is 64-bit (no IN_WORDS); in_words "
                                 "must be 1")
            args += ("-DCOV_SIM_ENGINE_64BIT_INPUT",)
        return BuildSpec(toplevel="cov_sim_harness",
                         sources=sources + (HARNESS_DIR / "cov_sim_harness.v",),
                         includes=(RTL_DIR,), parameters=params, public_ports=HARNESS_PORTS,
                         verilator_args=args,
                         cpp_sources=(HARNESS_DIR / "cov_sim_dma.cpp",),
                         ldflags=HARNESS_LDFLAGS)
    return BuildSpec(toplevel=ENGINE_TOP, sources=sources, includes=(RTL_DIR,),
                     parameters=params, public_ports=ENGINE_PORTS)


def _control_file(spec: BuildSpec) -> str:
    lines = ["`verilator_config"]
    for pattern in spec.public_ports:
        lines.append(f'public_flat_rw -module "{spec.toplevel}" -var "{pattern}"')
    return "\n".join(lines) + "\n"


def _lean_runner(opt: str, cancel: threading.Event | None = None,
                 cpp_sources: tuple[Path, ...] = (), ldflags: str = ""):
    """A cocotb Verilator runner without ``--public-flat-rw``, with a chosen -O, whose
    commands end when ``cancel`` is set (plus ``cpp_sources`` and ``ldflags``, which the
    runner's own command does not take)."""
    from cocotb_tools.runner import Verilator

    class LeanVerilator(Verilator):
        def _execute_cmds(self, cmds, cwd, stdout=None):
            # the runner's own loop (subprocess.run) cannot be interrupted
            for cmd in cmds:
                code = run_cancellable(cmd, cwd, self.env, stdout, cancel)
                if code != 0:
                    raise RuntimeError(f"Command failed with return code: {code}")

        def _build_command(self):
            cmds = super()._build_command()
            verilate = [a for a in cmds[0] if a != "--public-flat-rw"]
            verilate += [str(p) for p in cpp_sources]
            if ldflags:
                verilate += ["-LDFLAGS", ldflags]
            make = list(cmds[1])
            if "-j" in make:
                make[make.index("-j") + 1] = str(min(2, os.cpu_count() or 1))
            make += [f"OPT_FAST={opt}", f"OPT_SLOW={opt}", "OPT_GLOBAL=-O1",
                     # The PyPI wheel's verilated.mk leaves this empty, so a model big
                     # enough to be split into several files (precompiled header) fails
                     # with "Vtop__pch.h.fast: linker input file not found".
                     "CFG_CXXFLAGS_PCH_I=-include"]
            if "--timing" in verilate:
                # the wheel's verilated.mk also leaves the coroutine flags empty
                make += ["CFG_CXXFLAGS_STD=-std=gnu++20", "CFG_CXXFLAGS_COROUTINES=-fcoroutines"]
            return [verilate, make]

    return LeanVerilator()


def lookup(spec: BuildSpec, cache: Path | None = None) -> BuiltModel | None:
    """The cached build of ``spec``, or None. Never builds."""
    start = time.perf_counter()
    key = spec.key()
    directory = (cache or cache_root()) / f"{spec.toplevel}-{key}"
    return _finished(directory, spec, key, start)


def _finished(directory: Path, spec: BuildSpec, key: str, start: float) -> BuiltModel | None:
    stamp = directory / STAMP
    executable = directory / spec.toplevel
    if stamp.is_file() and executable.is_file() and os.access(executable, os.X_OK):
        with contextlib.suppress(OSError):
            os.utime(stamp)  # last use, for pruning
        return BuiltModel(spec.toplevel, directory, executable, key, True,
                          time.perf_counter() - start, dict(spec.parameters))
    return None


def build(spec: BuildSpec, *, cache: Path | None = None, force: bool = False,
          log: Log | None = None, cancel: threading.Event | None = None) -> BuiltModel:
    """Build ``spec`` unless the cache already holds it; return the model.

    Safe against concurrent builders (an flock per key): the second waits and then
    finds the finished build. Setting ``cancel`` (from any thread) ends a build or a
    wait at once with BuildCancelled; the half-built folder is removed.
    """
    log = log or _default_log
    start = time.perf_counter()
    key = spec.key()
    root = cache or cache_root()
    directory = root / f"{spec.toplevel}-{key}"
    if not force:
        found = _finished(directory, spec, key, start)
        if found is not None:
            return found
    root.mkdir(parents=True, exist_ok=True)
    lock_path = root / f"{spec.toplevel}-{key}.lock"
    with open(lock_path, "w") as lock:
        _lock(lock, directory.name, log, cancel)
        if not force:
            found = _finished(directory, spec, key, start)
            if found is not None:
                return found
        _run_build(spec, directory, log, cancel)
        slim(directory, spec.toplevel)
        (directory / STAMP).write_text(json.dumps({
            "toplevel": spec.toplevel, "key": key, "parameters": dict(spec.parameters),
            "sources": [str(p) for p in spec.sources], "tools": _tool_versions(),
            "seconds": round(time.perf_counter() - start, 2)}, indent=1))
    prune(root, keep=KEEP_BUILDS)
    seconds = time.perf_counter() - start
    log(f"[build] {spec.toplevel} {_params_text(spec.parameters)} built in {seconds:.1f} s "
        f"-> {directory}")
    return BuiltModel(spec.toplevel, directory, directory / spec.toplevel, key, False, seconds,
                      dict(spec.parameters))


def _lock(lock, name: str, log: Log, cancel: threading.Event | None) -> None:
    """Take the build's flock; while another process builds, wait (cancellably)."""
    waiting = False
    while True:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if not waiting:
                log(f"[build] another process is building {name}; waiting")
                waiting = True
        if cancel is not None and cancel.wait(0.2):
            raise BuildCancelled("the build was cancelled")
        if cancel is None:
            time.sleep(0.2)


def _params_text(params: Mapping[str, int]) -> str:
    return " ".join(f"{k}={v}" for k, v in params.items())


def _run_build(spec: BuildSpec, directory: Path, log: Log,
               cancel: threading.Event | None) -> None:
    if directory.exists():
        shutil.rmtree(directory)
    directory.mkdir(parents=True)
    vlt = directory / "public_ports.vlt"
    vlt.write_text(_control_file(spec))
    log_file = directory / "build.log"
    log_file.touch()
    log(f"[build] building {spec.toplevel} {_params_text(spec.parameters)} from "
        f"{spec.sources[0].parent} into {directory} "
        f"(log: {log_file})")
    from cocotb_tools.runner import VerilatorControlFile

    runner = _lean_runner(spec.opt, cancel, spec.cpp_sources, spec.ldflags)
    runner.log.setLevel("WARNING")
    error: list[BaseException] = []

    def work() -> None:
        try:
            runner.build(sources=[VerilatorControlFile(vlt), *spec.sources],
                         includes=list(spec.includes), parameters=dict(spec.parameters),
                         build_args=list(spec.verilator_args), hdl_toplevel=spec.toplevel,
                         build_dir=directory, always=True, log_file=log_file)
        except BaseException as exc:  # noqa: BLE001 - reported below
            error.append(exc)

    thread = threading.Thread(target=work, name="verilator-build", daemon=True)
    thread.start()
    follow_build_log(log_file, thread, log)
    thread.join()
    if error and isinstance(error[0], BuildCancelled):
        shutil.rmtree(directory, ignore_errors=True)
        log(f"[build] {spec.toplevel} cancelled")
        raise error[0]
    if error:
        tail = "\n".join(log_file.read_text(errors="replace").splitlines()[-30:])
        raise RuntimeError(f"building {spec.toplevel} failed ({error[0]}); "
                           f"last lines of {log_file}:\n{tail}")


def build_engine(config: EngineConfig = EngineConfig(), *, harness: bool = False,
                 cache: Path | None = None, force: bool = False, log: Log | None = None,
                 cancel: threading.Event | None = None) -> BuiltModel:
    """Build (or find in the cache) the engine model for ``config``."""
    return build(engine_spec(config, harness=harness), cache=cache, force=force, log=log,
                 cancel=cancel)


def _describe(model: BuiltModel) -> str:
    how = "cached" if model.cached else "built"
    return f"{how} in {model.seconds:.3f} s: {model.executable}"


def main(argv: Iterable[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fpga_sim.build", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = EngineConfig()
    parser.add_argument("--lanes", type=int, default=defaults.lanes)
    parser.add_argument("--max-n", type=int, default=defaults.max_n)
    parser.add_argument("--max-state", type=int, default=defaults.max_state)
    parser.add_argument("--out-words", type=int, default=defaults.out_words)
    parser.add_argument("--in-words", type=int, default=defaults.in_words)
    parser.add_argument("--direct", action="store_true",
                        help="the bare engine as the top (Coprocessor(harness=False)); default: "
                             "the sim harness around it, as the Coprocessor uses")
    parser.add_argument("--force", action="store_true", help="rebuild even if cached")
    parser.add_argument("--cache", type=Path, default=None,
                        help=f"cache folder (default {cache_root()})")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(list(argv) if argv is not None else None)
    config = EngineConfig(lanes=args.lanes, max_n=args.max_n, max_state=args.max_state,
                          out_words=args.out_words, in_words=args.in_words)
    model = build_engine(config, harness=not args.direct, cache=args.cache, force=args.force)
    if args.json:
        out = asdict(model)
        out.update(directory=str(model.directory), executable=str(model.executable))
        print(json.dumps(out))
    else:
        print(f"{config.describe()}: {_describe(model)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

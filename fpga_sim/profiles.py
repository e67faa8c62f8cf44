"""Hardware profiles: the device configurations the simulated coprocessor reports time for.

A profile is one row of ``fpga_sim/profiles.json``: a device, the engine parameters
(LANES, OUT_WORDS, IN_WORDS, MAX_N, MAX_STATE), the clock and where it comes from (a
nextpnr place-and-route report of an engine on that device, or an assumption marked as
such when only a Yosys synthesis exists), the resources used and available, the hash of
the RTL the record was made from, and the host link that device would use. The table is
generated, never edited: ``python -m bench.profiles`` writes it from the synthesis and
P&R records in ``bench/synth.json`` (see bench/README.md).

    from fpga_sim import profiles
    p = profiles.default()                  # the default profile (a P&R clock)
    p = profiles.get("ecp5-85f-l1")         # ValueError listing the names if unknown
    p.clock_hz, p.clock_source, p.link.time_s(bytes_moved)
    profiles.rtl_hash()                     # the RTL this package simulates
    profiles.rtl_mismatch(p)                # None, or a sentence naming both hashes

``$COV_ACCEL_PROFILES`` names another table of the same form instead of the committed one.

**RTL hash.** ``sha256`` over every ``*.v`` and ``*.vh`` file of the engine's RTL folder
(``rtl/`` in a checkout, ``share/cov_accel/rtl`` in an install: ``fpga_sim.build.RTL_DIR``),
in the order of their file names; for each file, its name, a NUL byte, its length as 8
little-endian bytes, then its contents. This is what the simulator builds and what the
synthesis reads (both take all of ``rtl/*.v`` with ``rtl/`` as the include folder), and
it needs no git, so an installed package computes it too. Shown shortened to 12 hex
digits. A record made from other RTL stays usable; its hash differs, and the node and
the Coprocessor say so at start.

**Link time.** ``link_time_s = bytes / bandwidth + transfers x latency``: the job's
input and output words (8 bytes each) at the link's effective bandwidth, one after the
other, plus a fixed latency per DMA transfer (two per job: input, output). It is a
serial model (no overlap of the transfers with each other or with compute), so
``device_time_s = fpga_time_s + link_time_s`` is an upper bound for a device whose DMA
streams while the engine computes, and a fair figure for one that does not.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

PROFILES_JSON = Path(__file__).resolve().with_name("profiles.json")
# another table instead of the committed one (tests, or a lab's own measured profiles)
PROFILES_ENV = "COV_ACCEL_PROFILES"
WORD_BYTES = 8  # the engine's streams carry 64-bit words
TRANSFERS_PER_JOB = 2  # one DMA transfer in, one out
SHORT_HASH = 12

# what "clock_kind" may say, strongest first
PLACE_AND_ROUTE = "place-and-route"
ASSUMED = "assumed"
CLOCK_KINDS = (PLACE_AND_ROUTE, ASSUMED)


@dataclass(frozen=True)
class LinkModel:
    """The host link a device would use: effective bandwidth and latency per transfer."""

    name: str
    bandwidth_bytes_per_s: float  # effective, one direction
    nominal_bytes_per_s: float  # the line rate after encoding, one direction
    latency_s: float  # per DMA transfer
    source: str  # where the figures come from, and what is nominal or assumed

    def time_s(self, bytes_moved: int, transfers: int = TRANSFERS_PER_JOB) -> float:
        """Seconds to move ``bytes_moved`` in ``transfers`` DMA transfers (serial model)."""
        return bytes_moved / self.bandwidth_bytes_per_s + transfers * self.latency_s

    def describe(self) -> str:
        return (f"{self.name}: {self.bandwidth_bytes_per_s / 1e6:,.0f} MB/s effective "
                f"(nominal {self.nominal_bytes_per_s / 1e6:,.0f} MB/s), "
                f"{self.latency_s * 1e6:g} us per transfer")


@dataclass(frozen=True)
class Profile:
    """One supported configuration (a row of profiles.json)."""

    name: str
    device: str
    lanes: int
    out_words: int
    in_words: int
    max_n: int
    max_state: int
    clock_hz: float
    clock_kind: str  # PLACE_AND_ROUTE or ASSUMED
    clock_source: str  # one line: tool, device, figure, RTL hash
    rtl_sha256: str  # of the RTL the clock record was made from ("" if unknown)
    link: LinkModel
    resources: Mapping[str, Mapping[str, int | None]] = field(default_factory=dict)
    records: Mapping[str, str] = field(default_factory=dict)  # role -> synth.json target
    notes: str = ""

    @property
    def placed_and_routed(self) -> bool:
        return self.clock_kind == PLACE_AND_ROUTE

    def link_time_s(self, in_words: int, out_words: int) -> float:
        """The host link's time for a job streaming ``in_words`` + ``out_words`` words."""
        return self.link.time_s(WORD_BYTES * (int(in_words) + int(out_words)))

    def describe(self) -> str:
        return (f"{self.name}: {self.device}, LANES={self.lanes} OUT_WORDS={self.out_words} "
                f"IN_WORDS={self.in_words}, {self.clock_hz / 1e6:g} MHz ({self.clock_kind})")


@dataclass(frozen=True)
class ProfileTable:
    profiles: Mapping[str, Profile]
    default_name: str
    generated_by: str = ""

    @property
    def names(self) -> list[str]:
        return list(self.profiles)


def _profile(row: Mapping) -> Profile:
    link = LinkModel(**row["link"])
    fields = {k: v for k, v in row.items() if k != "link"}
    profile = Profile(link=link, **fields)
    if profile.clock_kind not in CLOCK_KINDS:
        raise ValueError(f"profile {profile.name}: clock_kind {profile.clock_kind!r} is not "
                         f"one of {', '.join(CLOCK_KINDS)}")
    if not (profile.clock_hz > 0 and link.bandwidth_bytes_per_s > 0 and link.latency_s >= 0):
        raise ValueError(f"profile {profile.name}: clock, bandwidth and latency must be "
                         f"positive")
    return profile


def parse(data: Mapping) -> ProfileTable:
    """A profile table from its JSON form (what ``bench.profiles`` writes)."""
    profiles = {}
    for row in data["profiles"]:
        p = _profile(row)
        profiles[p.name] = p
    default_name = data["default"]
    if default_name not in profiles:
        raise ValueError(f"the default profile {default_name!r} is not in the table")
    if not profiles[default_name].placed_and_routed:
        raise ValueError(f"the default profile {default_name!r} has no placed-and-routed "
                         f"clock")
    return ProfileTable(profiles, default_name, str(data.get("generated_by", "")))


@functools.lru_cache(maxsize=4)
def _load(path: Path) -> ProfileTable:
    return parse(json.loads(path.read_text()))


def load(path: str | Path | None = None) -> ProfileTable:
    """The profile table at ``path``; default: ``$COV_ACCEL_PROFILES`` if set, else the
    committed ``fpga_sim/profiles.json``."""
    if path is None:
        path = os.environ.get(PROFILES_ENV) or PROFILES_JSON
    return _load(Path(path).resolve())


def names() -> list[str]:
    return load().names


def default() -> Profile:
    """The default profile: one whose clock is placed and routed."""
    table = load()
    return table.profiles[table.default_name]


def get(name: str | Profile | None) -> Profile:
    """The profile called ``name`` (None: the default); ValueError naming the known ones."""
    if isinstance(name, Profile):
        return name
    if name is None or name == "":
        return default()
    table = load()
    try:
        return table.profiles[name]
    except KeyError:
        raise ValueError(f"unknown hardware profile {name!r}; the profiles are "
                         f"{', '.join(table.names)} (fpga_sim/profiles.json)") from None


def clock_source(profile: Profile, clock_hz: float | None = None) -> str:
    """The one-line ``clock_source`` of a timing record: the profile and its clock's origin,
    or the explicit ``clock_hz`` that overrides it."""
    if clock_hz is None:
        return f"profile {profile.name}: {profile.clock_source}"
    return (f"clock_hz {clock_hz / 1e6:g} MHz given, overriding profile {profile.name} "
            f"({profile.clock_hz / 1e6:g} MHz, {profile.clock_kind})")


# ------------------------------------------------------------------ RTL hash

def hash_contents(files: Iterable[tuple[str, bytes]]) -> str:
    """The RTL hash of (file name, contents) pairs (see the module docstring)."""
    h = hashlib.sha256()
    for name, data in sorted(files):
        h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def is_rtl_file(name: str) -> bool:
    return name.endswith((".v", ".vh"))


def rtl_files(rtl_dir: Path) -> list[Path]:
    return sorted((p for p in rtl_dir.iterdir() if p.is_file() and is_rtl_file(p.name)),
                  key=lambda p: p.name)


def rtl_hash(rtl_dir: str | Path | None = None) -> str:
    """The hash of the RTL in ``rtl_dir`` (default: the RTL this package simulates)."""
    if rtl_dir is None:
        from fpga_sim.build import RTL_DIR  # the folder the simulator is built from

        rtl_dir = RTL_DIR
    rtl_dir = Path(rtl_dir)
    if not rtl_dir.is_dir():
        raise FileNotFoundError(f"no RTL folder at {rtl_dir}")
    return hash_contents((p.name, p.read_bytes()) for p in rtl_files(rtl_dir))


def short(digest: str) -> str:
    return digest[:SHORT_HASH] if digest else "unknown"


def rtl_mismatch(profile: Profile, simulated: str | None = None) -> str | None:
    """None when ``profile`` was made from the RTL simulated here, else a sentence for the
    log naming both hashes."""
    try:
        simulated = simulated or rtl_hash()
    except OSError as exc:
        return f"the simulated RTL could not be hashed ({exc})"
    if profile.rtl_sha256 and profile.rtl_sha256 == simulated:
        return None
    made = short(profile.rtl_sha256) if profile.rtl_sha256 else "unknown: not committed"
    return (f"profile {profile.name}'s clock ({profile.clock_hz / 1e6:g} MHz) was measured "
            f"on other RTL (sha256 {made}) than the simulated RTL (sha256 {short(simulated)}); "
            f"the cycles are this RTL's")

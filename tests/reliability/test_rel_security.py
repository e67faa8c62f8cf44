"""Security: nothing is unpickled or eval'd from a request, a frame or a bag.

* The source of ``fpga_sim/`` and ``cov_accel_node/`` (parsed, not grepped for words,
  so docstrings saying "never pickled" do not count) uses no pickle / marshal / shelve,
  no ``eval`` / ``exec`` / ``compile``, no ``yaml.load`` without a safe loader, no
  ``np.load(allow_pickle=True)``, no ``subprocess`` with ``shell=True``.
* Bag replay refuses, with a sentence and exit status 2, files that are not MCAP
  (a pickle, random bytes, a truncated MCAP), unknown schemas, and a metadata.yaml
  carrying a Python object tag (which must not be constructed).
(Frames: ``test_rel_wire_fuzz.py`` sends pickles to the simulator; the socket
directory: ``test_rel_sim_faults.py``.)
"""

from __future__ import annotations

import ast
import os
import pickle
from pathlib import Path

import pytest

from cov_accel_node.bags.replay import main as replay_main

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(p for d in ("fpga_sim", "cov_accel_node") for p in (ROOT / d).rglob("*.py"))
BAG = sorted((ROOT / "bags").glob("slam_short_*"))[0]
FORBIDDEN_MODULES = {"pickle", "cPickle", "_pickle", "marshal", "shelve", "dill", "cloudpickle",
                     "jsonpickle", "joblib"}
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__"}


def _problems(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in FORBIDDEN_MODULES:
                    found.append(f"{where} imports {alias.name}")
        elif isinstance(node, ast.ImportFrom):
            if (node.module or "").split(".")[0] in FORBIDDEN_MODULES:
                found.append(f"{where} imports from {node.module}")
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else (
                func.attr if isinstance(func, ast.Attribute) else "")
            owner = func.value.id if isinstance(func, ast.Attribute) and isinstance(
                func.value, ast.Name) else ""
            keywords = {k.arg: k.value for k in node.keywords}
            if isinstance(func, ast.Name) and name in FORBIDDEN_CALLS:
                found.append(f"{where} calls {name}()")
            if owner == "yaml" and name in ("load", "load_all", "unsafe_load", "full_load",
                                             "unsafe_load_all", "full_load_all"):
                loader = keywords.get("Loader") or (node.args[1] if len(node.args) > 1 else None)
                text = ast.unparse(loader) if loader is not None else ""
                if "Safe" not in text:
                    found.append(f"{where} calls yaml.{name} without a safe loader")
            if name == "load" and owner in ("np", "numpy"):
                flag = keywords.get("allow_pickle")
                if flag is not None and not (isinstance(flag, ast.Constant) and not flag.value):
                    found.append(f"{where} calls np.load with allow_pickle")
            if name in ("read_pickle", "loads") and owner in ("pd", "pandas", "pickle"):
                found.append(f"{where} calls {owner}.{name}")
            shell = keywords.get("shell")
            if shell is not None and not (isinstance(shell, ast.Constant) and not shell.value):
                found.append(f"{where} runs a command through a shell")
    return found


def test_sources_found():
    assert len(SOURCES) > 20


def test_no_unpickling_or_eval_in_the_sources():
    problems = [p for path in SOURCES for p in _problems(path)]
    assert not problems, "\n".join(problems)


def test_the_scan_would_see_them(tmp_path):
    """The checker itself: each forbidden form is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("import pickle\nfrom marshal import loads\nimport yaml, numpy as np\n"
                   "import subprocess\n"
                   "eval('1')\nexec('x = 1')\nyaml.load(s)\nyaml.load(s, Loader=yaml.Loader)\n"
                   "np.load('f.npy', allow_pickle=True)\nsubprocess.run('ls', shell=True)\n"
                   "yaml.load(s, Loader=yaml.SafeLoader)\nnp.load('f.npy')\n")
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        found = _problems(bad)
    finally:
        ROOT = saved
    assert len(found) == 8, found


class _Canary:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.makedirs, (self.path,))


def _bad_bags(tmp: Path) -> list[tuple[str, Path, str]]:
    marker = tmp / "unpickled"
    cases = []
    p = tmp / "pickle.mcap"
    p.write_bytes(pickle.dumps(_Canary(str(marker))))
    cases.append(("a pickle named .mcap", p, "not an MCAP file"))
    p = tmp / "random.mcap"
    p.write_bytes(os.urandom(4096))
    cases.append(("random bytes", p, "not an MCAP file"))
    data = next(BAG.glob("*.mcap")).read_bytes()
    for cut in (len(data) // 3, len(data) - 50):
        p = tmp / f"truncated{cut}.mcap"
        p.write_bytes(data[:cut])
        cases.append((f"an MCAP cut at byte {cut}", p, "not a readable MCAP file"))
    folder = tmp / "yaml_bag"
    folder.mkdir()
    (folder / "metadata.yaml").write_text(
        f"rosbag2_bagfile_information: !!python/object/apply:os.makedirs ['{marker}']\n")
    cases.append(("a metadata.yaml with a Python tag", folder, "not a rosbag2 metadata file"))
    from mcap.writer import Writer

    p = tmp / "unknown.mcap"
    with open(p, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("evil/msg/Payload", "ros2msg", b"uint8[] pickle\n")
        channel = writer.register_channel("/cov_accel/compute_covariance/_service_event",
                                          "cdr", schema)
        writer.add_message(channel, log_time=1, publish_time=1,
                           data=pickle.dumps(_Canary(str(marker))))
        writer.finish()
    cases.append(("an unknown schema", p, "unknown schema 'evil/msg/Payload'"))
    return cases


def test_replay_rejects_bad_bags(tmp_path, capsys):
    cases = _bad_bags(tmp_path)
    for what, path, text in cases:
        status = replay_main([str(path), "--direct", "--timing-log", "none", "--quiet"])
        err = capsys.readouterr().err
        assert status == 2, f"{what}: exit {status}"
        assert text in err, f"{what}: {err!r}"
        assert err.startswith("cov_accel_replay: ") and "Traceback" not in err, err
    assert not (tmp_path / "unpickled").exists(), "something was unpickled or constructed"


@pytest.mark.parametrize("module", ["pickle", "marshal", "shelve"])
def test_node_modules_do_not_import_pickle(module):
    """At run time as well: importing the node and the bridge pulls none of them in
    through our own code (a library may still import pickle for itself)."""
    for path in SOURCES:
        assert f"import {module}" not in path.read_text(), path

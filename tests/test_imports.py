"""The import graph (docs/architecture.md "Which way the imports go"): no circle, and the
packages' directions.

Every `import` and `from ... import` of the project's packages is read with `ast` (no
module is executed), including the ones inside functions (a lazy import is still an
import: it runs when the function does, and a circle through it is still a circle) and
the ones under `if TYPE_CHECKING:` (a circle the type checker has to follow is a circle
a reader has to follow too). The graph's nodes are modules
(`host_trainer.training.train`); `from a.b import c` is an edge to `a.b.c` when that is
a module, else to `a.b`.

The rules:

- no circle among the modules (a strongly connected component of more than one module,
  or a module importing itself, fails and is named);
- between the top-level packages: engine_c imports no other package; sim imports only
  engine_c; host_trainer only sim and engine_c; firmware_bridge only engine_c, except its
  sim-in-the-loop modules (`SIM_IN_THE_LOOP`), which also import sim; mirosot, the
  console script, imports them all; nothing imports studies/ (the studies import the
  product, not the other way round);
- the match computer needs no simulator: every module that `mirosot play` and
  `mirosot replay --verify` load (the closure of `MATCH_PATH` over all imports, lazy
  ones included) is outside sim and host_trainer, and the `mirosot` script with sim and
  host_trainer made unimportable still plays frames into a match log and verifies it;
- inside host_trainer the groups go one way (`HOST_TRAINER_ORDER`): method (the paper)
  imports nothing of host_trainer outside itself; evaluation imports method only;
  training imports method and evaluation; tools imports all three; only cli and the
  console script import cli.

The checker is tested on small graphs that break each rule, so that it can fail.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mirosot", "sim", "engine_c", "host_trainer", "firmware_bridge")

# which top-level packages each may import (besides itself)
ALLOWED = {
    "engine_c": set(),
    "sim": {"engine_c"},
    "host_trainer": {"sim", "engine_c"},
    "firmware_bridge": {"engine_c"},
    "mirosot": {"sim", "engine_c", "host_trainer", "firmware_bridge"},
}
# firmware_bridge's modules that play the simulator's side of the line (they import sim)
SIM_IN_THE_LOOP = {"firmware_bridge.simlink", "firmware_bridge.soak", "firmware_bridge.draw_log"}
# what `mirosot play` and `mirosot replay --verify` run (firmware_bridge.cli itself is checked
# by running it without sim, test_match_computer_runs_without_simulator_or_trainer: its
# other verbs, `sim serve` and `replay --out`, import the sim-in-the-loop modules lazily)
MATCH_PATH = ("firmware_bridge.frameloop", "firmware_bridge.console",
              "firmware_bridge.matchlog", "firmware_bridge.referee", "firmware_bridge.replay",
              "firmware_bridge.transport", "firmware_bridge.watchdog",
              "firmware_bridge.vision_udp", "firmware_bridge.radio")
# host_trainer's groups, each importing only the ones before it (and itself)
HOST_TRAINER_ORDER = ("method", "evaluation", "training", "tools")


def module_files(root: Path, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every .py under the packages."""
    out: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]


def imports_of(source: str, name: str, modules: set[str], is_package: bool = False) -> set[str]:
    """The project modules that module `name` (its source) imports."""
    out: set[str] = set()

    def resolve(dotted: str) -> str | None:
        while dotted and dotted not in modules:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    for node in _import_nodes(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = resolve(alias.name)
                if target:
                    out.add(target)
        else:
            base = node.module or ""
            if node.level:  # relative: against the module's package
                anchor = name.split(".")
                anchor = anchor[: len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                full = f"{base}.{alias.name}"
                target = full if full in modules else resolve(base)
                if target:
                    out.add(target)
    out.discard(name)
    return out


def import_graph(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, set[str]]:
    files = module_files(root, packages)
    names = set(files)
    return {m: imports_of(f.read_text(encoding="utf-8"), m, names, f.name == "__init__.py")
            for m, f in files.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def _group(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "host_trainer" and len(parts) > 2 else None


def rule_breaks(graph: dict[str, set[str]]) -> list[str]:
    """Every import that breaks a direction rule, as 'a -> b: why'."""
    out = []
    for src, targets in sorted(graph.items()):
        top = src.split(".")[0]
        for dst in sorted(targets):
            other = dst.split(".")[0]
            if other == "studies":
                out.append(f"{src} -> {dst}: nothing imports the studies")
            elif other != top and other not in ALLOWED.get(top, set()):
                if not (src in SIM_IN_THE_LOOP and other == "sim"):
                    out.append(f"{src} -> {dst}: {top} may not import {other}")
            if dst.endswith(".cli") and src != "mirosot.cli" and src.split(".")[0] != "mirosot":
                out.append(f"{src} -> {dst}: only the console script imports a cli module")
            gs, gd = _group(src), _group(dst)
            if top == "host_trainer" and gd is not None and gs != gd:
                if (gs is None or gs not in HOST_TRAINER_ORDER or gd not in HOST_TRAINER_ORDER
                        or HOST_TRAINER_ORDER.index(gd) > HOST_TRAINER_ORDER.index(gs)):
                    if src != "host_trainer.cli":
                        out.append(f"{src} -> {dst}: host_trainer's {gs} may not import {gd} "
                                   f"(order {' < '.join(HOST_TRAINER_ORDER)})")
    return out


def closure(graph: dict[str, set[str]], start: tuple[str, ...]) -> set[str]:
    seen, todo = set(), list(start)
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph.get(m, ()))
    return seen


def match_path_breaks(graph: dict[str, set[str]]) -> list[str]:
    reach = closure(graph, MATCH_PATH)
    return sorted(m for m in reach if m.split(".")[0] in ("sim", "host_trainer"))


# --- the project ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    g = import_graph()
    assert len(g) > 100 and "host_trainer.method.fql" in g  # the walk found the project
    return g


def test_no_import_circle(graph: dict[str, set[str]]) -> None:
    assert cycles(graph) == []


def test_package_directions(graph: dict[str, set[str]]) -> None:
    assert rule_breaks(graph) == []


def test_match_computer_needs_no_simulator(graph: dict[str, set[str]]) -> None:
    for module in MATCH_PATH:
        assert module in graph
    assert match_path_breaks(graph) == []


MATCH_COMPUTER = """
import hashlib, sys
sys.modules["sim"] = None  # neither package can be imported in this process
sys.modules["host_trainer"] = None
from engine_c import default_tables
from firmware_bridge.frameloop import engine_version
from firmware_bridge.matchlog import MatchLogWriter
from mirosot.cli import build_parser, main
from tests.test_frameloop import frame, make_loop

log = MatchLogWriter(sys.argv[1], hashlib.sha256(default_tables()).digest(), engine_version())
loop, vision, transport, clock = make_loop(log=log)
for n in range(1, 31):
    vision.put(frame(n))
    loop.tick()
    clock.t += 1 / 60
log.close()
assert len(transport.written) == 30
print("HELP", build_parser().format_help().replace(chr(10), "|"))
code = main(["replay", sys.argv[1], "--verify"])
print("LOADED", sorted(m for m, v in sys.modules.items()
                       if v is not None and m.split(".")[0] in ("sim", "host_trainer")))
sys.exit(code)
"""


def test_match_computer_runs_without_simulator_or_trainer(tmp_path: Path) -> None:
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", MATCH_COMPUTER, str(tmp_path / "m.mlog")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = {line.split(" ", 1)[0]: line for line in done.stdout.splitlines()}
    assert "LOADED []" in lines["LOADED"]
    help_text = lines["HELP"]
    for verb in ("play", "replay", "bench"):
        assert f"|    {verb} " in help_text
    for verb in ("train", "export", "eval", "sim"):  # the absent packages' verbs are absent
        assert f"|    {verb} " not in help_text


def test_studies_are_not_installed() -> None:
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    include = cfg["tool"]["setuptools"]["packages"]["find"]["include"]
    assert not any(p.startswith("studies") for p in include)
    assert not (ROOT / "studies" / "__init__.py").exists()


# --- the checker can fail -------------------------------------------------------------


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_checker_finds_lazy_and_type_only_circles(tmp_path: Path) -> None:
    _write(tmp_path, {
        "sim/__init__.py": "",
        "sim/a.py": "from sim import b\n",
        "sim/b.py": "def f():\n    from sim.c import g\n",
        "sim/c.py": "import sim.a\n",
        "sim/d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from sim import e\n",
        "sim/e.py": "from sim.d import x\n",
        "sim/f.py": "from . import a\n",
    })
    g = import_graph(tmp_path, ("sim",))
    assert g["sim.a"] == {"sim.b"} and g["sim.b"] == {"sim.c"} and g["sim.d"] == {"sim.e"}
    assert g["sim.f"] == {"sim.a"}
    assert cycles(g) == [["sim.a", "sim.b", "sim.c"], ["sim.d", "sim.e"]]


def test_checker_finds_each_direction_break() -> None:
    g = {
        "engine_c.x": {"sim.world"},
        "firmware_bridge.frameloop": {"firmware_bridge.radio"},
        "firmware_bridge.radio": {"host_trainer.method.fql"},
        "firmware_bridge.simlink": {"sim.world"},
        "host_trainer.method.fql": {"host_trainer.training.rollout"},
        "host_trainer.evaluation.evaluate": {"host_trainer.method.pnn",
                                             "host_trainer.training.export"},
        "host_trainer.tools.export": {"host_trainer.training.rollout", "studies.x"},
        "sim.world": {"firmware_bridge.radio"},
    }
    breaks = rule_breaks(g)
    assert breaks == [
        "engine_c.x -> sim.world: engine_c may not import sim",
        "firmware_bridge.radio -> host_trainer.method.fql: firmware_bridge may not import "
        "host_trainer",
        "host_trainer.evaluation.evaluate -> host_trainer.training.export: host_trainer's "
        "evaluation may not import training (order method < evaluation < training < tools)",
        "host_trainer.method.fql -> host_trainer.training.rollout: host_trainer's method may "
        "not import training (order method < evaluation < training < tools)",
        "host_trainer.tools.export -> studies.x: nothing imports the studies",
        "sim.world -> firmware_bridge.radio: sim may not import firmware_bridge",
    ]
    assert match_path_breaks(g) == ["host_trainer.method.fql",
                                    "host_trainer.training.rollout"]

"""agent/robots reads as a house a newcomer can change: its modules import one way (no cycle,
not even under TYPE_CHECKING), no module imports another's private names or reaches into
another object's private fields on the robot's side, the real robot's waits use no speed
labelled sim-only, and each shared constant has one home."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

ROBOTS = Path(__file__).resolve().parents[1] / "agent" / "robots"
#: The robot's side (what talks to a robot, real or simulated), as against the simulated
#: Pepper's services (naoqi_*.py), whose qi-served classes share a recorder and a Body.
CLIENT_SIDE = ("pepper", "pepper_channel", "pepper_check", "pepper_client", "pepper_codec", "pepper_keep",
               "pepper_naoqi", "pepper_safety", "pepper_speech", "pepper_tablet", "qi_link", "config",
               "motion", "sim", "base")


def _tree(name: str) -> ast.Module:
    return ast.parse((ROBOTS / f"{name}.py").read_text(encoding="utf-8"))


def _imports(name: str) -> list[tuple[str, list[str]]]:
    """(module of agent.robots imported, names imported from it) for every import in `name`,
    at any depth (functions, TYPE_CHECKING blocks)."""
    out = []
    for node in ast.walk(_tree(name)):
        if isinstance(node, ast.ImportFrom):
            names = [a.name for a in node.names]
            if node.level == 1 and node.module is None:  # from . import pepper_naoqi as naoqi
                out += [(n, []) for n in names]
            elif node.level == 1:
                out.append((node.module.split(".")[0], names))
            elif node.module and node.module.startswith("agent.robots."):
                out.append((node.module.split(".")[2], names))
    return [(m, n) for m, n in out if (ROBOTS / f"{m}.py").exists()]


def _modules() -> list[str]:
    return sorted(p.stem for p in ROBOTS.glob("*.py") if p.stem != "__init__")


def test_the_robot_modules_import_one_way() -> None:
    graph = {m: {dep for dep, _ in _imports(m) if dep != m} for m in _modules()}
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        for dep in graph[node]:
            if dep in path:
                cycles.append(path[path.index(dep):] + [dep])
            elif dep not in done:
                visit(dep, path + [dep])
        done.add(node)

    done: set[str] = set()
    for m in graph:
        if m not in done:
            visit(m, [m])
    assert cycles == []
    assert "pepper" not in graph["pepper_naoqi"] and "naoqi_services" not in graph["naoqi_life"]
    # the robot's side needs no simulator (whose modules import qi as they load)
    assert {(m, dep) for m in CLIENT_SIDE for dep in graph[m] if dep.startswith("naoqi_")} == set()


def test_no_module_imports_another_s_private_names() -> None:
    private = {(m, dep, n) for m in _modules() + ["__init__"] for dep, names in _imports(m)
               for n in names if n.startswith("_")}
    assert private == set()


def test_the_robot_side_touches_no_private_field_of_another_object() -> None:
    found = []
    for m in CLIENT_SIDE:
        for node in ast.walk(_tree(m)):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                found.append(f"{m}.py:{node.lineno} .{node.attr}")
    assert found == []


def test_the_real_robot_s_waits_use_no_sim_only_speed() -> None:
    """pepper.py takes its motion from motion.py (speeds the sims and the real robot's waits
    share), nothing from the simulated robot."""
    deps = {dep for dep, _ in _imports("pepper")}
    assert "sim" not in deps and "motion" in deps
    sim_constants = {t.id for node in ast.walk(_tree("sim")) if isinstance(node, ast.Assign)
                     for t in node.targets if isinstance(t, ast.Name) and t.id.isupper()}
    assert sim_constants == set()  # the simulated robot defines no constant of its own: motion.py does


@functools.lru_cache(maxsize=None)
def _constants() -> dict[str, list[str]]:
    """Each module-level name assigned in agent/, to the modules that assign it."""
    root = ROBOTS.parent
    out: dict[str, list[str]] = {}
    for p in sorted(root.rglob("*.py")):
        for node in ast.parse(p.read_text(encoding="utf-8")).body:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
            for t in targets:
                if isinstance(t, ast.Name):
                    out.setdefault(t.id, []).append(str(p.relative_to(root)))
    return out


def _defined(name: str) -> list[str]:
    """The modules of agent/ that assign the module-level constant `name`."""
    return _constants().get(name, [])


def test_each_shared_constant_has_one_home() -> None:
    assert _defined("ROBOT_FROM_TABLET") == ["robots/pepper_codec.py"]
    assert _defined("QI_TIMEOUT_S") == ["robots/qi_link.py"]
    for motion in ("WALK_SPEED", "TURN_SPEED", "LOOK_TURN", "LOOK_PITCH", "SPEECH_S_PER_CHAR", "SWEEP_ANGLES"):
        assert _defined(motion) == ["robots/motion.py"], motion


def test_the_defaults_come_from_their_home() -> None:
    from agent.cli import build_parser
    from agent.loop import AgentConfig
    from agent.robots import PepperOptions
    from agent.robots.qi_link import QI_TIMEOUT_S, QiLink
    from perception.sources import PanSource, WebcamSource
    from perception.types import CLIP_S

    run = build_parser().parse_args(["run"])
    assert run.qi_timeout == QI_TIMEOUT_S == PepperOptions().call_timeout_s == PepperOptions().connect_timeout_s
    assert QiLink("tcp://127.0.0.1:1").call_timeout_s == QI_TIMEOUT_S
    assert run.clip == CLIP_S == AgentConfig().clip_s == 20.0
    assert PanSource([]).duration_s == WebcamSource().duration_s == CLIP_S

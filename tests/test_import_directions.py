"""Which part of the code may import which: the allowed directions, written down once.

A *unit* is a subpackage or top-level module of `vehicle_sim` or `groundnav` (``nav``,
``world``, ``simulate``, ``link``, ``bench``...). `ALLOWED` lists, per unit, the units
of its own product it may import (module-level or inside a function, both count);
`BASE` may be imported by every unit of that product. The rules that follow from it:
the navigation filter never sees the world, the controllers, the autopilot, the MAVLink
endpoint, the simulation runner or the evaluation; no product module imports a bench;
the vehicle and the ground station never import each other; `bench_harness` (the
harness both benches share) is imported by the two bench packages only; `mavlink_dialect`
(the wire definition both speak) by each product's one MAVLink adapter only
(`vehicle_sim.mavlink`, `groundnav.link`), and it imports neither product.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRODUCTS = ("vehicle_sim", "groundnav")
HARNESS = "bench_harness"
DIALECT = "mavlink_dialect"

#: Leaf modules any unit of the product may use.
BASE = {
    "vehicle_sim": {"__init__", "files", "geodesy", "quat", "samples"},
    "groundnav": {"__init__", "component_id"},
}

#: unit -> the other units of the same product it may import (besides `BASE`).
ALLOWED: dict[str, dict[str, set[str]]] = {
    "vehicle_sim": {
        # the leaves
        "__init__": set(), "__main__": {"cli"}, "files": set(), "geodesy": set(), "quat": set(),
        "samples": set(), "profile_option": set(),
        # the world and the scenario that configures it
        "world": {"scenario"},
        "scenario": {"world"},
        # the flight computer: filter, controllers, autopilot
        "nav": set(),
        "control": {"nav"},
        "autopilot": {"nav", "control"},
        # the vehicle's MAVLink endpoint speaks the autopilot's and the filter's types, never the runner's
        "mavlink": {"autopilot", "nav"},
        # composition: the closed loop and what runs it
        "simulate": {"world", "scenario", "nav", "control", "autopilot"},
        "flight_vehicle": {"simulate", "nav", "autopilot", "mavlink"},
        "warmup": {"simulate"},
        "signing_options": {"mavlink"},
        "run": {"simulate", "scenario", "autopilot", "mavlink", "flight_vehicle", "profile_option",
                "signing_options", "warmup"},
        "fly": {"simulate", "scenario", "autopilot", "profile_option"},
        "replay": {"nav"},
        "companion": {"nav", "mavlink", "replay"},
        "evaluation": {"simulate", "world", "scenario", "nav", "autopilot", "replay", "profile_option"},
        "campaign": {"evaluation", "simulate", "scenario", "world"},
        "cli": set(),
        # the benchmarks measure everything and are imported by nothing
        "bench": {"world", "scenario", "nav", "control", "autopilot", "mavlink", "simulate",
                  "flight_vehicle", "replay", "companion", "campaign", "evaluation"},
    },
    "groundnav": {
        "__init__": set(), "__main__": {"cli"}, "component_id": set(),
        "formats": {"model"},
        "config": {"formats"},
        "link": {"config", "formats"},
        "model": {"config", "link"},
        "protocol": {"formats", "link", "model"},
        "station": {"config", "link", "model"},
        "commands": {"config", "formats", "link", "model", "protocol", "station"},
        "demo": {"commands", "config", "link", "station", "ui"},
        "ui": {"commands", "config", "demo", "formats", "link", "model", "protocol", "station"},
        "cli": {"commands"},
        "bench": {"commands", "config", "demo", "formats", "link", "model", "protocol", "station", "ui"},
    },
}
#: Units that may import `bench_harness`.
HARNESS_USERS = {("vehicle_sim", "bench"), ("groundnav", "bench")}
#: Units that may import `mavlink_dialect`: the one MAVLink adapter of each product.
DIALECT_USERS = {("vehicle_sim", "mavlink"), ("groundnav", "link")}


def product_sources(root: Path = ROOT) -> list[tuple[str, str]]:
    """(dotted module name, source text) of every module of both products."""
    out = []
    for product in PRODUCTS:
        for path in sorted((root / product).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            out.append((".".join(parts), path.read_text(encoding="utf-8")))
    return out


def _unit(dotted: str) -> tuple[str, str] | None:
    """``vehicle_sim.nav.ins`` -> ("vehicle_sim", "nav"); None outside the products and the harness."""
    parts = dotted.split(".")
    if parts[0] in (HARNESS, DIALECT):
        return (parts[0], "")
    if parts[0] not in PRODUCTS:
        return None
    return (parts[0], parts[1] if len(parts) > 1 else "__init__")


@functools.cache
def _imported(module: str, source: str) -> tuple[str, ...]:
    """Every module name the source imports (absolute, relative ones resolved)."""
    return tuple(_walk_imports(module, source))


def _walk_imports(module: str, source: str) -> Iterable[str]:
    package = module.split(".")[:-1]
    for node in ast.walk(ast.parse(source, module)):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            yield base
            if base in PRODUCTS:  # `from vehicle_sim import geodesy` imports the unit `geodesy`
                yield from (f"{base}.{a.name}" for a in node.names if _is_module(base, a.name))


def _is_module(product: str, name: str) -> bool:
    return (ROOT / product / f"{name}.py").is_file() or (ROOT / product / name).is_dir()


def violations(sources: Iterable[tuple[str, str]]) -> list[str]:
    """Each import that breaks `ALLOWED`, as ``"module imports name: why"``."""
    found = []
    for module, source in sources:
        product, unit = _unit(module)  # type: ignore[misc]
        if unit not in ALLOWED[product]:
            found.append(f"{module}: unit {product}.{unit} is not in ALLOWED: add it with what it may import")
            continue
        allowed = ALLOWED[product][unit] | BASE[product] | {unit}
        for name in _imported(module, source):
            target = _unit(name)
            if target is None:
                continue
            if target[0] == HARNESS:
                if (product, unit) not in HARNESS_USERS:
                    found.append(f"{module} imports {name}: only the bench packages use the bench harness")
            elif target[0] == DIALECT:
                if (product, unit) not in DIALECT_USERS:
                    found.append(f"{module} imports {name}: only vehicle_sim.mavlink and groundnav.link use the dialect")
            elif target[0] != product:
                found.append(f"{module} imports {name}: the vehicle and the ground station never import each other")
            elif target[1] not in allowed:
                found.append(f"{module} imports {name}: {product}.{unit} may not import {target[1]}")
    return found


def test_the_tree_keeps_the_allowed_import_directions():
    sources = product_sources()
    assert len(sources) > 100, "the products were not found"
    assert violations(sources) == []


def test_a_forbidden_import_is_caught():
    """The check fails for each kind of forbidden import added to the real tree."""
    bad = [
        ("vehicle_sim.nav.spy", "from vehicle_sim.world.world import World\n",
         "vehicle_sim.nav may not import world"),
        ("vehicle_sim.nav.spy", "def f():\n    from vehicle_sim import simulate\n",
         "vehicle_sim.nav may not import simulate"),
        ("vehicle_sim.nav.aiding.spy", "from ...evaluation import metrics\n",
         "vehicle_sim.nav may not import evaluation"),
        ("vehicle_sim.mavlink.spy", "import vehicle_sim.simulate\n", "vehicle_sim.mavlink may not import simulate"),
        ("vehicle_sim.world.spy", "from vehicle_sim.bench import world\n", "vehicle_sim.world may not import bench"),
        ("groundnav.link.spy", "from vehicle_sim.mavlink import wire\n", "never import each other"),
        ("groundnav.ui.spy", "import bench_harness\n", "only the bench packages"),
        ("groundnav.protocol.spy", "from mavlink_dialect import common\n", "use the dialect"),
        ("vehicle_sim.newpart", "x = 1\n", "vehicle_sim.newpart is not in ALLOWED"),
    ]
    real = product_sources()
    for module, source, why in bad:
        found = violations([*real, (module, source)])
        assert len(found) == 1 and why in found[0], (module, found)


def test_the_dialect_imports_neither_product():
    for path in sorted((ROOT / DIALECT).glob("*.py")):
        names = _imported(f"{DIALECT}.{path.stem}", path.read_text(encoding="utf-8"))
        assert not [n for n in names if n.split(".")[0] in PRODUCTS], path

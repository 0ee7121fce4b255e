"""The architecture, checked: layers that point one way, no import cycles, every tests/ folder
collected, and no heavy library where a layer must not load it.

The layers, lowest first (README, "Code map"); a module may import its own layer and those below:

0. core        lgrhp_core: numpy, pinocchio, yaml; no ROS
1. ros         lgrhp_ros, the bag file I/O of lgrhp_bags (and the lgrhp_msgs interfaces)
2. algorithms  the TO and RHP loop, the oracle's features and network, the controller's QP and
               schedule, the MuJoCo simulator: each a package of its own, none importing ROS or
               another algorithm package
3. nodes       one module per node (``*_node``): the rclpy shells
4. offline     lgrhp_offline: data set, training, evaluation, bag analysis, benchmarks
5. cli         lgrhp_cli: the ./lgrhp command
"""
from __future__ import annotations

import ast
import configparser
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_DIRS = {"lgrhp_core": "lgrhp_core", "lgrhp_ros": "lgrhp_ros", "lgrhp_bags": "bags", "lgrhp_planner": "planner_node",
                "lgrhp_oracle": "oracle_node", "lgrhp_controller": "controller_node", "lgrhp_sim": "sim_node",
                "lgrhp_offline": "offline", "lgrhp_cli": "ros_ws/lgrhp_cli"}
CORE, ROS, ALGORITHMS, NODES, OFFLINE, CLI = range(6)
LAYER_NAMES = ["core", "ros", "algorithms", "nodes", "offline", "cli"]
NODE_MODULES = {"lgrhp_planner.planner_node", "lgrhp_oracle.oracle_node", "lgrhp_controller.controller_node",
                "lgrhp_sim.sim_node", "lgrhp_sim.terrain_node", "lgrhp_sim.scene_node", "lgrhp_bags.recorder_node",
                "lgrhp_bags.player_node"}
ROS_LIBRARIES = {"rclpy", "lgrhp_msgs", "builtin_interfaces", "geometry_msgs", "nav_msgs", "rosgraph_msgs", "sensor_msgs",
                 "std_msgs", "visualization_msgs", "mcap", "mcap_ros2", "rosbags"}
CORE_LIBRARIES = {"numpy", "pinocchio", "yaml", "ament_index_python"}  # the last: where installed data lies


def layer(module: str) -> int:
    top = module.split(".")[0]
    if module in NODE_MODULES:
        return NODES
    return {"lgrhp_core": CORE, "lgrhp_ros": ROS, "lgrhp_bags": ROS, "lgrhp_msgs": ROS, "lgrhp_offline": OFFLINE,
            "lgrhp_cli": CLI}.get(top, ALGORITHMS)


def project_modules() -> dict[str, Path]:
    modules = {}
    for pkg, folder in PACKAGE_DIRS.items():
        root = REPO / folder
        for path in sorted((root / pkg).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            modules[name] = path
    return modules


def imports_of(module: str, path: Path, known: set[str]) -> set[str]:
    """Every module ``module`` imports, anywhere in its body (lazy imports too), resolved to the
    longest known project module, or to the top-level name of a library."""
    found = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for name in names:
            parts = name.split(".")
            target = next((".".join(parts[:k]) for k in range(len(parts), 0, -1) if ".".join(parts[:k]) in known), None)
            found.add(target or parts[0])
    found.discard(module)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {m: imports_of(m, p, set(modules)) for m, p in modules.items()}


def test_every_node_module_is_in_the_node_layer(graph):
    unlisted = sorted(m for m in graph if m.rsplit(".", 1)[-1].endswith("_node") and m not in NODE_MODULES)
    assert not unlisted, f"node modules missing from NODE_MODULES (they would count as algorithms): {unlisted}"


def test_nothing_imports_upward(graph):
    wrong = []
    for module, targets in graph.items():
        for target in targets:
            if target in graph and layer(target) > layer(module):
                wrong.append(f"{module} ({LAYER_NAMES[layer(module)]}) imports {target} ({LAYER_NAMES[layer(target)]})")
    assert not wrong, "\n".join(wrong)


def test_core_and_algorithms_load_no_ros_and_the_core_only_its_libraries(graph):
    wrong = []
    for module, targets in graph.items():
        if layer(module) == CORE:
            libs = {t for t in targets if t not in graph and t not in sys.stdlib_module_names and t != "__future__"}
            wrong += [f"{module} (core) imports {lib}" for lib in libs - CORE_LIBRARIES]
        if layer(module) == ALGORITHMS:
            wrong += [f"{module} (algorithms) imports {t}" for t in targets
                      if t.split(".")[0] in ROS_LIBRARIES or (t in graph and layer(t) == ROS)]
    assert not wrong, "\n".join(wrong)


def test_algorithm_packages_and_nodes_are_independent_of_each_other(graph):
    wrong = []
    for module, targets in graph.items():
        if layer(module) not in (ALGORITHMS, NODES):
            continue
        for target in targets:
            if target in graph and layer(target) == ALGORITHMS and target.split(".")[0] != module.split(".")[0]:
                wrong.append(f"{module} imports another algorithm package's {target}")
            if target in NODE_MODULES:
                wrong.append(f"{module} imports the node module {target}")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles(graph):
    # Tarjan's strongly connected components over the project's modules
    index, low, stack, on_stack, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in graph:
                continue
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
            # a package importing its own submodules (``__init__`` re-exports) is not a cycle
            if len(component) > 1 and not all(c.startswith(min(component, key=len) + ".") or c == min(component, key=len)
                                               for c in component):
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_layer_check_sees_a_violation(graph):
    """The checks above can fail: a core module importing a node is caught."""
    fake = dict(graph)
    fake["lgrhp_core.terrain"] = graph["lgrhp_core.terrain"] | {"lgrhp_planner.planner_node"}
    with pytest.raises(AssertionError, match="lgrhp_core.terrain"):
        test_nothing_imports_upward(fake)
    fake = dict(graph)
    fake["lgrhp_core.frames"] = graph["lgrhp_core.frames"] | {"lgrhp_core.terrain_gen"}
    fake["lgrhp_core.terrain_gen"] = graph["lgrhp_core.terrain_gen"] | {"lgrhp_core.frames"}
    with pytest.raises(AssertionError, match="import cycles"):
        test_no_import_cycles(fake)


def test_the_oracle_node_does_not_load_casadi():
    code = "import sys, lgrhp_oracle.oracle_node; print('casadi' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True"]


def test_the_core_imports_without_ros():
    code = ("import sys, lgrhp_core.stance, lgrhp_core.terrain_gen, lgrhp_core.cycle, lgrhp_core.talos; "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_every_tests_folder_is_collected():
    ini = configparser.ConfigParser()
    ini.read(REPO / "pytest.ini")
    collected = {(REPO / p).resolve() for p in ini["pytest"]["testpaths"].split()}
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                            capture_output=True, text=True, check=True).stdout.split()
    folders = {(REPO / f).parent.resolve() for f in listed if (REPO / f).parent.name == "tests" and f.endswith(".py")}
    missing = sorted(str(f.relative_to(REPO)) for f in folders if f not in collected)
    assert not missing, f"tests folders pytest.ini does not collect: {missing}"


def test_every_package_declares_its_project_dependencies(graph):
    """Each package's pyproject.toml lists the project packages its modules import."""
    import tomllib

    dist = {pkg: pkg.replace("_", "-") for pkg in PACKAGE_DIRS}
    wrong = []
    for pkg, folder in PACKAGE_DIRS.items():
        declared = set(tomllib.loads((REPO / folder / "pyproject.toml").read_text())["project"].get("dependencies", []))
        used = {t.split(".")[0] for m, ts in graph.items() if m.split(".")[0] == pkg for t in ts if t in graph}
        wrong += [f"{folder}/pyproject.toml does not declare {dist[u]}" for u in used - {pkg} if dist[u] not in declared]
    assert not wrong, "\n".join(wrong)

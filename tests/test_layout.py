"""The output layout and the keywords have one definition each, and the docs follow them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drift_env import _core
from drift_env.baselines import STATE_ERRORS, TARGET
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv
from drift_env.envs.config import DriftConfig
from drift_env.envs.core import INFO_FIELDS, OBS_DIM, OBSERVATION, REWARD_TERMS, make_core
from drift_env.errors import InvalidArgumentError

DOC = DriftCorneringEnv.__doc__ or ""


def test_docstring_tables_follow_the_core_and_the_config():
    for f in OBSERVATION:
        assert f"| {f.index} | {f.name} | {f.meaning} |" in DOC, f.name
    for name, formula in REWARD_TERMS:
        assert f"| {name} | reward_{name} | {formula} |" in DOC, name
    keywords = [f.name for f in dataclasses.fields(DriftConfig)]
    for name in keywords:
        assert f"| {name} |" in DOC, name
    for name, _ in REWARD_TERMS:
        assert f"reward_{name}" in keywords, f"reward term {name} has no weight keyword"


def test_info_and_observation_structure_follow_the_core():
    env = DriftCorneringEnv(scenario="a")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (OBS_DIM,) == env.observation_space.shape
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert list(info) == [key for key, _ in INFO_FIELDS]
    for key, width in INFO_FIELDS:
        assert np.shape(info[key]) == (() if width == 1 else (width,)), key
    assert env.observation_structure == {f.name: f.index for f in OBSERVATION}
    for name in STATE_ERRORS + TARGET:
        assert name in env.observation_structure
    venv = DriftCorneringVectorEnv(num_envs=3, scenario="a")
    venv.reset(seed=0)
    _, _, _, _, vinfo = venv.step(np.zeros((3, 2), dtype=np.float32))
    for key, width in INFO_FIELDS:
        assert vinfo[key].shape == ((3,) if width == 1 else (3, width)), key


def test_the_core_reads_settings_by_name_and_names_what_is_wrong():
    settings = DriftConfig().core_settings()
    _core.BatchEnv(settings, [0])
    with pytest.raises(InvalidArgumentError, match="torque_limt"):
        _core.BatchEnv({**settings, "torque_limt": 1.0}, [0])
    missing = dict(settings)
    del missing["speed_floor"]
    with pytest.raises(InvalidArgumentError, match="speed_floor"):
        _core.BatchEnv(missing, [0])
    with pytest.raises(InvalidArgumentError, match="friction_scale"):
        make_core(DriftConfig(friction_scale=(1.1, 0.9)), [0])


LIBRARY = (
    "configs",
    "console",
    "course_rollout",
    "export",
    "learn",
    "pages",
    "records",
    "rollout",
    "stats",
    "sweep_report",
)
"""training/'s modules that the commands share; they import no command."""


def _training_imports() -> dict[str, set[str]]:
    """Each module of training/ -> the modules of training/ it imports (anywhere in it)."""
    import ast
    from pathlib import Path

    graph = {}
    for path in (Path(__file__).resolve().parents[1] / "training").glob("*.py"):
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("training."):
                deps.add(node.module.split(".")[1])
            elif isinstance(node, ast.ImportFrom) and node.module == "training":
                deps.update(alias.name for alias in node.names)
        graph[path.stem] = deps
    return graph


def test_training_has_no_import_cycle_and_its_library_imports_no_command():
    graph = _training_imports()
    assert set(LIBRARY) <= set(graph)
    for module in LIBRARY:
        assert graph[module] <= set(LIBRARY), f"{module} imports the commands {graph[module] - set(LIBRARY)}"

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(dep == goal or (dep not in seen and reaches(dep, goal, seen | {dep})) for dep in graph[start])

    cyclic = [m for m in graph if reaches(m, m, {m})]
    assert not cyclic, f"import cycles through {cyclic}"
    commands = set(graph) - set(LIBRARY) - {"__init__"}
    for command in commands:
        assert not graph[command] & commands, f"the command {command} imports the commands {graph[command] & commands}"


def test_training_has_one_suite_type_and_one_loop_over_vector_envs():
    """Single drifts and courses are suites of one type, run by one loop (training.rollout's
    ``Rollout``); a second loop would be a second definition of an episode's end."""
    import ast
    from pathlib import Path

    suites, stepping = [], []
    for path in (Path(__file__).resolve().parents[1] / "training").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name == "Suite":
                suites.append(path.stem)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "step":
                receiver = node.func.value
                name = receiver.attr if isinstance(receiver, ast.Attribute) else getattr(receiver, "id", "")
                if name == "venv":
                    stepping.append(path.stem)
    assert suites == ["rollout"]
    assert stepping == ["rollout"]


def test_the_bindings_import_nothing_from_the_package():
    """drift_env hands its exception classes to the bindings (errors.py); VehicleParams unpickles
    through its own class. Every core error still arrives as drift_env's."""
    import pickle
    from pathlib import Path

    import drift_env
    from drift_env.errors import InvalidParameterError, NoSteadyStateError

    sources = (Path(__file__).resolve().parents[1] / "rust" / "drift-py" / "src").glob("*.rs")
    assert not [p.name for p in sources if 'import("drift_env' in p.read_text()]
    params = drift_env.VehicleParams.tenth_scale()
    assert pickle.loads(pickle.dumps(params)) == params
    with pytest.raises(InvalidParameterError):
        drift_env.VehicleParams.paper(mass=-1.0)
    with pytest.raises(NoSteadyStateError):
        drift_env.drifting_equilibrium(5.0, 30.0, -0.9)


def test_records_cross_the_boundary_as_named_frozen_classes():
    """No positional record of five or more fields in the stub (``step_one`` returns the one
    tuple of five: Gymnasium's step, not a record), and the record classes are frozen."""
    import ast
    from pathlib import Path

    stub = ast.parse((Path(_core.__file__).parent / "_core.pyi").read_text())
    exempt = {
        id(n) for f in ast.walk(stub) if isinstance(f, ast.FunctionDef) and f.name == "step_one" for n in ast.walk(f)
    }
    records = [
        ast.unparse(n)
        for n in ast.walk(stub)
        if isinstance(n, ast.Subscript)
        and isinstance(n.value, ast.Name)
        and n.value.id == "tuple"
        and isinstance(n.slice, ast.Tuple)
        and len(n.slice.elts) >= 5
        and id(n) not in exempt
    ]
    assert not records
    venv = DriftCorneringVectorEnv(num_envs=1, course="figure8", action_mode="steering_and_torques")
    venv.reset(seed=0)
    course = venv._core.course(0)
    assert course is not None
    for record in (venv._core.target(0), course, course.arcs[0], course.legs[0], venv._core.snapshot()):
        with pytest.raises(AttributeError):
            record.radius = 1.0  # type: ignore[union-attr,misc]


def test_the_plant_is_chosen_in_one_place():
    """The batch dispatches through ``ModelKind::on_plant`` and the lanes' ``lane_form``: it
    names no model, and sim.rs matches on the model in three places (columns, integrator,
    on_plant)."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "rust" / "drift-core" / "src"
    assert "ModelKind" not in (src / "env" / "batch.rs").read_text()
    sim = (src / "sim.rs").read_text()
    assert sim.count("match self {") + sim.count("match (self,") == 3

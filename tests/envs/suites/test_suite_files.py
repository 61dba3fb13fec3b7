"""Suite files: exact round trip, one-line errors, accepted wherever a suite name is."""

import json

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401  (registers the env)
from pcsg_bench.envs.road.towns import get_town_spec
from pcsg_bench.envs.suites import get_route, get_suite, list_suites
from pcsg_bench.envs.suites.files import load_suite_file, save_suite
from pcsg_bench.envs.suites.generation import generate_suite


@pytest.fixture(scope="module")
def generated():
    return generate_suite(9, 2, (150.0, 300.0), name="test-files")


@pytest.fixture
def suite_file(generated, tmp_path):
    return save_suite(tmp_path / "suite.json", generated)


def test_round_trip_is_exact(generated, suite_file, tmp_path):
    loaded = load_suite_file(suite_file, check_routes=True)
    assert loaded == generated
    assert isinstance(loaded.town.control_weights, tuple)
    assert all(isinstance(r.start, tuple) for r in loaded.suite.routes)
    again = save_suite(tmp_path / "again.json", loaded)
    assert again.read_bytes() == suite_file.read_bytes()
    doc = json.loads(suite_file.read_text())
    assert list(doc) == [
        "format",
        "version",
        "name",
        "description",
        "town",
        "background",
        "routes",
    ]
    assert doc["version"] == 2 and doc["town"]["name"] == "gen-9"
    assert doc["background"] == {"vehicle_density": 6.91, "pedestrian_density": 0.0}


def _broken(suite_file, tmp_path, edit):
    doc = json.loads(suite_file.read_text())
    edit(doc)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (lambda d: d.pop("routes"), "missing key 'routes'"),
        (lambda d: d.update(version=3), "version 3 is newer"),
        (lambda d: d.update(version=1), "version 1 suite files hold benchmark-v2 scenarios"),
        (lambda d: d.pop("background"), "missing key 'background'"),
        (lambda d: d["background"].update(vehicle_density=-1), "bad background: .* >= 0"),
        (lambda d: d.update(version="1"), "'version' must be a positive integer"),
        (lambda d: d.update(format="other"), "not a suite file"),
        (lambda d: d.update(extra=1), r"unknown keys \['extra'\]"),
        (lambda d: d["town"].update(columns=2), "bad town: TownSpec needs columns >= 3"),
        (lambda d: d["town"].update(colums=5), "bad town: unknown town spec keys"),
        (lambda d: d["routes"][1].update(start=[1, 2]), "bad route 1: .*'start' must be"),
        (lambda d: d["routes"][0].update(turns="X"), "bad route 0: .*turns may only contain"),
        (lambda d: d["routes"][0].pop("route_id"), "bad route 0: RouteSpec: 'route_id' must be"),
        (lambda d: d["routes"][0].update(town="town05-like"), "bad route 0: its town"),
        (
            lambda d: d["routes"][0]["scenarios"].append({"name": "S99"}),
            "bad route 0: unknown scenario 'S99'",
        ),
        (
            lambda d: d["routes"][0]["scenarios"].append({"type": "S3", "at": 40.0}),
            "bad route 0: scenario .* is a benchmark-v2 definition",
        ),
        (lambda d: d.update(routes=[]), "'routes' must be a non-empty list"),
        (
            lambda d: d["routes"].append(d["routes"][0]),
            "route suite 'test-files' has duplicate route ids",
        ),
    ],
)
def test_bad_files_give_one_line_errors(suite_file, tmp_path, edit, problem):
    path = _broken(suite_file, tmp_path, edit)
    with pytest.raises(ValueError, match=f"suite file {path}: {problem}") as exc:
        load_suite_file(path)
    assert "\n" not in str(exc.value)


def test_unreadable_files(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match=f"suite file {path}: not valid JSON"):
        load_suite_file(path)
    path.write_text('{"format": NaN}')
    with pytest.raises(ValueError, match="NaN is not a valid number"):
        load_suite_file(path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        get_suite(str(tmp_path / "missing.json"))


def test_geometry_is_checked_on_request(suite_file, tmp_path):
    path = _broken(suite_file, tmp_path, lambda d: d["routes"][0].update(start=[999, 0, 0, 5.0]))
    load_suite_file(path)  # structurally fine
    with pytest.raises(ValueError, match="route 'test-files/00': road 999 does not exist"):
        load_suite_file(path, check_routes=True)


def test_get_suite_loads_a_file_once_and_registers_its_town(generated, suite_file):
    suite = get_suite(str(suite_file))
    assert suite == generated.suite
    assert get_suite(suite_file) is suite  # a PathLike, cached by resolved path
    assert get_town_spec("gen-9") == generated.town
    assert get_suite("test-files") is suite
    assert suite in list_suites()
    route = get_route(str(suite_file), "test-files/01")
    assert route.town == "gen-9"


def test_a_file_cannot_replace_another_suite(suite_file, tmp_path):
    get_suite(str(suite_file))
    path = _broken(suite_file, tmp_path, lambda d: d["routes"].pop())
    with pytest.raises(ValueError, match="different route suite named 'test-files'"):
        get_suite(str(path))
    path = _broken(suite_file, tmp_path, lambda d: d.update(name="smoke"))
    with pytest.raises(ValueError, match="different route suite named 'smoke'"):
        get_suite(str(path))


def test_env_drives_a_suite_file(suite_file):
    env = gym.make("PCSGUrban-v0", suite=str(suite_file))
    obs, _info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.unwrapped.route.town == "gen-9"
    for _ in range(5):
        obs, _reward, terminated, truncated, _info = env.step(np.zeros(3, dtype=np.float32))
        assert env.observation_space.contains(obs) and not (terminated or truncated)
    env.close()

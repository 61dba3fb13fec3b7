"""Every config dataclass documents each of its fields (the CLI derives its help from them) and
is frozen; behaviour thresholds live in these configs."""

import dataclasses
import importlib
import pkgutil

import pytest

from pcsg_bench.cli.config_flags import field_docs

# Fields without a default: what the user must say (the agent to evaluate, where to write).
REQUIRED = {
    "EvalConfig": {"agent", "out"},
    "CollectConfig": {"out"},
    "TrainConfig": {"data", "out"},
    "DaggerConfig": {"data", "init", "out"},
    "RLTrainConfig": {"out"},
    "SensorPreset": {"name"},
}


# Parameter sets that are not called *Config.
ALSO = {"EgoSpec", "TownSpec", "SensorPreset"}


def _modules():
    # The sub-packages are mapped from other folders (package-dir): walk each from its own path.
    for name in ("pcsg_bench", "pcsg_bench.envs", "pcsg_bench.agents", "pcsg_bench.expert"):
        package = importlib.import_module(name)
        for info in pkgutil.walk_packages(package.__path__, f"{name}."):
            if not info.name.endswith("__main__"):  # running it would run the CLI
                yield importlib.import_module(info.name)


def _config_classes() -> list[type]:
    found = {}
    for module in _modules():
        for obj in vars(module).values():
            if (
                isinstance(obj, type)
                and dataclasses.is_dataclass(obj)
                and (obj.__name__.endswith("Config") or obj.__name__ in ALSO)
                and obj.__module__ == module.__name__
            ):
                found[f"{obj.__module__}.{obj.__name__}"] = obj
    return [found[k] for k in sorted(found)]


CONFIGS = _config_classes()


def test_the_scan_finds_the_configs():
    names = {c.__name__ for c in CONFIGS}
    assert {"TrafficConfig", "ExpertConfig", "CriteriaConfig", "TrainConfig", "EvalConfig"} <= names


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_field_is_documented_and_has_a_default(cls):
    params = cls.__dataclass_params__
    assert params.frozen, f"{cls.__name__} is not frozen"
    docs = field_docs(cls)
    for f in dataclasses.fields(cls):
        assert docs.get(f.name), f"{cls.__name__}.{f.name} has no entry under Attributes:"
        has_default = (
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        if f.name not in REQUIRED.get(cls.__name__, set()):
            assert has_default, f"{cls.__name__}.{f.name} has no default"

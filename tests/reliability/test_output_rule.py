"""One output rule for every command that writes (pcsg_bench.cli.paths.check_output).

An existing output of another kind is refused, one of the same kind needs ``--resume`` (or
``--force`` where there is nothing to resume), and a symlinked output may not lead out of its
folder. Each case: exit 2, one line, and the existing output untouched.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pcsg_bench.cli import main
from pcsg_bench.cli.paths import OUTPUT_MARKERS, check_output, output_kind


def _folder_of(kind: str, root: Path) -> Path:
    """A folder that holds an output of ``kind`` (its marker file)."""
    folder = root / kind.replace(" ", "-")
    folder.mkdir()
    (folder / OUTPUT_MARKERS[kind][0]).write_text("{}")
    return folder


def _refused(argv: list[str], capsys: pytest.CaptureFixture, *needles: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


#: Each writing command with a folder output, and its own output kind.
FOLDER_COMMANDS = {
    "evaluate": (["evaluate", "--routes", "smoke", "--agent", "expert"], "evaluation"),
    "collect": (["collect", "--suite", "smoke", "--episodes", "1"], "dataset"),
    "train": (["train", "--data", "DATA"], "training run"),
    "rl train": (["rl", "train", "--sensors", "none"], "RL run"),
    "leaderboard": (["leaderboard", "RESULTS"], "leaderboard report"),
    "reproduce": (["reproduce", "--protocol", "smoke"], "reproduction"),
    "dagger": (["dagger", "--data", "DATA", "--init", "INIT"], "DAgger run"),
}


@pytest.fixture
def inputs(tmp_path: Path) -> dict[str, str]:
    """Paths the commands read (a dataset, results, a checkpoint): only their names matter."""
    from tests.agents.test_training import write_tiny_dataset

    data = write_tiny_dataset(tmp_path / "data", frames=4)
    results = _folder_of("evaluation", tmp_path)
    init = tmp_path / "init"
    init.mkdir()
    (init / "config.json").write_text("{}")
    return {"DATA": str(data), "RESULTS": str(results), "INIT": str(init)}


@pytest.mark.parametrize("command", list(FOLDER_COMMANDS))
def test_an_output_of_another_kind_is_refused(command, inputs, tmp_path, capsys):
    argv, kind = FOLDER_COMMANDS[command]
    argv = [inputs.get(a, a) for a in argv]
    other = "training run" if kind != "training run" else "evaluation"
    target = _folder_of(
        other, tmp_path / "outs" if (tmp_path / "outs").mkdir() is None else tmp_path
    )
    before = sorted(p.name for p in target.iterdir())
    _refused(
        [*argv, "--out", str(target)], capsys, f"holds a{'n' if other[0] == 'e' else ''} {other}"
    )
    assert sorted(p.name for p in target.iterdir()) == before


@pytest.mark.parametrize("command", list(FOLDER_COMMANDS))
def test_an_output_of_the_same_kind_needs_resume_or_force(command, inputs, tmp_path, capsys):
    argv, kind = FOLDER_COMMANDS[command]
    argv = [inputs.get(a, a) for a in argv]
    (tmp_path / "outs").mkdir()
    target = _folder_of(kind, tmp_path / "outs")
    again = "--force" if command == "leaderboard" else "--resume"
    _refused([*argv, "--out", str(target)], capsys, "already holds", again)
    assert output_kind(target) == kind


def test_a_folder_of_other_files_is_refused(tmp_path, capsys):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "notes.txt").write_text("my notes")
    argv = ["evaluate", "--routes", "smoke", "--agent", "expert", "--out", str(target)]
    _refused(argv, capsys, "is not empty and holds no evaluation")
    assert (target / "notes.txt").read_text() == "my notes"


def test_a_symlinked_output_leading_out_of_its_folder_is_refused(inputs, tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("keep")
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "report").symlink_to(elsewhere)
    argv = ["leaderboard", inputs["RESULTS"], "--out", str(runs / "report")]
    _refused(argv, capsys, "is a symlink to", "outside")
    assert sorted(p.name for p in elsewhere.iterdir()) == ["keep.txt"]
    # A symlink that stays inside its own folder is an ordinary output path.
    (runs / "real").mkdir()
    (runs / "alias").symlink_to(runs / "real")
    assert check_output(str(runs / "alias"), folder=True, kind="leaderboard report").is_dir()


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "--route", "smoke/stop-right", "--max-steps", "2"],
        ["routes", "show", "smoke/stop-right"],
        ["suite", "generate", "--town-seed", "3", "--routes", "1", "--length", "100-200"],
        ["drive", "--route", "smoke/stop-right", "--agent", "expert", "--video"],
    ],
    ids=["render", "routes-show", "suite-generate", "drive-video"],
)
def test_an_existing_file_needs_force(argv, tmp_path, capsys):
    suffix = {"render": ".mp4", "routes": ".png", "suite": ".json", "drive": ".mp4"}[argv[0]]
    target = tmp_path / f"existing{suffix}"
    target.write_bytes(b"precious")
    flag = [] if argv[-1] == "--video" else ["--out"]
    _refused([*argv, *flag, str(target)], capsys, "exists: pass --force")
    assert target.read_bytes() == b"precious"


def test_what_a_run_killed_before_its_first_file_leaves_is_no_obstacle(tmp_path):
    # A collection killed between its writer registry and collection.json: hidden entries only.
    out = tmp_path / "data"
    (out / ".writers").mkdir(parents=True)
    (out / ".collection.json.abc123.tmp").write_text("{")
    (out / ".pcsg-bench.lock").write_text("")
    assert check_output(str(out), folder=True, kind="dataset", existing_ok=True) == out
    assert check_output(str(out), folder=True, kind="dataset") == out  # nothing to resume there

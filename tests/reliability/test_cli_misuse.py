"""The CLI misuse table: every bad invocation exits 2 with one line on stderr and leaves nothing.

Each case runs in-process (``pcsg_bench.cli.main``) in a fresh folder holding the fixtures of
:func:`workspace` (a file, folders, corrupt JSON, a fake checkpoint, an earlier output); the
folder's listing must be the same afterwards. Cases fail before any work, so the table runs in
seconds.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import pytest

from pcsg_bench.cli import main
from pcsg_bench.core.locks import LOCK_FILES

#: A name over every common file system's 255-byte limit.
LONG = "n" * 300


class Case(NamedTuple):
    """One bad invocation.

    Attributes:
        id: Test id.
        argv: The command line (run in the workspace folder).
        expect: A text the error line must hold (None: any).
    """

    id: str
    argv: list[str]
    expect: str | None = None


def _cases(command: str, rows: list[tuple[str, list[str], str | None]]) -> list[Case]:
    return [Case(f"{command}:{name}", argv, expect) for name, argv, expect in rows]


EV = ["evaluate", "--routes", "smoke"]


def _ev(agent: str, *flags: str) -> list[str]:
    """``evaluate`` on the smoke suite with ``agent`` and ``flags``, into ``ev``."""
    return [*EV, "--agent", agent, *flags, "--out", "ev"]


EVX = [*EV, "--agent", "expert"]
COL = ["collect", "--suite", "smoke", "--episodes", "1"]
TR = ["train", "--data", "dataset_bad"]
GEN = ["suite", "generate", "--town-seed", "7", "--routes", "2", "--length", "100-300"]
RD = ["render", "--route", "smoke/stop-right"]
SHOW = ["routes", "show", "smoke"]
DG = ["dagger", "--data", "earlier_data", "--init", "ckpt_empty"]
RP = ["reproduce", "--protocol", "smoke"]
RL = ["rl", "train"]
EXP = ["dataset", "export", "--format", "minari"]

CASES = [
    *_cases(
        "parse",
        [
            ("no-command", [], "required"),
            ("unknown-command", ["nope"], "invalid choice"),
            ("unknown-flag", ["--bogus"], None),
            ("group-without-action", ["routes"], "required"),
            ("unknown-action", ["routes", "nope"], "invalid choice"),
            ("suite-without-action", ["suite"], "required"),
            ("dataset-without-action", ["dataset"], "required"),
        ],
    ),
    *_cases(
        "routes list",
        [
            ("unknown-suite", ["routes", "list", "--suite", "nope"], "nope"),
            ("limit-0", ["routes", "list", "--limit", "0"], "positive"),
            ("limit-negative", ["routes", "list", "--limit", "-3"], None),
            ("limit-text", ["routes", "list", "--limit", "x"], "positive"),
            ("garbage-suite-file", ["routes", "list", "--suite", "garbage.json"], None),
            ("binary-suite-file", ["routes", "list", "--suite", "binary.json"], None),
            ("missing-suite-file", ["routes", "list", "--suite", "missing.json"], None),
            ("folder-as-suite", ["routes", "list", "--suite", "adir"], None),
            ("extra-argument", ["routes", "list", "extra"], "unrecognized"),
        ],
    ),
    *_cases(
        "routes show",
        [
            ("no-out", SHOW, "--out"),
            ("unknown-route", ["routes", "show", "nope", "--out", "x.png"], "nope"),
            ("empty-out", [*SHOW, "--out", ""], "empty"),
            ("not-png", [*SHOW, "--out", "x.jpg"], ".png"),
            ("out-is-folder", [*SHOW, "--out", "dir.png"], "folder"),
            ("out-through-file", [*SHOW, "--out", "afile.txt/x.png"], "file"),
            ("long-name", [*SHOW, "--out", f"{LONG}.png"], "shorter"),
            (
                "route-not-in-suite",
                ["routes", "show", "--suite", "smoke", "nope", "--out", "x.png"],
                None,
            ),
            ("unknown-suite", ["routes", "show", "--suite", "nope", "x", "--out", "x.png"], None),
            (
                "missing-route-index",
                ["routes", "show", "town05-long-like/99", "--out", "x.png"],
                None,
            ),
            ("no-name", ["routes", "show", "--out", "x.png"], "route"),
            ("unwritable-folder", [*SHOW, "--out", "readonly/x.png"], "write"),
        ],
    ),
    *_cases(
        "drive",
        [
            ("negative-seed", ["drive", "--seed", "-5"], "seed"),
            ("seed-minus-one", ["drive", "--seed", "-1"], "seed"),
            ("seed-text", ["drive", "--seed", "abc"], "seed"),
            ("seed-float", ["drive", "--seed", "1e3"], "seed"),
            ("seed-huge", ["drive", "--seed", "99999999999999999999"], "seed"),
            ("episodes-0", ["drive", "--episodes", "0"], "positive"),
            ("episodes-negative", ["drive", "--episodes", "-2"], None),
            ("unknown-agent", ["drive", "--agent", "nope"], "nope"),
            ("late-fusion-needs-checkpoint", ["drive", "--agent", "late_fusion"], "checkpoint"),
            ("missing-module", ["drive", "--agent", "no_such_module:Agent"], "no_such_module"),
            ("missing-class", ["drive", "--agent", "os:NoSuchAgent"], "NoSuchAgent"),
            ("empty-module", ["drive", "--agent", ":Agent"], None),
            ("not-an-agent", ["drive", "--agent", "pcsg_bench.agents.registry:agent_names"], None),
            ("unknown-suite", ["drive", "--suite", "nope"], "nope"),
            ("unknown-route", ["drive", "--route", "nope"], "nope"),
            ("route-of-other-suite", ["drive", "--route", "town05-long-like/00"], None),
            ("video-not-mp4", ["drive", "--video", "x.avi"], ".mp4"),
            ("video-empty", ["drive", "--video", ""], "empty"),
            ("video-is-folder", ["drive", "--video", "dir.mp4"], "folder"),
            ("video-through-file", ["drive", "--video", "afile.txt/x.mp4"], None),
            ("video-long-name", ["drive", "--video", f"{LONG}.mp4"], "shorter"),
            ("garbage-suite-file", ["drive", "--suite", "garbage.json"], None),
            ("unknown-flag", ["drive", "--bogus"], "unrecognized"),
        ],
    ),
    *_cases(
        "suite generate",
        [
            ("no-args", ["suite", "generate"], "required"),
            (
                "negative-town-seed",
                [*GEN[:2], "--town-seed", "-1", *GEN[4:], "--out", "s.json"],
                "seed",
            ),
            ("town-seed-text", [*GEN[:2], "--town-seed", "x", *GEN[4:], "--out", "s.json"], None),
            ("routes-0", [*GEN[:4], "--routes", "0", *GEN[6:], "--out", "s.json"], "positive"),
            ("length-reversed", [*GEN[:6], "--length", "900-100", "--out", "s.json"], None),
            ("length-text", [*GEN[:6], "--length", "abc", "--out", "s.json"], "length"),
            ("length-three-parts", [*GEN[:6], "--length", "1-2-3", "--out", "s.json"], "length"),
            ("out-not-json", [*GEN, "--out", "s.txt"], ".json"),
            ("out-empty", [*GEN, "--out", ""], "empty"),
            ("out-folder-missing", [*GEN, "--out", "no/s.json"], "does not exist"),
            ("out-is-folder", [*GEN, "--out", "dir.json"], "folder"),
            ("out-exists", [*GEN, "--out", "existing.json"], "--force"),
            ("negative-seed", [*GEN, "--seed", "-3", "--out", "s.json"], "seed"),
            ("long-name", [*GEN, "--out", f"{LONG}.json"], "shorter"),
            ("out-through-file", [*GEN, "--out", "afile.txt/s.json"], None),
        ],
    ),
    *_cases(
        "evaluate",
        [
            ("no-args", ["evaluate"], "required"),
            ("no-out", [*EVX], "--out"),
            ("late-fusion-without-checkpoint", _ev("late_fusion"), "--checkpoint"),
            *(
                (
                    f"{agent}-with-checkpoint",
                    _ev(agent, "--checkpoint", "ckpt_empty"),
                    "no checkpoint",
                )
                for agent in ("expert", "random", "no-rules", "route_follower")
            ),
            ("missing-checkpoint", _ev("pcsg", "--checkpoint", "missing"), "missing"),
            ("empty-checkpoint", _ev("pcsg", "--checkpoint", "ckpt_empty"), None),
            ("corrupt-checkpoint", _ev("pcsg", "--checkpoint", "ckpt_garbage"), "corrupt"),
            ("file-as-checkpoint", _ev("pcsg", "--checkpoint", "afile.txt"), None),
            ("unknown-agent", [*EV, "--agent", "nope", "--out", "ev"], "nope"),
            ("missing-agent-module", [*EV, "--agent", "no_such_module:Agent", "--out", "ev"], None),
            (
                "unknown-suite",
                ["evaluate", "--routes", "nope", "--agent", "expert", "--out", "ev"],
                "nope",
            ),
            (
                "garbage-suite-file",
                ["evaluate", "--routes", "garbage.json", "--agent", "expert", "--out", "ev"],
                None,
            ),
            (
                "binary-suite-file",
                ["evaluate", "--routes", "binary.json", "--agent", "expert", "--out", "ev"],
                None,
            ),
            ("unknown-route", [*EVX, "--route", "nope", "--out", "ev"], "nope"),
            ("seeds-0", [*EVX, "--seeds", "0", "--out", "ev"], "positive"),
            ("seeds-negative", [*EVX, "--seeds", "-1", "--out", "ev"], None),
            ("seeds-text", [*EVX, "--seeds", "x", "--out", "ev"], None),
            ("workers-0", [*EVX, "--workers", "0", "--out", "ev"], "positive"),
            ("out-empty", [*EVX, "--out", ""], "empty"),
            ("out-blank", [*EVX, "--out", "   "], "empty"),
            ("out-is-file", [*EVX, "--out", "afile.txt"], "file"),
            ("out-through-file", [*EVX, "--out", "afile.txt/sub"], "file"),
            ("out-long-name", [*EVX, "--out", LONG], "shorter"),
            ("out-long-nested-name", [*EVX, "--out", f"runs/{LONG}/x"], "shorter"),
            ("out-nul", [*EVX, "--out", "a\0b"], "NUL"),
            ("out-unwritable", [*EVX, "--out", "readonly/ev"], "write"),
            ("run-twice-without-resume", [*EVX, "--out", "earlier_eval"], "--resume"),
            ("unknown-flag", [*EVX, "--out", "ev", "--bogus"], "unrecognized"),
        ],
    ),
    *_cases(
        "leaderboard",
        [
            ("no-args", ["leaderboard"], "required"),
            ("no-out", ["leaderboard", "adir"], "--out"),
            ("missing-dir", ["leaderboard", "missing", "--out", "rep"], None),
            ("dir-without-results", ["leaderboard", "adir", "--out", "rep"], None),
            ("file-as-dir", ["leaderboard", "afile.txt", "--out", "rep"], None),
            ("garbage-results", ["leaderboard", "results_garbage", "--out", "rep"], None),
            ("binary-results", ["leaderboard", "results_binary", "--out", "rep"], None),
            ("out-empty", ["leaderboard", "adir", "--out", ""], "empty"),
            ("out-is-file", ["leaderboard", "adir", "--out", "afile.txt"], "file"),
            ("out-long-name", ["leaderboard", "adir", "--out", LONG], "shorter"),
        ],
    ),
    *_cases(
        "collect",
        [
            ("no-args", ["collect"], "required"),
            ("no-size", ["collect", "--out", "d1"], "required"),
            ("episodes-and-frames", [*COL, "--frames", "10", "--out", "d1"], "not allowed"),
            ("negative-seed", [*COL, "--seed", "-1", "--out", "d1"], "seed"),
            ("seed-text", [*COL, "--seed", "x", "--out", "d1"], "seed"),
            ("episodes-0", ["collect", "--episodes", "0", "--out", "d1"], "positive"),
            ("frames-negative", ["collect", "--frames", "-5", "--out", "d1"], None),
            ("workers-0", [*COL, "--workers", "0", "--out", "d1"], "positive"),
            ("unknown-sensors", [*COL, "--sensors", "nope", "--out", "d1"], "invalid choice"),
            (
                "unknown-suite",
                ["collect", "--suite", "nope", "--episodes", "1", "--out", "d1"],
                "nope",
            ),
            ("unknown-town", [*COL, "--towns", "nowhere", "--out", "d1"], "nowhere"),
            ("noise-too-big", [*COL, "--noise", "2", "--out", "d1"], "noise"),
            ("noise-negative", [*COL, "--noise", "-0.1", "--out", "d1"], "noise"),
            ("noise-nan", [*COL, "--noise", "nan", "--out", "d1"], "noise"),
            ("violation-rate", [*COL, "--rule-violation-rate", "1.5", "--out", "d1"], None),
            ("out-empty", [*COL, "--out", ""], "empty"),
            ("out-is-file", [*COL, "--out", "afile.txt"], "file"),
            ("out-long-name", [*COL, "--out", LONG], "shorter"),
            ("out-unwritable", [*COL, "--out", "readonly/d1"], "write"),
            ("run-twice-without-resume", [*COL, "--out", "earlier_data"], "--resume"),
            (
                "garbage-suite-file",
                ["collect", "--suite", "garbage.json", "--episodes", "1", "--out", "d1"],
                None,
            ),
        ],
    ),
    *_cases(
        "dataset info",
        [
            ("no-dir", ["dataset", "info"], "required"),
            ("missing", ["dataset", "info", "missing"], None),
            ("file", ["dataset", "info", "afile.txt"], None),
            ("no-info-json", ["dataset", "info", "adir"], None),
            ("garbage-info-json", ["dataset", "info", "dataset_bad"], None),
            ("binary-info-json", ["dataset", "info", "dataset_binary"], None),
        ],
    ),
    *_cases(
        "train",
        [
            ("no-args", ["train"], "required"),
            ("no-out", TR, "--out"),
            ("missing-data", ["train", "--data", "missing", "--out", "run"], "missing"),
            ("file-as-data", ["train", "--data", "afile.txt", "--out", "run"], None),
            ("folder-without-dataset", ["train", "--data", "adir", "--out", "run"], None),
            ("garbage-dataset", [*TR, "--out", "run"], None),
            ("unknown-agent", [*TR, "--agent", "nope", "--out", "run"], "invalid choice"),
            ("unknown-preset", [*TR, "--preset", "nope", "--out", "run"], "invalid choice"),
            ("epochs-0", [*TR, "--epochs", "0", "--out", "run"], "epochs"),
            ("batch-size-0", [*TR, "--batch-size", "0", "--out", "run"], "batch_size"),
            ("lr-negative", [*TR, "--lr", "-1", "--out", "run"], "lr"),
            ("lr-nan", [*TR, "--lr", "nan", "--out", "run"], "lr"),
            ("lambda-negative", [*TR, "--lambda-red", "-1", "--out", "run"], "lambda_red"),
            ("negative-seed", [*TR, "--seed", "-1", "--out", "run"], "seed"),
            ("num-workers-negative", [*TR, "--num-workers", "-1", "--out", "run"], "num_workers"),
            ("threads-0", [*TR, "--threads", "0", "--out", "run"], "threads"),
            (
                "measurements-unknown",
                [*TR, "--measurements", "controls", "--out", "run"],
                "invalid choice",
            ),
            (
                "measurements-late-fusion",
                [*TR, "--agent", "late_fusion", "--measurements", "none", "--out", "run"],
                "has no measurements",
            ),
            (
                "brake-head-late-fusion",
                [*TR, "--agent", "late_fusion", "--brake-head", "--out", "run"],
                "has no brake head",
            ),
            (
                "unknown-best-metric",
                [*TR, "--best-metric", "nope", "--out", "run"],
                "invalid choice",
            ),
            ("out-empty", [*TR, "--out", ""], None),
            ("out-is-file", [*TR, "--out", "afile.txt"], "file"),
            ("out-long-name", [*TR, "--out", LONG], "shorter"),
        ],
    ),
    *_cases(
        "render",
        [
            ("no-out", RD, "--out"),
            ("not-mp4", [*RD, "--out", "x.avi"], ".mp4"),
            ("out-empty", [*RD, "--out", ""], None),
            ("unknown-route", ["render", "--route", "nope", "--out", "x.mp4"], "nope"),
            ("no-route", ["render", "--out", "x.mp4"], "route"),
            (
                "unknown-suite",
                ["render", "--suite", "nope", "--route", "x", "--out", "x.mp4"],
                None,
            ),
            ("negative-seed", [*RD, "--seed", "-5", "--out", "x.mp4"], "seed"),
            ("negative-frame", [*RD, "--frame", "-1", "--out", "frames"], "integer >= 0"),
            ("frame-text", [*RD, "--frame", "x", "--out", "frames"], None),
            ("max-steps-0", [*RD, "--max-steps", "0", "--out", "x.mp4"], "positive"),
            ("unknown-sensors", [*RD, "--sensors", "nope", "--out", "x.mp4"], "invalid choice"),
            ("unknown-agent", [*RD, "--agent", "nope", "--out", "x.mp4"], "nope"),
            (
                "lf-needs-checkpoint",
                [*RD, "--agent", "late_fusion", "--out", "x.mp4"],
                "checkpoint",
            ),
            ("frames-out-is-file", [*RD, "--frame", "3", "--out", "afile.txt"], "file"),
            ("out-is-folder", [*RD, "--out", "dir.mp4"], "folder"),
            ("out-long-name", [*RD, "--out", f"{LONG}.mp4"], "shorter"),
            ("out-through-file", [*RD, "--out", "afile.txt/x.mp4"], None),
        ],
    ),
    *_cases(
        "dagger",
        [
            ("no-data", ["dagger", "--init", "adir", "--out", "dg"], "--data"),
            ("no-init", [*DG[:3], "--out", "dg"], "--init"),
            (
                "missing-data",
                ["dagger", "--data", "missing", "--init", "adir", "--out", "dg"],
                None,
            ),
            (
                "data-not-a-dataset",
                ["dagger", "--data", "adir", "--init", "adir", "--out", "dg"],
                None,
            ),
            ("missing-init", [*DG[:3], "--init", "missing", "--out", "dg"], None),
            ("iterations-0", [*DG, "--iterations", "0", "--out", "dg"], None),
            ("iterations-huge", [*DG, "--iterations", "100000000", "--out", "dg"], None),
            (
                "frames-and-episodes",
                [*DG, "--frames", "10", "--episodes", "2", "--out", "dg"],
                None,
            ),
            ("frames-0", [*DG, "--frames", "0", "--out", "dg"], None),
            ("beta-over-1", [*DG, "--beta", "1.5", "--out", "dg"], "beta"),
            ("beta-negative", [*DG, "--beta", "-0.1", "--out", "dg"], "beta"),
            ("beta-decay-over-1", [*DG, "--beta-decay", "2", "--out", "dg"], "beta"),
            ("epochs-0", [*DG, "--epochs", "0", "--out", "dg"], None),
            ("unknown-suite", [*DG, "--suite", "nope", "--out", "dg"], "nope"),
            ("unknown-precision", [*DG, "--precision", "fp8", "--out", "dg"], "invalid choice"),
            ("out-is-file", [*DG, "--out", "afile.txt"], None),
            ("out-is-evaluation", [*DG, "--out", "earlier_eval"], None),
            ("resume-empty-folder-is-not-a-run", [*DG, "--out", "earlier_data", "--resume"], None),
        ],
    ),
    *_cases(
        "reproduce",
        [
            ("only-without-models", [*RP, "--only", "--out", "rp"], "--only"),
            (
                "unknown-protocol",
                ["reproduce", "--protocol", "nope", "--out", "rp"],
                "invalid choice",
            ),
            ("no-out", ["reproduce", "--protocol", "smoke"], "--out"),
            ("unknown-model", [*RP, "--only", "nope", "--out", "rp"], "nope"),
            ("out-is-file", [*RP, "--out", "afile.txt"], None),
            ("out-is-evaluation", [*RP, "--out", "earlier_eval"], None),
            ("out-is-dataset", [*RP, "--out", "earlier_data"], None),
            ("export-is-file", [*RP, "--out", "rp", "--export", "afile.txt"], None),
        ],
    ),
    *_cases(
        "rl train",
        [
            ("no-out", ["rl", "train"], "--out"),
            ("unknown-algo", ["rl", "train", "--algo", "dqn", "--out", "rl"], "invalid choice"),
            ("steps-0", [*RL, "--steps", "0", "--out", "rl"], None),
            ("steps-huge", [*RL, "--steps", "100000000000000", "--out", "rl"], None),
            ("envs-0", [*RL, "--envs", "0", "--out", "rl"], None),
            ("unknown-suite", [*RL, "--suite", "nope", "--out", "rl"], "nope"),
            ("unknown-eval-suite", [*RL, "--eval-suite", "nope", "--out", "rl"], "nope"),
            ("gamma-over-1", [*RL, "--gamma", "1.5", "--out", "rl"], None),
            ("lr-negative", [*RL, "--learning-rate", "-1", "--out", "rl"], None),
            ("batch-0", [*RL, "--batch-size", "0", "--out", "rl"], None),
            (
                "sac-huge-buffer",
                ["rl", "train", "--algo", "sac", "--buffer-size", "1000000000000", "--out", "rl"],
                None,
            ),
            ("frame-stack-0", [*RL, "--frame-stack", "0", "--out", "rl"], None),
            ("out-is-file", [*RL, "--out", "afile.txt"], None),
            ("out-is-evaluation", [*RL, "--out", "earlier_eval"], None),
            ("unknown-device", [*RL, "--device", "tpu", "--out", "rl"], None),
        ],
    ),
    *_cases(
        "dataset export",
        [
            ("no-format", ["dataset", "export", "adir", "--out", "pcsg/x-v0"], "--format"),
            (
                "unknown-format",
                ["dataset", "export", "adir", "--format", "hdf5", "--out", "pcsg/x-v0"],
                None,
            ),
            ("missing-dataset", [*EXP, "missing", "--out", "pcsg/x-v0"], None),
            ("not-a-dataset", [*EXP, "adir", "--out", "pcsg/x-v0"], None),
            ("garbage-info", [*EXP, "dataset_bad", "--out", "pcsg/x-v0"], None),
            ("bad-id", [*EXP, "dataset_bad", "--out", "no version"], None),
        ],
    ),
    # Bounded planning, dataset verification and corrupt resumes (the other reliability parts).
    *_cases(
        "plans and files",
        [
            ("evaluate-huge-seeds", [*EVX, "--seeds", "100000000", "--out", "ev"], "seeds"),
            ("verify-not-a-dataset", ["dataset", "verify", "adir"], None),
            ("verify-missing", ["dataset", "verify", "missing"], None),
            ("info-verify-not-a-dataset", ["dataset", "info", "adir", "--verify"], None),
            ("verify-garbage-info", ["dataset", "verify", "dataset_bad"], None),
            ("resume-garbage-results", [*EVX, "--out", "results_garbage", "--resume"], None),
            ("resume-binary-results", [*EVX, "--out", "results_binary", "--resume"], "results"),
        ],
    ),
]


@pytest.fixture
def workspace(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder of misuse fixtures, made the current folder."""
    (tmp_path / "afile.txt").write_text("not a folder\n")
    for folder in ("adir", "dir.png", "dir.mp4", "dir.json", "ckpt_empty", "readonly"):
        (tmp_path / folder).mkdir()
    (tmp_path / "readonly").chmod(0o500)
    (tmp_path / "garbage.json").write_text("{not json")
    (tmp_path / "binary.json").write_bytes(bytes(range(256)))
    (tmp_path / "existing.json").write_text("{}")
    for name, content in {
        "ckpt_garbage/config.json": b"{truncated",
        "results_garbage/results.json": b"[1, 2",
        "results_binary/results.json": b"\x89PNG\r\n\x1a\n\x00\xff",
        "dataset_bad/info.json": b'{"episodes": ',
        "dataset_binary/info.json": b"\x00\xff\xfe" * 10,
        "earlier_eval/results.json": b"{}",
        "earlier_data/info.json": b"{}",
    }.items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(content)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _listing(root: Path) -> set[str]:
    # An output folder's lock file stays by design (removing it on release would let two
    # writers hold the lock at once); it is not output.
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.name not in LOCK_FILES}


def _writable(folder: Path) -> bool:
    """Whether files can be made in ``folder`` (root ignores the mode bits)."""
    try:
        (folder / ".probe").touch()
    except OSError:
        return False
    (folder / ".probe").unlink()
    return True


def test_the_table_is_large_and_its_ids_unique():
    assert len(CASES) >= 120
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_misuse_is_one_line_exit_2_and_leaves_nothing(
    case: Case, workspace: Path, capsys, monkeypatch
):
    if "readonly" in " ".join(case.argv) and _writable(workspace / "readonly"):
        pytest.skip("running as root: a read-only folder is still writable")
    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    before = _listing(workspace)
    try:
        status = main(case.argv)
    except SystemExit as exc:
        status = exc.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 2, err
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith("pcsg-bench"), err
    assert ": error: " in lines[0], err
    if case.expect is not None:
        assert case.expect in lines[0], err
    assert _listing(workspace) == before


def _failing_handler(exc: BaseException):
    def handler(_args) -> None:
        raise exc

    return handler


@pytest.mark.parametrize(
    "exc",
    [
        FileExistsError("ev/results.json exists: pass --resume"),
        PermissionError(13, "Permission denied", "/x"),
        OSError(36, "File name too long", "n" * 300),
        TypeError("__init__() got an unexpected keyword argument 'checkpoint'"),
        ValueError("a message\nover two lines"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_the_boundary_prints_expected_errors_on_one_line(exc, capsys, monkeypatch):
    import pcsg_bench.cli.routes as routes

    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    monkeypatch.setattr(routes, "_cmd_routes_list", _failing_handler(exc))
    assert main(["routes", "list"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("pcsg-bench routes list: error: ")


def test_gymnasium_and_archive_errors_are_expected(capsys, monkeypatch):
    import zipfile

    import gymnasium.error

    import pcsg_bench.cli.routes as routes

    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    for exc in (gymnasium.error.Error("bad seed"), zipfile.BadZipFile("File is not a zip file")):
        monkeypatch.setattr(routes, "_cmd_routes_list", _failing_handler(exc))
        assert main(["routes", "list"]) == 2
        assert len(capsys.readouterr().err.splitlines()) == 1


@pytest.mark.parametrize(
    ("argv", "env"),
    [
        (["--debug", "routes", "list"], None),
        (["routes", "list", "--debug"], None),
        (["routes", "list"], "1"),
    ],
    ids=["global-flag", "command-flag", "env"],
)
def test_debug_shows_the_traceback(argv, env, monkeypatch):
    import pcsg_bench.cli.routes as routes

    monkeypatch.setattr(routes, "_cmd_routes_list", _failing_handler(ValueError("boom")))
    if env is None:
        monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    else:
        monkeypatch.setenv("PCSG_BENCH_DEBUG", env)
    with pytest.raises(ValueError, match="boom"):
        main(argv)


def test_a_bug_shows_its_traceback_and_how_to_report_it(capsys, monkeypatch):
    import pcsg_bench.cli.routes as routes

    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    monkeypatch.setattr(routes, "_cmd_routes_list", _failing_handler(ZeroDivisionError("bug")))
    assert main(["routes", "list"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError" in err
    assert err.splitlines()[-1].startswith("pcsg-bench routes list: internal error (a bug):")
    assert "report" in err.splitlines()[-1]


def test_an_early_failure_removes_the_folders_it_made(tmp_path, capsys, monkeypatch):
    import pcsg_bench.cli.evaluate as evaluate

    def make_then_fail(args) -> None:
        Path(args.out, "videos").mkdir(parents=True)
        raise FileExistsError("late failure")

    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    monkeypatch.setattr(evaluate, "_cmd_evaluate", make_then_fail)
    out = tmp_path / "new" / "ev"
    assert main(["evaluate", "--agent", "expert", "--out", str(out)]) == 2
    assert list(tmp_path.iterdir()) == []
    capsys.readouterr()


def test_a_failure_keeps_folders_with_content(tmp_path, capsys, monkeypatch):
    import pcsg_bench.cli.evaluate as evaluate

    def write_then_fail(args) -> None:
        Path(args.out).mkdir()
        Path(args.out, "results.json").write_text("{}")
        raise ValueError("late failure")

    monkeypatch.delenv("PCSG_BENCH_DEBUG", raising=False)
    monkeypatch.setattr(evaluate, "_cmd_evaluate", write_then_fail)
    assert main(["evaluate", "--agent", "expert", "--out", str(tmp_path / "ev")]) == 2
    assert (tmp_path / "ev" / "results.json").is_file()
    capsys.readouterr()


def test_a_permission_error_names_the_folder(tmp_path, capsys, monkeypatch):
    import tempfile

    def refuse(*_args, **_kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    assert main(["evaluate", "--agent", "expert", "--out", str(tmp_path / "ev")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "cannot write in" in err and str(tmp_path) in err
    assert list(tmp_path.iterdir()) == []


def test_a_second_writer_on_a_locked_folder_is_one_line_within_a_second(workspace, capsys):
    import time

    from pcsg_bench.core.locks import output_lock

    with output_lock(workspace / "busy", "evaluation"):
        t0 = time.perf_counter()
        try:
            status = main([*EVX, "--out", "busy"])
        except SystemExit as exc:
            status = exc.code
        elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert "busy" in lines[0] and elapsed < 1.0, (elapsed, err)

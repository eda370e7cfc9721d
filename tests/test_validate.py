"""`mcret validate` on a corpus of broken scenarios: each gives its message with line:column, exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mcret.app.cli import main

HERE = Path(__file__).parent
BROKEN = sorted((HERE / "data" / "broken").glob("*.yaml"))
SCENARIOS = sorted((HERE.parent / "scenarios").glob("*.yaml"))


def expectation(path: Path) -> tuple[str, str]:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), path
    position, message = first[len("# expect: "):].split(" ", 1)
    return position, message


def test_corpus_is_large_enough() -> None:
    assert len(BROKEN) >= 15


@pytest.mark.parametrize("path", BROKEN, ids=[p.stem for p in BROKEN])
def test_broken_scenario_gives_its_message(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    position, message = expectation(path)
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{path}:{position}:" in err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_validate(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(path)]) == 0
    assert "ok" in capsys.readouterr().out


def test_console_script_exit_code_and_no_traceback() -> None:
    """A real process: the installed entry point, a broken file, exit 2, one clean message."""
    path = BROKEN[0]
    proc = subprocess.run([sys.executable, "-m", "mcret.app.cli", "validate", str(path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and str(path) in proc.stderr


def test_missing_file_and_bad_arguments(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["run"]) == 2  # argparse usage error


def test_schema_and_graph(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert {"motion", "links", "events", "environment"} <= set(schema["properties"])
    assert schema["additionalProperties"] is False
    assert main(["graph", str(SCENARIOS[0])]) == 0
    out = capsys.readouterr().out
    assert out.startswith("stateDiagram-v2") and "Stabilize --> Track: positioned" in out


def test_generated_docs_are_up_to_date() -> None:
    """docs/scenario-reference.md and docs/scenario.schema.json are what the schema generates now."""
    import json

    from mcret.app.reference import markdown
    from mcret.scenario.schema import Scenario

    docs = HERE.parent / "docs"
    assert (docs / "scenario-reference.md").read_text() == markdown() + "\n"
    assert json.loads((docs / "scenario.schema.json").read_text()) == Scenario.model_json_schema()

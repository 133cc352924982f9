"""same_report.py: equal apart from the run's own fields, and every other difference
found with its path."""

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from same_report import differences  # noqa: E402

DATA = {
    "command": "gpdmp report --threads 1",
    "elapsed_s": 61.2,
    "seed": 11,
    "calibration": [{"u": 0.05, "error": 0.01}, {"u": 0.07, "error": 0.02}],
    "assembly": {"runs": [{"requests": 5}], "u_trig": 0.09},
}


def changed(**edits):
    data = json.loads(json.dumps(DATA))
    for path, value in edits.items():
        *parents, last = path.split("__")
        node = data
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return data


def test_timing_and_command_are_ignored():
    assert differences(DATA, changed(elapsed_s=99.0, command="gpdmp report --threads 2")) == []


def test_a_changed_float_deep_inside_is_found():
    b = changed(calibration__1__error=0.0200000001)
    assert differences(DATA, b) == ["$.calibration[1].error: 0.02 against 0.0200000001"]


def test_missing_keys_list_lengths_and_types_are_found():
    b = changed()
    del b["assembly"]["u_trig"]
    b["calibration"].append({"u": 0.1, "error": 0.0})
    b["seed"] = 11.0
    assert differences(DATA, b) == [
        "$.assembly.u_trig: only in a",
        "$.calibration: 2 items against 3",
        "$.seed: 11 against 11.0",
    ]


def test_elapsed_is_compared_below_the_top_level():
    a = {"parts": {"elapsed_s": 1.0}}
    assert differences(a, {"parts": {"elapsed_s": 2.0}}) == ["$.parts.elapsed_s: 1.0 against 2.0"]


def test_the_command_line_exits_with_the_verdict(tmp_path):
    for name, data in [("a", DATA), ("same", changed(elapsed_s=1.0)), ("other", changed(seed=12))]:
        (tmp_path / name).mkdir()
        (tmp_path / name / "data.json").write_text(json.dumps(data))
    run = lambda b: subprocess.run(  # noqa: E731
        [sys.executable, str(HERE / "same_report.py"), str(tmp_path / "a"), str(tmp_path / b)],
        capture_output=True,
        text=True,
    )
    assert run("same").returncode == 0
    other = run("other")
    assert other.returncode == 1
    assert "$.seed: 11 against 12" in other.stdout

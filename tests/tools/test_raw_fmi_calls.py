"""The raw-call recorder on both packaged FMUs: 3 000 seeded calls (good and bad values,
wrong order, FMU state, reset) never get fmi2Fatal (a caught panic), and a second run
of the same seed answers every call identically (no state leaks between instances)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
FMUS = HERE.parents[1] / "target" / "fmu"


@pytest.mark.parametrize("fmu", ["GpDmp.fmu", "MujocoArm.fmu"])
def test_seeded_raw_calls_are_answered_without_panics_and_reproducibly(fmu, tmp_path):
    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}.jsonl"
        subprocess.run(
            [sys.executable, str(HERE / "raw_fmi_calls.py"), str(FMUS / fmu), "--calls", "3000", "--seed", "7", "--out", str(out)],
            check=True,
        )
        runs.append(out.read_text())
    records = [json.loads(line) for line in runs[0].splitlines()]
    assert len(records) >= 3000
    assert not [r for r in records if r["status"] == 4], "fmi2Fatal: a call panicked"
    steps = [r for r in records if r["call"] == "fmi2DoStep"]
    assert sum(r["status"] == 0 for r in steps) > 200, "the sequence reaches stepping"
    assert runs[0] == runs[1]

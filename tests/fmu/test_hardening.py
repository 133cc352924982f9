"""Hostile and careless use of GpDmp.fmu through fmpy: special and redirected files,
shared and read-only libraries, a full disk, crafted states and inputs that would make
the outputs non-finite. Every case ends with a clear error or event, never a hang, a
crash or a lost demonstration."""

import json
import math
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from gpdmp_fmu import LIBRARY_SAVE_FAILED, Q_HOME, Q_REACH, settle, teach

HERE = Path(__file__).parent
ERROR = 3
INVALID_GOAL_ORIENTATION = 2


def run_isolated(body, timeout=60):
    """Runs `body` (Python using the fixtures' names) in a fresh interpreter with a
    2 GiB address-space limit, so a hang, a crash or a runaway allocation fails the
    test instead of taking pytest down. Returns its stdout."""
    script = textwrap.dedent(
        f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        sys.path.insert(0, {str(HERE)!r})
        from fmpy import extract, read_model_description
        from gpdmp_fmu import FMU, Slave
        md = read_model_description(str(FMU))
        unzipped = extract(str(FMU))
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        """
    ) + textwrap.dedent(body)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done.stdout


REFUSED_AT_INITIALIZATION = """
slave = Slave(md, unzipped, vr).instantiate()
try:
    slave.initialize(**{start!r})
except Exception:
    print("REFUSED")
print("\\n".join(m for m in slave.errors()))
"""


@pytest.mark.parametrize("parameter", ["library_path", "robot_description"])
def test_a_fifo_or_device_is_refused_without_blocking(parameter, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for path, kind in [(fifo, "a FIFO"), ("/dev/zero", "a character device")]:
        out = run_isolated(REFUSED_AT_INITIALIZATION.format(start={parameter: str(path)}), timeout=30)
        assert out.startswith("REFUSED"), out
        assert kind in out and "not a regular file" in out, out


def test_a_deeply_nested_urdf_is_an_error_not_a_stack_overflow(tmp_path):
    depth = 15_000
    urdf = tmp_path / "nested.urdf"
    urdf.write_text('<robot name="r">' + "<link name='x'>" * depth + "</link>" * depth + "</robot>")
    out = run_isolated(REFUSED_AT_INITIALIZATION.format(start={"robot_description": str(urdf)}))
    assert out.startswith("REFUSED"), out
    assert "deeper than 64" in out, out


def teach_one(slave, to=Q_REACH, scale=1.0):
    teach(slave, Q_HOME, Q_HOME + (to - Q_HOME) * scale, duration=0.5)


def demos_in(path):
    return len(json.loads(Path(path).read_text())["demonstrations"])


def test_a_symlinked_library_is_written_through_the_link(make_slave, tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "skills.json"
    link = tmp_path / "link.json"
    link.symlink_to("real/skills.json")
    slave = make_slave().instantiate().initialize(library_path=str(link))
    slave.set_q(Q_HOME)
    teach_one(slave)
    assert settle(slave)
    assert link.is_symlink()
    assert demos_in(target) == 1


def test_a_read_only_library_is_kept_and_the_failure_is_visible(make_slave, tmp_path):
    path = tmp_path / "skills.json"
    first = make_slave().instantiate().initialize(library_path=str(path))
    first.set_q(Q_HOME)
    teach_one(first)
    first.free()
    before = path.read_bytes()
    path.chmod(0o444)
    slave = make_slave().instantiate().initialize(library_path=str(path))
    slave.set_q(Q_HOME)
    assert slave.get("library_saved")
    slave.set(teach=True)
    for k in range(51):
        slave.set_q(Q_HOME + (Q_REACH - Q_HOME) * 0.6 * k / 50)
        slave.step()
    slave.set(teach=False)
    # The step completed (fmi2OK, as engines need) and handed the save to the saver
    # thread; at a later step its failure shows: an error-status log line, the
    # outputs, and fmi2Error from fmi2Terminate if it still fails then.
    assert slave.fmu.fmi2DoStep(slave.fmu.component, slave.time, 0.01, 1) == 0
    slave.time += 0.01
    assert not slave.get("library_saved"), "not saved until the saver reports"
    assert not settle(slave)
    assert any(s == 3 and "read-only" in m for s, _, m in slave.log), slave.log
    assert slave.get("n_demos") == 2, "the demonstration is kept in memory"
    assert not slave.get("library_saved")
    assert slave.get("event") == LIBRARY_SAVE_FAILED
    assert any("read-only" in m for _, _, m in slave.log), slave.log
    assert path.read_bytes() == before
    assert stat.S_IMODE(path.stat().st_mode) == 0o444
    # Writable again: the next demonstration saves both.
    path.chmod(0o644)
    teach_one(slave, scale=0.8)
    assert settle(slave)
    assert demos_in(path) == 3


def test_terminate_answers_error_while_demonstrations_are_only_in_memory(make_slave, tmp_path):
    path = tmp_path / "skills.json"
    first = make_slave().instantiate().initialize(library_path=str(path))
    first.set_q(Q_HOME)
    teach_one(first)
    first.free()
    path.chmod(0o444)
    slave = make_slave().instantiate().initialize(library_path=str(path))
    slave.set_q(Q_HOME)
    teach_one(slave, scale=0.8)
    assert not slave.get("library_saved")
    with pytest.raises(FMICallException) as refused:
        slave.fmu.fmi2Terminate(slave.fmu.component)
    assert refused.value.status == 3, "fmi2Error"
    assert any("lost when the instance is freed" in m for _, _, m in slave.log), slave.log
    # Once the file is writable, terminate saves what was only in memory.
    path.chmod(0o644)
    again = make_slave().instantiate().initialize(library_path=str(path))
    again.set_q(Q_HOME)
    path.chmod(0o444)
    teach_one(again, scale=0.7)
    path.chmod(0o644)
    assert again.fmu.fmi2Terminate(again.fmu.component) == 0
    assert demos_in(path) == 2


def test_two_instances_on_one_library_lose_no_demonstration(make_slave, tmp_path):
    path = tmp_path / "shared.json"
    a = make_slave(name="a").instantiate().initialize(library_path=str(path))
    b = make_slave(name="b").instantiate().initialize(library_path=str(path))
    for slave in (a, b):
        slave.set_q(Q_HOME)
    for k in range(3):
        teach_one(a, scale=0.5 + 0.1 * k)
        assert settle(a)
        teach_one(b, to=Q_HOME + np.array([-0.5, 0.3, 0.1, 0.4, 0.0, -0.2, 0.0]), scale=0.5 + 0.1 * k)
        assert settle(b)
    assert demos_in(path) == 6
    # Each instance adopted the other's demonstrations when it saved.
    assert b.get("n_demos") == 6


def test_stale_temporaries_of_a_killed_writer_are_removed_at_initialisation(make_slave, tmp_path):
    path = tmp_path / "skills.json"
    first = make_slave().instantiate().initialize(library_path=str(path))
    first.set_q(Q_HOME)
    teach_one(first)
    first.free()
    stale = tmp_path / ".skills.json.tmp-12345-0"
    stale.write_text("half a library")
    make_slave().instantiate().initialize(library_path=str(path))
    assert not stale.exists()


@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 KiB tmpfs (needs root; skipped where mounting is not allowed)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {done.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", str(mount)], check=True)


def test_a_full_disk_is_visible_and_nothing_is_lost(make_slave, tiny_disk):
    path = tiny_disk / "skills.json"
    slave = make_slave().instantiate().initialize(library_path=str(path), n_samples=100)
    slave.set_q(Q_HOME)
    teach_one(slave)
    assert settle(slave) and demos_in(path) == 1
    filler = tiny_disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 512)
    except OSError:
        pass
    finally:
        os.close(fd)
    before = path.read_bytes()
    teach_one(slave, scale=0.6)
    assert slave.get("n_demos") == 2
    assert not settle(slave)
    assert slave.get("event") == LIBRARY_SAVE_FAILED
    assert path.read_bytes() == before, "the old library is intact"
    assert [p.name for p in tiny_disk.iterdir() if p.name.startswith(".")] == [], "no temporary left"
    filler.unlink()
    teach_one(slave, scale=0.8)
    assert settle(slave)
    assert demos_in(path) == 3


def test_an_overflowing_goal_quaternion_is_refused_and_outputs_stay_finite(make_slave):
    slave = make_slave().instantiate().initialize(u_trig=10.0)
    slave.set_q(Q_HOME)
    teach_one(slave)
    count = slave.get("event_count")
    slave.set(goal__qw=1e300, goal__qx=1e300)
    slave.set(execute=True)
    slave.step()
    assert slave.get("event") == INVALID_GOAL_ORIENTATION
    assert slave.get("event_count") == count + 1
    assert not slave.get("executing")
    for name in ["x_ref.x", "x_ref.qw", "uncertainty", "ik_residual"] + [f"q_ref[{i}]" for i in range(1, 8)]:
        assert math.isfinite(slave.get(name)), name
    state = slave.fmu.getFMUstate()
    data = slave.fmu.serializeFMUstate(state)
    slave.fmu.deSerializeFMUstate(data)


@pytest.mark.parametrize("duration", [1e-300, 1e-3, 1e300])
def test_durations_outside_the_sane_range_are_refused(make_slave, duration):
    slave = make_slave().instantiate().initialize()
    with pytest.raises(FMICallException) as info:
        slave.set(duration=duration)
    assert info.value.status == ERROR
    assert any("duration" in m for m in slave.errors()), slave.log

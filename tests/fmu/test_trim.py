"""demo.trim_speed: a pause before and after the movement while teach is high does
not change the demonstration the FMU learns (the idle head and tail are trimmed
before resampling), unless trimming is switched off."""

import json

import numpy as np
import pytest

from gpdmp_fmu import Q_HOME, Q_REACH, settle, smooth

H = 0.01


def taught_positions(make_slave, library, trim_speed, head, tail, step=H, noise=0.0):
    """Teaches one minimum-jerk reach with `head` s of rest before it and `tail` s
    of hold after it, all while teach is high, communicating every `step` s with
    Gaussian encoder noise of `noise` rad on every measured joint; returns the saved
    demonstration."""
    start = {"library_path": str(library)}
    if trim_speed is not None:
        start["demo.trim_speed"] = trim_speed
    slave = make_slave().instantiate().initialize(**start)
    slave.set_q(Q_HOME)
    slave.step(step)
    slave.set(teach=True)
    moving = int(round(1.5 / step))
    path = [Q_HOME] * int(round(head / step))
    path += [Q_HOME + (Q_REACH - Q_HOME) * smooth(k / moving) for k in range(moving + 1)]
    path += [Q_REACH] * int(round(tail / step))
    encoder = np.random.default_rng(7)
    for q in path:
        slave.set_q(q + encoder.normal(0.0, noise, len(q)))
        slave.step(step)
    slave.set(teach=False)
    slave.step(step)
    assert slave.get("n_demos") == 1, slave.log
    assert settle(slave)
    demos = json.loads(library.read_text())["demonstrations"]
    return np.array(demos[0]["positions"])


def test_pauses_are_trimmed_by_default_and_kept_with_trim_speed_0(make_slave, tmp_path):
    plain = taught_positions(make_slave, tmp_path / "plain.json", None, 0.0, 0.0)
    paused = taught_positions(make_slave, tmp_path / "paused.json", None, 0.4, 0.6)
    kept = taught_positions(make_slave, tmp_path / "kept.json", 0.0, 0.4, 0.6)
    assert np.abs(paused - plain).max() < 1e-3, "the default trim removes the pauses"
    assert np.abs(kept - plain).max() > 0.05, "without trimming the pauses shift the time base"
    assert np.allclose(paused[-1], kept[-1]) and np.allclose(paused[0], kept[0]), "ends stay recorded"


@pytest.mark.parametrize("step", [0.01, 0.001])
def test_encoder_noise_does_not_keep_the_pauses_at_any_step_size(make_slave, tmp_path, step):
    # 1e-4 rad on every joint moves the hand by a few tenths of a millimetre: from one
    # sample to the next that read as movement, and the pauses stayed in the time base
    # (5 cm off, as untrimmed). Trimmed, the ends may move by a sample (3.7 mm at 100 Hz).
    plain = taught_positions(make_slave, tmp_path / "plain.json", None, 0.0, 0.0)
    noisy = taught_positions(make_slave, tmp_path / "noisy.json", None, 0.4, 0.6, step, 1e-4)
    assert np.abs(noisy - plain).max() < 5e-3, "the default trim removes noisy pauses"


@pytest.mark.parametrize("bad", [-0.1, 1.0])
def test_a_trim_speed_outside_0_1_is_refused(make_slave, bad):
    slave = make_slave().instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    with pytest.raises(Exception):
        slave.set(**{"demo.trim_speed": bad})
    assert any("demo.trim_speed" in m for m in slave.errors()), slave.log

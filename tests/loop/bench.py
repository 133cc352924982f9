"""Speed of the closed loop outside the host, in simulated seconds per wall-clock
second, at 100 Hz (five 2 ms MuJoCo steps per communication step):

- MuJoCo alone: the free scene stepped in one `mj_step(nstep=...)` call, servos held;
- libcosim, free run: GpDmpArmLoop.ssp simulated with nothing but its connections;
- libcosim, scenario: the loop tests' teach-then-execute scenario, Python acting
  through the override manipulator every step;
- fmpy, scenario: the same scenario in two_fmus.py's fmpy master.

    .venv/bin/python tests/loop/bench.py [--seconds 60]
"""

import argparse
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cosim_ssp import SSP, CosimLoop  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from two_fmus import H, ROOT, Loop  # noqa: E402


def mujoco_alone(seconds):
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "scenes" / "free.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    steps = int(round(seconds / model.opt.timestep))
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    return seconds / (time.perf_counter() - start)


def libcosim_free_run(seconds, tmp):
    folder = Path(tmp) / "free"
    with zipfile.ZipFile(SSP) as z:
        z.extractall(folder)
    execution = CosimExecution.from_ssp_file(str(folder / "SystemStructure.ssd"))
    steps = int(round(seconds / H))
    start = time.perf_counter()
    assert execution.step(steps)
    return seconds / (time.perf_counter() - start)


def scenario_speed(make_loop, tmp, repeats):
    rates = []
    for k in range(repeats):
        loop = make_loop(Path(tmp) / f"run{k}")
        start = time.perf_counter()
        loop.run()
        wall = time.perf_counter() - start
        rates.append(loop_time(loop) / wall)
        if hasattr(loop, "free"):
            loop.free()
    return max(rates)


def loop_time(loop):
    return loop.steps * H if hasattr(loop, "steps") else loop.arm.time


def main():
    parser = argparse.ArgumentParser(description="closed-loop speed at 100 Hz")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated time of the free runs")
    parser.add_argument("--repeats", type=int, default=3, help="scenario runs (the best is reported)")
    args = parser.parse_args()
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            ("MuJoCo alone (free scene, mj_step in C)", mujoco_alone(args.seconds)),
            ("libcosim, GpDmpArmLoop.ssp, free run", libcosim_free_run(args.seconds, tmp)),
            ("libcosim, teach-then-execute scenario", scenario_speed(CosimLoop, tmp, args.repeats)),
            ("fmpy master, teach-then-execute scenario", scenario_speed(Loop, tmp, args.repeats)),
        ]
    for name, rate in rows:
        print(f"{name:45s} {rate:8.1f} x real time")


if __name__ == "__main__":
    main()

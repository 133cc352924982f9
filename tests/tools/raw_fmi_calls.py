"""Records a seeded sequence of raw FMI 2.0 Co-Simulation calls and every answer.

Loads an FMU's binary with ctypes (no importer library between the calls and the
FMU), issues a pseudo-random but seeded sequence of calls — instantiate (also with a
wrong GUID, Model Exchange, a bad resource location), setters of every type with
good and bad values, steps with right and wrong times, episodes with Boolean inputs
held high while the Real inputs move smoothly (teach/execute for GpDmp), FMU state
get/set/free/serialise/deserialise (also corrupted), reset, terminate, status
queries, unsupported calls and calls in the wrong state — and writes one JSON line
per call: the call, its arguments, the status, the values it returned and the log
lines it sent. Two recordings of two builds of the same FMU compare with `cmp`:
identical files mean identical answers.

    python tests/tools/raw_fmi_calls.py target/fmu/GpDmp.fmu --calls 5000 --seed 1 --out a.jsonl

Only the standard library is used, so any Python 3 runs it. Paths of the unpacked
FMU are written as `<FMU>` so that two recordings made in different folders compare.
"""

import argparse
import ctypes as C
import hashlib
import json
import math
import random
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
ME, CS = 0, 1

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_char_p)
ALLOC = C.CFUNCTYPE(C.c_void_p, C.c_size_t, C.c_size_t)
FREE = C.CFUNCTYPE(None, C.c_void_p)
STEP_FINISHED = C.CFUNCTYPE(None, C.c_void_p, C.c_int)


class Callbacks(C.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ALLOC),
        ("freeMemory", FREE),
        ("stepFinished", STEP_FINISHED),
        ("componentEnvironment", C.c_void_p),
    ]


VR = C.c_uint
P = C.c_void_p


def declare(lib):
    """Argument and result types of the 34 functions (fmi2FunctionTypes.h)."""
    sig = {
        "fmi2GetTypesPlatform": (C.c_char_p, []),
        "fmi2GetVersion": (C.c_char_p, []),
        "fmi2SetDebugLogging": (C.c_int, [P, C.c_int, C.c_size_t, C.POINTER(C.c_char_p)]),
        "fmi2Instantiate": (P, [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.POINTER(Callbacks), C.c_int, C.c_int]),
        "fmi2FreeInstance": (None, [P]),
        "fmi2SetupExperiment": (C.c_int, [P, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double]),
        "fmi2EnterInitializationMode": (C.c_int, [P]),
        "fmi2ExitInitializationMode": (C.c_int, [P]),
        "fmi2Terminate": (C.c_int, [P]),
        "fmi2Reset": (C.c_int, [P]),
        "fmi2GetReal": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_double)]),
        "fmi2GetInteger": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int)]),
        "fmi2GetBoolean": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int)]),
        "fmi2GetString": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_char_p)]),
        "fmi2SetReal": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_double)]),
        "fmi2SetInteger": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int)]),
        "fmi2SetBoolean": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int)]),
        "fmi2SetString": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_char_p)]),
        "fmi2GetFMUstate": (C.c_int, [P, C.POINTER(P)]),
        "fmi2SetFMUstate": (C.c_int, [P, P]),
        "fmi2FreeFMUstate": (C.c_int, [P, C.POINTER(P)]),
        "fmi2SerializedFMUstateSize": (C.c_int, [P, P, C.POINTER(C.c_size_t)]),
        "fmi2SerializeFMUstate": (C.c_int, [P, P, C.c_char_p, C.c_size_t]),
        "fmi2DeSerializeFMUstate": (C.c_int, [P, C.c_char_p, C.c_size_t, C.POINTER(P)]),
        "fmi2GetDirectionalDerivative": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_double), C.POINTER(C.c_double)]),
        "fmi2SetRealInputDerivatives": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int), C.POINTER(C.c_double)]),
        "fmi2GetRealOutputDerivatives": (C.c_int, [P, C.POINTER(VR), C.c_size_t, C.POINTER(C.c_int), C.POINTER(C.c_double)]),
        "fmi2DoStep": (C.c_int, [P, C.c_double, C.c_double, C.c_int]),
        "fmi2CancelStep": (C.c_int, [P]),
        "fmi2GetStatus": (C.c_int, [P, C.c_int, C.POINTER(C.c_int)]),
        "fmi2GetRealStatus": (C.c_int, [P, C.c_int, C.POINTER(C.c_double)]),
        "fmi2GetIntegerStatus": (C.c_int, [P, C.c_int, C.POINTER(C.c_int)]),
        "fmi2GetBooleanStatus": (C.c_int, [P, C.c_int, C.POINTER(C.c_int)]),
        "fmi2GetStringStatus": (C.c_int, [P, C.c_int, C.POINTER(C.c_char_p)]),
    }
    for name, (result, args) in sig.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = result, args
    return sig


def real(x):
    """A float as JSON can carry it exactly: hex for every value, incl. NaN and inf."""
    return float(x).hex() if math.isfinite(x) else repr(float(x))


class Variable:
    def __init__(self, element):
        self.name = element.get("name")
        self.vr = int(element.get("valueReference"))
        self.causality = element.get("causality", "local")
        self.variability = element.get("variability", "continuous")
        typed = next(iter(element))
        self.type = typed.tag
        self.start = typed.get("start")


class Recorder:
    def __init__(self, fmu, seed, out):
        self.rng = random.Random(seed)
        self.out = out
        self.dir = Path(tempfile.mkdtemp(prefix="raw_fmi_"))
        with zipfile.ZipFile(fmu) as z:
            z.extractall(self.dir)
        md = ET.parse(self.dir / "modelDescription.xml").getroot()
        self.guid = md.get("guid")
        ident = md.find("CoSimulation").get("modelIdentifier")
        self.lib = C.CDLL(str(self.dir / "binaries" / "linux64" / f"{ident}.so"))
        declare(self.lib)
        self.vars = [Variable(v) for v in md.find("ModelVariables")]
        self.by_type = {t: [v for v in self.vars if v.type == t] for t in ("Real", "Integer", "Boolean", "String")}
        self.inputs = [v for v in self.vars if v.causality == "input" and v.type == "Real"]
        self.switches = [v for v in self.vars if v.causality == "input" and v.type == "Boolean"]
        self.categories = [c.get("name") for c in md.find("LogCategories") or []]
        self.logs = []
        self.logger = LOGGER(self.on_log)
        self.callbacks = Callbacks(self.logger, ALLOC(), FREE(), STEP_FINISHED(), None)
        self.resources = (self.dir / "resources").as_uri() + "/"
        self.c = None
        self.stepping = False
        self.stuck = False
        self.t = 0.0
        self.states = []
        self.blobs = []
        self.n = 0

    def on_log(self, env, name, status, category, fmt, arg):
        fmt = fmt.decode("utf-8", "replace") if fmt else ""
        message = arg.decode("utf-8", "replace") if fmt == "%s" and arg else fmt
        self.logs.append([status, (category or b"").decode(), message.replace(str(self.dir), "<FMU>")])

    def emit(self, call, args, status, out=None):
        record = {"i": self.n, "call": call, "args": args, "status": status}
        if out is not None:
            record["out"] = out
        if self.logs:
            record["log"] = self.logs
        self.out.write(json.dumps(record, sort_keys=True) + "\n")
        self.logs = []
        self.n += 1

    # --- value choices --------------------------------------------------------------
    def real_value(self, v):
        start = float(v.start) if v.start is not None else 0.0
        r = self.rng.random()
        if r < 0.55:
            return start
        if r < 0.75:
            return start + self.rng.uniform(-0.2, 0.2)
        if r < 0.85:
            return self.rng.choice([0.0, -1.0, 1.0, 2.0, 0.5, 1e-3, 100.0])
        return self.rng.choice([math.nan, math.inf, -math.inf, 1e300, -1e300, -5.0])

    def integer_value(self, v):
        start = int(v.start) if v.start is not None else 0
        return self.rng.choice([start, start, start + 1, max(start - 1, 0), 0, -1, 3, 100, 2**31 - 1, -(2**31)])

    def string_value(self, v):
        return self.rng.choice(
            [v.start or "", v.start or "", "", str(self.dir / "no" / "such.urdf"), str(self.dir / "lib.json"), str(self.dir / "ü%s%d\u00e9"), str(self.dir / ("x" * 200))]
        )

    # --- calls ----------------------------------------------------------------------
    def instantiate(self):
        r = self.rng.random()
        guid, kind, location, name = self.guid, CS, self.resources, "raw"
        if r < 0.05:
            guid = "{00000000-0000-0000-0000-000000000000}"
        elif r < 0.08:
            kind = ME
        elif r < 0.11:
            location = "http://example.com/resources"
        elif r < 0.13:
            name = ""
        elif r < 0.16:
            location = ""
        logging = 1
        c = self.lib.fmi2Instantiate(name.encode(), kind, guid.encode(), location.encode(), C.byref(self.callbacks), 0, logging)
        self.emit("fmi2Instantiate", [name, kind, guid == self.guid, location.replace(str(self.dir), "<FMU>")], c is not None)
        if c is not None:
            self.c = c
            self.stepping = False
            self.t = 0.0

    def free(self):
        self.free_states()
        self.lib.fmi2FreeInstance(self.c)
        self.emit("fmi2FreeInstance", [], None)
        self.c = None

    def free_states(self):
        for s in self.states:
            slot = P(s)
            status = self.lib.fmi2FreeFMUstate(self.c, C.byref(slot))
            self.emit("fmi2FreeFMUstate", [], status, slot.value is None)
        self.states = []

    def setup(self):
        start = self.rng.choice([0.0, 0.0, 0.0, 0.5, math.nan])
        status = self.lib.fmi2SetupExperiment(self.c, 0, 0.0, start, 0, 0.0)
        if status == OK:
            self.t = start
        self.emit("fmi2SetupExperiment", [real(start)], status)

    def simple(self, name):
        status = getattr(self.lib, name)(self.c)
        self.emit(name, [], status)
        if status == OK and name in ("fmi2Reset", "fmi2Terminate", "fmi2ExitInitializationMode"):
            self.stepping = name == "fmi2ExitInitializationMode"
        if status == OK and name == "fmi2Reset":
            self.t = 0.0
        # The error state (a failed initialisation) and the terminated state are left
        # by fmi2Reset; the run loop mostly does that next.
        self.stuck = status in (ERROR, FATAL) and name == "fmi2ExitInitializationMode" or (
            status == OK and name == "fmi2Terminate"
        ) or (self.stuck and not (status == OK and name == "fmi2Reset"))
        return status

    def initialise(self):
        """The usual way in: setup, initialisation mode with a few parameters set, exit."""
        if self.rng.random() < 0.5:
            self.setup()
        self.simple("fmi2EnterInitializationMode")
        for _ in range(self.rng.randint(0, 3)):
            self.random_set()
        self.simple("fmi2ExitInitializationMode")

    def get(self, kind, variables, vrs=None):
        vrs = vrs if vrs is not None else [v.vr for v in variables]
        n = len(vrs)
        arr = (VR * n)(*vrs)
        ctype = {"Real": C.c_double, "Integer": C.c_int, "Boolean": C.c_int, "String": C.c_char_p}[kind]
        values = (ctype * n)()
        status = getattr(self.lib, f"fmi2Get{kind}")(self.c, arr, n, values)
        out = None
        if status in (OK, WARNING):
            if kind == "Real":
                out = [real(x) for x in values]
            elif kind == "String":
                out = [(x or b"").decode("utf-8", "replace").replace(str(self.dir), "<FMU>") for x in values]
            else:
                out = list(values)
        self.emit(f"fmi2Get{kind}", vrs, status, out)

    def get_all(self):
        for kind, variables in self.by_type.items():
            if variables:
                self.get(kind, variables)

    def set(self, kind, pairs):
        n = len(pairs)
        arr = (VR * n)(*[vr for vr, _ in pairs])
        if kind == "Real":
            values = (C.c_double * n)(*[x for _, x in pairs])
            shown = [real(x) for _, x in pairs]
        elif kind == "String":
            values = (C.c_char_p * n)(*[x.encode() for _, x in pairs])
            shown = [x.replace(str(self.dir), "<FMU>") for _, x in pairs]
        else:
            values = (C.c_int * n)(*[x for _, x in pairs])
            shown = [x for _, x in pairs]
        status = getattr(self.lib, f"fmi2Set{kind}")(self.c, arr, n, values)
        self.emit(f"fmi2Set{kind}", [[vr for vr, _ in pairs], shown], status)
        return status

    def random_set(self):
        kind = self.rng.choice(["Real", "Real", "Real", "Integer", "Boolean", "String"])
        variables = self.by_type[kind]
        if not variables:
            return
        chosen = self.rng.sample(variables, min(len(variables), self.rng.randint(1, 4)))
        make = {
            "Real": self.real_value,
            "Integer": self.integer_value,
            "Boolean": lambda v: self.rng.choice([0, 1, 1, 2]),
            "String": self.string_value,
        }[kind]
        self.set(kind, [(v.vr, make(v)) for v in chosen])

    def step(self, h=None):
        h = h if h is not None else self.rng.choice([0.01, 0.01, 0.01, 0.02, 0.005])
        t = self.t
        r = self.rng.random()
        if r < 0.03:
            t = self.t + 0.5
        elif r < 0.05:
            h = self.rng.choice([0.0, -0.01, math.nan, math.inf])
        status = self.lib.fmi2DoStep(self.c, t, h, 1)
        if status in (OK, WARNING, DISCARD):
            self.t = t + h
        if status in (ERROR, FATAL) and self.logs and "state Error" not in self.logs[-1][2]:
            self.stuck = self.stuck or status == FATAL or "communication" not in self.logs[-1][2]
        self.emit("fmi2DoStep", [real(t), real(h)], status)
        return status

    def outputs(self):
        outs = [v for v in self.vars if v.causality == "output"]
        for kind in ("Real", "Integer", "Boolean", "String"):
            chosen = [v for v in outs if v.type == kind]
            if chosen:
                self.get(kind, chosen)

    def episode(self):
        """Boolean inputs high while every Real input moves smoothly to a nearby value."""
        if not self.inputs:
            return
        starts = {}
        vrs = [v.vr for v in self.inputs]
        arr = (VR * len(vrs))(*vrs)
        values = (C.c_double * len(vrs))()
        status = self.lib.fmi2GetReal(self.c, arr, len(vrs), values)
        self.emit("fmi2GetReal", vrs, status, [real(x) for x in values] if status == OK else None)
        if status != OK:
            return
        for v, x in zip(self.inputs, values):
            starts[v.vr] = x if math.isfinite(x) else 0.0
        targets = {vr: x + self.rng.uniform(-0.25, 0.25) for vr, x in starts.items()}
        switch = self.rng.choice(self.switches) if self.switches else None
        if switch is not None:
            self.set("Boolean", [(switch.vr, 1)])
        n = self.rng.randint(20, 140)
        for k in range(n + 1):
            s = k / n
            blend = s * s * s * (10 - 15 * s + 6 * s * s)
            self.set("Real", [(vr, starts[vr] + (targets[vr] - starts[vr]) * blend) for vr in vrs])
            if self.step(0.01) not in (OK, WARNING, DISCARD):
                break
            if k % 10 == 0:
                self.outputs()
        if switch is not None:
            self.set("Boolean", [(switch.vr, 0)])
        for _ in range(self.rng.randint(1, 60)):
            self.step(0.01)
        self.outputs()

    def get_state(self):
        slot = P(self.states[-1]) if self.states and self.rng.random() < 0.3 else P()
        reuse = slot.value is not None
        status = self.lib.fmi2GetFMUstate(self.c, C.byref(slot))
        if status == OK and not reuse:
            self.states.append(slot.value)
        self.emit("fmi2GetFMUstate", [reuse], status)

    def set_state(self):
        if not self.states:
            return
        status = self.lib.fmi2SetFMUstate(self.c, self.rng.choice(self.states))
        self.emit("fmi2SetFMUstate", [], status)
        self.query_time()

    def query_time(self):
        value = C.c_double()
        status = self.lib.fmi2GetRealStatus(self.c, 2, C.byref(value))
        self.emit("fmi2GetRealStatus", [2], status, real(value.value) if status == OK else None)
        self.stepping = status == OK
        if status == OK:
            self.t = value.value

    def serialize(self):
        if not self.states:
            return
        state = self.rng.choice(self.states)
        size = C.c_size_t()
        status = self.lib.fmi2SerializedFMUstateSize(self.c, state, C.byref(size))
        self.emit("fmi2SerializedFMUstateSize", [], status, size.value if status == OK else None)
        if status != OK:
            return
        n = size.value - (1 if self.rng.random() < 0.05 else 0)
        buf = C.create_string_buffer(max(n, 1))
        status = self.lib.fmi2SerializeFMUstate(self.c, state, buf, n)
        blob = buf.raw[:n]
        self.emit("fmi2SerializeFMUstate", [n], status, self.digest(blob) if status == OK else None)
        if status == OK:
            self.blobs.append(blob)

    def digest(self, blob):
        """SHA-256 of state bytes, with the unpack folder (a state may hold paths) as `<FMU>`."""
        return hashlib.sha256(blob.replace(str(self.dir).encode(), b"<FMU>")).hexdigest()

    def deserialize(self):
        if not self.blobs:
            return
        blob = bytearray(self.rng.choice(self.blobs))
        r = self.rng.random()
        if r < 0.1 and blob:
            blob[self.rng.randrange(len(blob))] ^= 0xFF
        elif r < 0.15:
            blob = blob[: self.rng.randrange(len(blob) + 1)]
        slot = P()
        status = self.lib.fmi2DeSerializeFMUstate(self.c, bytes(blob), len(blob), C.byref(slot))
        self.emit("fmi2DeSerializeFMUstate", [len(blob), self.digest(bytes(blob))], status)
        if status == OK:
            self.states.append(slot.value)

    def debug_logging(self):
        names = self.rng.sample(self.categories + ["noSuchCategory"], self.rng.randint(0, 2))
        arr = (C.c_char_p * len(names))(*[n.encode() for n in names])
        on = self.rng.choice([1, 1, 1, 0])
        status = self.lib.fmi2SetDebugLogging(self.c, on, len(names), arr)
        self.emit("fmi2SetDebugLogging", [on, names], status)

    def status_queries(self):
        for name, ctype in [("fmi2GetStatus", C.c_int), ("fmi2GetRealStatus", C.c_double), ("fmi2GetIntegerStatus", C.c_int), ("fmi2GetBooleanStatus", C.c_int), ("fmi2GetStringStatus", C.c_char_p)]:
            kind = self.rng.randrange(4)
            value = ctype()
            status = getattr(self.lib, name)(self.c, kind, C.byref(value))
            shown = None
            if status == OK:
                shown = real(value.value) if ctype is C.c_double else (value.value.decode() if ctype is C.c_char_p and value.value else value.value)
            self.emit(name, [kind], status, shown)

    def unsupported(self):
        name = self.rng.choice(["fmi2CancelStep", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"])
        f = getattr(self.lib, name)
        if name == "fmi2CancelStep":
            status = f(self.c)
        elif name == "fmi2GetDirectionalDerivative":
            status = f(self.c, None, 0, None, 0, None, None)
        else:
            status = f(self.c, None, 0, None, None)
        self.emit(name, [], status)

    def bad_reference(self):
        kind = self.rng.choice(["Real", "Integer", "Boolean", "String"])
        wrong = [v.vr for v in self.vars if v.type != kind]
        vr = self.rng.choice(wrong + [len(self.vars) + 7, 2**32 - 1])
        self.get(kind, [], [vr])

    def run(self, calls):
        self.emit("fmi2GetVersion", [], self.lib.fmi2GetVersion().decode())
        self.emit("fmi2GetTypesPlatform", [], self.lib.fmi2GetTypesPlatform().decode())
        actions = [
            (self.setup, 2), (lambda: self.simple("fmi2EnterInitializationMode"), 4),
            (lambda: self.simple("fmi2ExitInitializationMode"), 4), (self.random_set, 14),
            (self.get_all, 4), (self.step, 20), (self.episode, 8), (self.outputs, 4),
            (self.get_state, 3), (self.set_state, 3), (self.serialize, 2), (self.deserialize, 2),
            (lambda: self.simple("fmi2Reset"), 1), (lambda: self.simple("fmi2Terminate"), 1),
            (self.status_queries, 2), (self.unsupported, 1), (self.bad_reference, 2),
            (self.debug_logging, 1), (self.free, 1),
        ]
        weights = [w for _, w in actions]
        while self.n < calls:
            if self.c is None:
                self.instantiate()
                continue
            if self.stuck and self.rng.random() < 0.8:
                self.simple("fmi2Reset")
                continue
            if not self.stepping and self.rng.random() < 0.6:
                self.initialise()
                continue
            action = self.rng.choices(actions, weights)[0][0]
            action()
        if self.c is not None:
            self.free()
        shutil.rmtree(self.dir, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", type=Path)
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    with open(args.out, "w") as out:
        recorder = Recorder(args.fmu, args.seed, out)
        recorder.run(args.calls)
    print(f"{recorder.n} calls recorded in {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()

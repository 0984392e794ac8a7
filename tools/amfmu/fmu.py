"""An FMU opened with FMPy's FMU2Slave, addressed by variable name. Value references come
from the FMU's modelDescription.xml; the hot path uses preallocated arrays."""
import ctypes
import shutil
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

_LABELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


_SINKS = {}
_CALLBACKS = None


def _callbacks():
    """One set of callbacks for the process: FMPy's C logger proxy (which formats the
    variadic message) keeps a single global target, so the logger dispatches the
    (status, message) pairs to the sink of each instance by its name."""
    global _CALLBACKS
    if _CALLBACKS is None:
        from fmpy.fmi1 import calloc, free
        from fmpy.logging import addLoggerProxy

        def log(env, name, status, category, message):
            _SINKS.setdefault(name.decode("utf-8", "replace"), []).append((int(status), message.decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        _CALLBACKS = (cb, log)
    return _CALLBACKS[0]


class HarnessError(Exception):
    """A clear, user-facing error (missing FMU, variable, scenario...)."""


class Fmu:
    """`strict`: any status other than fmi2OK from a step, get or set is an error (the way
    PyFMI's master treats fmi2Warning). `initialize=False` leaves the instance in
    initialization mode (values may be exchanged there) until `exit_initialization()`."""

    def __init__(self, path, instance_name, parameters=None, initialize=True, strict=False):
        path = Path(path)
        if not path.is_file():
            raise HarnessError(f"FMU not found: {path} (build it with tools/main.sh or "
                               f"'cargo run --release -p fmu-packager')")
        self.path = path
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.log = _SINKS[instance_name] = []
        self.slave.instantiate(callbacks=_callbacks())
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in (parameters or {}).items():
            self.set_start(name, value)
        self.time_in_fmu = 0.0
        self.error_from = 1 if strict else 2  # the lowest status that stops the run
        self._get = self.slave._functions["fmi2GetReal"]
        self._set = self.slave._functions["fmi2SetReal"]
        self._step = self.slave._functions["fmi2DoStep"]
        if initialize:
            self.exit_initialization()

    def exit_initialization(self):
        try:
            self.slave.exitInitializationMode()
        except Exception:
            raise HarnessError(f"{self.path.name}: initialization failed: {self.last_error()}") from None

    def _check(self, status, what):
        if status >= self.error_from:
            label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
            msg = self.last_error() if status > 1 else (self.warnings() or ["(no message)"])[-1]
            raise HarnessError(f"{self.path.name}: {what} returned {label}: {msg}")

    def last_error(self):
        errors = [m for (s, m) in self.log if s >= 3]
        return errors[-1] if errors else "(no message)"

    def warnings(self):
        return [m for (s, m) in self.log if s == 1]

    def vr(self, name):
        try:
            return self.vars[name].valueReference
        except KeyError:
            raise HarnessError(f"{self.path.name} has no variable '{name}'") from None

    def set_start(self, name, value):
        vr = self.vr(name)
        setter, cast = {"Boolean": (self.slave.setBoolean, bool), "Integer": (self.slave.setInteger, int),
                        "String": (self.slave.setString, str)}.get(self.vars[name].type, (self.slave.setReal, float))
        try:
            setter([vr], [cast(value)])
        except Exception:
            raise HarnessError(f"{self.path.name}: cannot set '{name}' = {value!r}: {self.last_error()}") from None

    def reals(self, names):
        """A reusable accessor for a list of Real variables."""
        return Block(self, names)

    def do_step(self, t, h):
        t0 = time.perf_counter()
        status = self._step(self.slave.component, t, h, 1)
        self.time_in_fmu += time.perf_counter() - t0
        self._check(status, f"fmi2DoStep at t = {t:.3f} s")

    def close(self):
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


class Block:
    """Consecutive get/set of a fixed list of Real variables with preallocated buffers."""

    def __init__(self, fmu, names):
        self.fmu = fmu
        self.names = list(names)
        self.n = len(self.names)
        self.vr = (ctypes.c_uint * self.n)(*[fmu.vr(n) for n in self.names])
        self.values = np.zeros(self.n)
        self._ptr = self.values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def get(self):
        t0 = time.perf_counter()
        st = self.fmu._get(self.fmu.slave.component, self.vr, self.n, self._ptr)
        self.fmu.time_in_fmu += time.perf_counter() - t0
        self.fmu._check(st, "fmi2GetReal")
        return self.values

    def set(self, values):
        self.values[:] = values
        t0 = time.perf_counter()
        st = self.fmu._set(self.fmu.slave.component, self.vr, self.n, self._ptr)
        self.fmu.time_in_fmu += time.perf_counter() - t0
        self.fmu._check(st, "fmi2SetReal")

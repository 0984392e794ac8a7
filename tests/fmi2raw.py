"""A minimal FMI 2.0 co-simulation importer on ctypes, for tests that must see every status
code, NULL argument and log line (FMPy's FMU2Slave raises on errors and hides some of that).

Value references always come from the FMU's modelDescription.xml."""
import ctypes as C
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
CS = 1

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", C.c_void_p), ("freeMemory", C.c_void_p),
                ("stepFinished", C.c_void_p), ("componentEnvironment", C.c_void_p)]


class Fmu:
    """An unpacked FMU: its library, model description and a log of every logger call."""

    def __init__(self, fmu_path):
        self.tmp = tempfile.TemporaryDirectory()
        zipfile.ZipFile(fmu_path).extractall(self.tmp.name)
        self.dir = Path(self.tmp.name)
        root = ET.parse(self.dir / "modelDescription.xml").getroot()
        self.guid = root.get("guid")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        self.vars = {v.get("name"): v for v in root.find("ModelVariables")}
        self.lib = C.CDLL(str(self.dir / "binaries/linux64" / f"{self.identifier}.so"))
        self.log = []  # (instance name, status, category, message)

        def logger(env, name, status, category, fmt, msg):
            assert fmt == b"%s", f"logger called with format {fmt!r}"
            self.log.append((name.decode(), status, category.decode(), msg.decode()))

        self._logger = LOGGER(logger)
        self.callbacks = Callbacks(self._logger, None, None, None, None)
        L = self.lib
        p, u, d, i, sz = C.c_void_p, C.c_uint, C.c_double, C.c_int, C.c_size_t
        sig = {
            "fmi2Instantiate": (p, [C.c_char_p, i, C.c_char_p, C.c_char_p, C.POINTER(Callbacks), i, i]),
            "fmi2FreeInstance": (None, [p]),
            "fmi2SetupExperiment": (i, [p, i, d, d, i, d]),
            "fmi2EnterInitializationMode": (i, [p]),
            "fmi2ExitInitializationMode": (i, [p]),
            "fmi2Terminate": (i, [p]),
            "fmi2Reset": (i, [p]),
            "fmi2DoStep": (i, [p, d, d, i]),
            "fmi2GetReal": (i, [p, C.POINTER(u), sz, C.POINTER(d)]),
            "fmi2SetReal": (i, [p, C.POINTER(u), sz, C.POINTER(d)]),
            "fmi2GetInteger": (i, [p, C.POINTER(u), sz, C.POINTER(i)]),
            "fmi2SetInteger": (i, [p, C.POINTER(u), sz, C.POINTER(i)]),
            "fmi2GetBoolean": (i, [p, C.POINTER(u), sz, C.POINTER(i)]),
            "fmi2SetBoolean": (i, [p, C.POINTER(u), sz, C.POINTER(i)]),
            "fmi2GetString": (i, [p, C.POINTER(u), sz, C.POINTER(C.c_char_p)]),
            "fmi2SetString": (i, [p, C.POINTER(u), sz, C.POINTER(C.c_char_p)]),
            "fmi2SetDebugLogging": (i, [p, i, sz, C.POINTER(C.c_char_p)]),
            "fmi2GetFMUstate": (i, [p, C.POINTER(p)]),
            "fmi2SetFMUstate": (i, [p, p]),
            "fmi2FreeFMUstate": (i, [p, C.POINTER(p)]),
            "fmi2SerializedFMUstateSize": (i, [p, p, C.POINTER(sz)]),
            "fmi2SerializeFMUstate": (i, [p, p, C.c_char_p, sz]),
            "fmi2DeSerializeFMUstate": (i, [p, C.c_char_p, sz, C.POINTER(p)]),
            "fmi2GetDirectionalDerivative": (i, [p, p, sz, p, sz, p, p]),
            "fmi2SetRealInputDerivatives": (i, [p, p, sz, p, p]),
            "fmi2GetRealOutputDerivatives": (i, [p, p, sz, p, p]),
            "fmi2CancelStep": (i, [p]),
            "fmi2GetStatus": (i, [p, i, C.POINTER(i)]),
            "fmi2GetRealStatus": (i, [p, i, C.POINTER(d)]),
            "fmi2GetIntegerStatus": (i, [p, i, C.POINTER(i)]),
            "fmi2GetBooleanStatus": (i, [p, i, C.POINTER(i)]),
            "fmi2GetStringStatus": (i, [p, i, C.POINTER(C.c_char_p)]),
            "fmi2GetTypesPlatform": (C.c_char_p, []),
            "fmi2GetVersion": (C.c_char_p, []),
        }
        for name, (res, args) in sig.items():
            f = getattr(L, name)
            f.restype, f.argtypes = res, args

    def vr(self, name):
        return int(self.vars[name].get("valueReference"))

    def resource_uri(self):
        return (self.dir / "resources").as_uri()

    def instantiate(self, name="inst", guid=None, fmu_type=CS, logging_on=0):
        return self.lib.fmi2Instantiate(name.encode() if name is not None else None, fmu_type,
                                        (guid or self.guid).encode(), self.resource_uri().encode(),
                                        C.byref(self.callbacks), 0, logging_on)

    def messages(self, status=None):
        return [m for (_, s, _, m) in self.log if status is None or s == status]

    # typed helpers -------------------------------------------------------------------
    def set_real(self, c, names, values):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        return self.lib.fmi2SetReal(c, vrs, n, (C.c_double * n)(*values))

    def get_real(self, c, names):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        out = (C.c_double * n)()
        st = self.lib.fmi2GetReal(c, vrs, n, out)
        return st, list(out)

    def set_integer(self, c, names, values):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        return self.lib.fmi2SetInteger(c, vrs, n, (C.c_int * n)(*values))

    def set_boolean(self, c, names, values):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        return self.lib.fmi2SetBoolean(c, vrs, n, (C.c_int * n)(*[int(v) for v in values]))

    def set_string(self, c, names, values):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        return self.lib.fmi2SetString(c, vrs, n, (C.c_char_p * n)(*[v.encode() for v in values]))

    def get_string(self, c, names):
        n = len(names)
        vrs = (C.c_uint * n)(*[self.vr(x) for x in names])
        out = (C.c_char_p * n)()
        st = self.lib.fmi2GetString(c, vrs, n, out)
        return st, [x.decode() for x in out]

    def enter_init(self, c, start=0.0, stop=None, params=None, strings=None):
        """SetupExperiment, EnterInitializationMode and the given Real / String parameters."""
        assert self.lib.fmi2SetupExperiment(c, 0, 0.0, start, int(stop is not None), stop or 0.0) == OK
        assert self.lib.fmi2EnterInitializationMode(c) == OK
        if params:
            assert self.set_real(c, list(params), list(params.values())) == OK
        if strings:
            assert self.set_string(c, list(strings), list(strings.values())) == OK

    def init(self, c, start=0.0, stop=None, params=None):
        self.enter_init(c, start, stop, params)
        assert self.lib.fmi2ExitInitializationMode(c) == OK

    def get_state(self, c):
        s = C.c_void_p()
        assert self.lib.fmi2GetFMUstate(c, C.byref(s)) == OK
        return s

    def serialize(self, c, s):
        size = C.c_size_t()
        assert self.lib.fmi2SerializedFMUstateSize(c, s, C.byref(size)) == OK
        buf = C.create_string_buffer(size.value)
        assert self.lib.fmi2SerializeFMUstate(c, s, buf, size.value) == OK
        return buf.raw

    def deserialize(self, c, data):
        s = C.c_void_p()
        st = self.lib.fmi2DeSerializeFMUstate(c, data, len(data), C.byref(s))
        return st, s

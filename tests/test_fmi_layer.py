"""The FMI 2.0 export layer, through its test model FirstOrderLag: validation, statuses and
log lines for bad calls, independence of instances, FMU states, leaks."""
import ctypes as C
import math
import shutil
import subprocess
import textwrap

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from fmi2raw import DISCARD, ERROR, FATAL, OK, Fmu


@pytest.fixture
def fmu(lag_fmu):
    return Fmu(lag_fmu)


def test_lag_fmu_passes_fmpy_validation(lag_fmu):
    assert validate_fmu(str(lag_fmu)) == []


def test_fmpy_simulate_matches_the_analytic_solution(lag_fmu):
    inp = np.array([(0.0, 2.0), (10.0, 2.0)], dtype=[("time", float), ("u", float)])
    r = simulate_fmu(str(lag_fmu), start_time=0.0, stop_time=1.0, output_interval=0.01, input=inp,
                     start_values={"T": 0.2, "y0": 0.5}, output=["y", "e"])
    exact = 2.0 + (0.5 - 2.0) * np.exp(-r["time"] / 0.2)
    assert np.max(np.abs(r["y"] - exact)) < 1e-12
    assert np.max(np.abs(r["e"] - (2.0 - r["y"]))) < 1e-12


def test_types_platform_and_version(fmu):
    assert fmu.lib.fmi2GetTypesPlatform() == b"default"
    assert fmu.lib.fmi2GetVersion() == b"2.0"


def test_instantiate_refuses_wrong_guid_type_and_name(fmu):
    assert not fmu.instantiate(guid="{00000000-0000-0000-0000-000000000000}")
    assert any("wrong GUID" in m for m in fmu.messages(ERROR))
    assert not fmu.instantiate(fmu_type=0)
    assert any("co-simulation only" in m for m in fmu.messages(ERROR))
    assert not fmu.instantiate(name="")
    assert any("instanceName" in m for m in fmu.messages(ERROR))
    assert not fmu.lib.fmi2Instantiate(b"x", 1, fmu.guid.encode(), None, None, 0, 0)  # no callbacks
    c = fmu.instantiate(name="good")
    assert c
    fmu.lib.fmi2FreeInstance(c)


def test_illegal_call_sequences_give_error_and_a_log_line(fmu):
    c = fmu.instantiate("seq")
    assert fmu.lib.fmi2DoStep(c, 0.0, 0.1, 1) == ERROR
    assert fmu.log[-1][0] == "seq"  # the instance name on every log call
    assert "fmi2DoStep: illegal call sequence" in fmu.log[-1][3]
    # after an error only Terminate/Reset/FreeInstance are accepted
    assert fmu.get_real(c, ["y"])[0] == ERROR
    assert "illegal call sequence" in fmu.messages(ERROR)[-1]
    assert fmu.lib.fmi2Reset(c) == OK
    assert fmu.lib.fmi2ExitInitializationMode(c) == ERROR
    assert "fmi2ExitInitializationMode: illegal call sequence" in fmu.messages(ERROR)[-1]
    assert fmu.lib.fmi2Reset(c) == OK
    fmu.init(c, stop=1.0)
    assert fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == ERROR
    fmu.lib.fmi2Reset(c)
    fmu.init(c, stop=1.0)
    # a fixed parameter cannot be set after initialization, a tunable one can
    assert fmu.set_real(c, ["T"], [1.0]) == ERROR
    assert "variable 'T' cannot be set" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c, stop=1.0)
    assert fmu.set_real(c, ["k"], [3.0]) == OK
    assert fmu.set_real(c, ["y"], [1.0]) == ERROR
    assert "'y' cannot be set: it is an output" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c, stop=1.0)
    # step checks: time mismatch, non-positive step, stop time
    assert fmu.lib.fmi2DoStep(c, 0.5, 0.1, 1) == ERROR
    assert "does not match the instance time" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c, stop=1.0)
    assert fmu.lib.fmi2DoStep(c, 0.0, 0.0, 1) == ERROR
    assert "communicationStepSize must be > 0" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c, stop=1.0)
    assert fmu.lib.fmi2DoStep(c, 0.0, 1.5, 1) == ERROR
    assert "passes the stop time" in fmu.messages(ERROR)[-1]
    assert fmu.lib.fmi2Terminate(c) == OK
    fmu.lib.fmi2FreeInstance(c)


def test_null_arguments_unknown_references_and_wrong_types(fmu):
    assert fmu.lib.fmi2DoStep(None, 0.0, 0.1, 1) == ERROR
    assert fmu.lib.fmi2GetReal(None, None, 0, None) == ERROR
    fmu.lib.fmi2FreeInstance(None)  # harmless
    c = fmu.instantiate("nulls")
    fmu.init(c)
    out = (C.c_double * 1)()
    assert fmu.lib.fmi2GetReal(c, None, 1, out) == ERROR
    assert "argument 'vr' is NULL" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c)
    vr = (C.c_uint * 1)(fmu.vr("y"))
    assert fmu.lib.fmi2GetReal(c, vr, 1, None) == ERROR
    assert "argument 'value' is NULL" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c)
    assert fmu.lib.fmi2GetReal(c, (C.c_uint * 1)(999), 1, out) == ERROR
    assert "unknown value reference 999" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c)
    assert fmu.lib.fmi2GetReal(c, (C.c_uint * 1)(fmu.vr("steps")), 1, out) == ERROR
    assert "('steps') is a Integer, not a Real" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    assert fmu.lib.fmi2SetString(c, (C.c_uint * 1)(fmu.vr("label")), 1, (C.c_char_p * 1)(None)) == ERROR
    assert "value 0 is NULL" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    assert fmu.lib.fmi2GetFMUstate(c, None) == ERROR
    fmu.lib.fmi2Reset(c)
    assert fmu.lib.fmi2SetFMUstate(c, None) == ERROR
    assert "FMUstate is NULL" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2FreeInstance(c)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_inputs_are_refused_naming_the_variable(fmu, bad):
    c = fmu.instantiate("nan")
    fmu.init(c)
    assert fmu.set_real(c, ["u"], [bad]) == ERROR
    assert "for 'u' is not finite" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2FreeInstance(c)


def test_invalid_parameters_are_refused(fmu):
    c = fmu.instantiate("params")
    assert fmu.set_real(c, ["T"], [-1.0]) == ERROR
    assert "for 'T' is outside [0, 1000000]" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    assert fmu.lib.fmi2EnterInitializationMode(c) == OK
    assert fmu.set_real(c, ["T"], [0.0]) == OK
    assert fmu.lib.fmi2ExitInitializationMode(c) == ERROR
    assert "parameter 'T' must be > 0" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2FreeInstance(c)


def test_strings_booleans_integers_round_trip(fmu):
    c = fmu.instantiate("types")
    assert fmu.set_string(c, ["label"], ["hello lag"]) == OK
    fmu.init(c)
    assert fmu.get_string(c, ["label"]) == (OK, ["hello lag"])
    assert fmu.lib.fmi2DoStep(c, 0.0, 0.1, 1) == OK
    out = (C.c_int * 1)()
    assert fmu.lib.fmi2GetInteger(c, (C.c_uint * 1)(fmu.vr("steps")), 1, out) == OK
    assert out[0] == 1
    fmu.lib.fmi2FreeInstance(c)


def test_debug_logging_categories(fmu):
    c = fmu.instantiate("dbg", logging_on=0)
    n_info = len(fmu.messages(OK))
    fmu.init(c)
    assert len(fmu.messages(OK)) == n_info  # info is off
    fmu.lib.fmi2Reset(c)
    cats = (C.c_char_p * 1)(b"logEvents")
    assert fmu.lib.fmi2SetDebugLogging(c, 1, 1, cats) == OK
    fmu.init(c)
    assert any("initialized 'lag'" in m for m in fmu.messages(OK))
    bad = (C.c_char_p * 1)(b"logNoSuchThing")
    assert fmu.lib.fmi2SetDebugLogging(c, 1, 1, bad) == ERROR
    assert "unknown log category 'logNoSuchThing'" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2FreeInstance(c)


def test_unsupported_functions_say_so(fmu):
    c = fmu.instantiate("unsup")
    fmu.init(c)
    assert fmu.lib.fmi2GetDirectionalDerivative(c, None, 0, None, 0, None, None) == ERROR
    assert "not supported" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    fmu.init(c)
    assert fmu.lib.fmi2CancelStep(c) == ERROR
    fmu.lib.fmi2Reset(c)
    fmu.init(c)
    st = C.c_int()
    assert fmu.lib.fmi2GetStatus(c, 0, C.byref(st)) == DISCARD
    t = C.c_double()
    assert fmu.lib.fmi2DoStep(c, 0.0, 0.25, 1) == OK
    assert fmu.lib.fmi2GetRealStatus(c, 2, C.byref(t)) == OK and t.value == 0.25
    fmu.lib.fmi2FreeInstance(c)


def test_a_panic_inside_a_step_becomes_fatal_not_a_crash(fmu):
    c = fmu.instantiate("boom")
    fmu.init(c)
    assert fmu.set_boolean(c, ["testPanicOnStep"], [True]) == OK
    assert fmu.lib.fmi2DoStep(c, 0.0, 0.1, 1) == FATAL
    assert "internal error: test hook" in fmu.log[-1][3] and fmu.log[-1][1] == FATAL
    assert fmu.lib.fmi2Reset(c) == ERROR  # only FreeInstance remains
    fmu.lib.fmi2FreeInstance(c)


def run(fmu, c, steps, t0=0.0, h=0.01, u=lambda t: math.sin(3 * t)):
    ys = []
    for k in range(steps):
        t = t0 + k * h
        assert fmu.set_real(c, ["u"], [u(t)]) == OK
        assert fmu.lib.fmi2DoStep(c, t, h, 1) == OK
        ys.append(fmu.get_real(c, ["y", "e"])[1])
    return ys


def test_two_instances_interleaved_equal_separate_runs(fmu):
    a, b = fmu.instantiate("a"), fmu.instantiate("b")
    fmu.init(a, params={"T": 0.1})
    fmu.init(b, params={"T": 0.7, "y0": 1.0})
    ya, yb = [], []
    for k in range(100):
        ya += run(fmu, a, 1, t0=k * 0.01)
        yb += run(fmu, b, 1, t0=k * 0.01, u=lambda t: math.cos(t))
    sa, sb = fmu.instantiate("sa"), fmu.instantiate("sb")
    fmu.init(sa, params={"T": 0.1})
    fmu.init(sb, params={"T": 0.7, "y0": 1.0})
    assert ya == run(fmu, sa, 100)
    assert yb == run(fmu, sb, 100, u=lambda t: math.cos(t))
    assert {n for (n, *_ ) in fmu.log} <= {"a", "b", "sa", "sb"}
    for c in (a, b, sa, sb):
        fmu.lib.fmi2FreeInstance(c)


def test_fmu_state_rollback_is_bit_identical(fmu):
    c = fmu.instantiate("state")
    fmu.init(c, params={"T": 0.3})
    run(fmu, c, 10)
    s = fmu.get_state(c)
    first = run(fmu, c, 20, t0=0.1)
    assert fmu.lib.fmi2SetFMUstate(c, s) == OK
    again = run(fmu, c, 20, t0=0.1)
    assert first == again
    # serialize -> deserialize -> set: the same continuation
    data = fmu.serialize(c, s)
    st, s2 = fmu.deserialize(c, data)
    assert st == OK
    assert fmu.lib.fmi2SetFMUstate(c, s2) == OK
    assert run(fmu, c, 20, t0=0.1) == first
    # reuse of an existing state object by GetFMUstate
    assert fmu.lib.fmi2GetFMUstate(c, C.byref(s)) == OK
    for p in (s, s2):
        assert fmu.lib.fmi2FreeFMUstate(c, C.byref(p)) == OK
        assert not p.value
    fmu.lib.fmi2FreeInstance(c)


def test_corrupt_and_wrong_version_states_are_refused(fmu):
    c = fmu.instantiate("corrupt")
    fmu.init(c)
    s = fmu.get_state(c)
    data = bytearray(fmu.serialize(c, s))
    flipped = bytearray(data)
    flipped[-20] ^= 0xFF
    assert fmu.deserialize(c, bytes(flipped))[0] == ERROR
    assert "checksum" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    wrong = bytearray(data)
    wrong[8:12] = (99).to_bytes(4, "little")
    assert fmu.deserialize(c, bytes(wrong))[0] == ERROR
    assert "version 99" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    assert fmu.deserialize(c, bytes(data[:30]))[0] == ERROR
    assert "truncated" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2Reset(c)
    assert fmu.deserialize(c, b"not a state at all")[0] == ERROR
    fmu.lib.fmi2FreeFMUstate(c, C.byref(s))
    fmu.lib.fmi2FreeInstance(c)


CYCLES_C = textwrap.dedent(r"""
    #include <dlfcn.h>
    #include <stdio.h>
    #include <stdlib.h>
    #include <stdarg.h>
    typedef void (*logger_t)(void*, const char*, int, const char*, const char*, ...);
    typedef struct { logger_t logger; void *a, *f, *s, *env; } cb_t;
    static void logger(void *e, const char *n, int s, const char *c, const char *fmt, ...) {
        (void)e; (void)n; (void)s; (void)c; (void)fmt;
    }
    int main(int argc, char **argv) {
        void *h = dlopen(argv[1], RTLD_NOW); if (!h) { fprintf(stderr, "%s\n", dlerror()); return 2; }
        void *(*inst)(const char*, int, const char*, const char*, const cb_t*, int, int) = dlsym(h, "fmi2Instantiate");
        void (*freei)(void*) = dlsym(h, "fmi2FreeInstance");
        int (*setup)(void*, int, double, double, int, double) = dlsym(h, "fmi2SetupExperiment");
        int (*enter)(void*) = dlsym(h, "fmi2EnterInitializationMode");
        int (*exitm)(void*) = dlsym(h, "fmi2ExitInitializationMode");
        int (*step)(void*, double, double, int) = dlsym(h, "fmi2DoStep");
        int (*gets)(void*, void**) = dlsym(h, "fmi2GetFMUstate");
        int (*frees)(void*, void**) = dlsym(h, "fmi2FreeFMUstate");
        cb_t cb = { logger, 0, 0, 0, 0 };
        for (int i = 0; i < 1000; i++) {
            void *c = inst("cycle", 1, argv[2], "file:///nonexistent/resources", &cb, 0, i % 2);
            if (!c) return 3;
            setup(c, 0, 0, 0, 0, 0); enter(c); exitm(c); step(c, 0.0, 0.01, 1);
            void *s = 0; gets(c, &s); frees(c, &s);
            if (i % 3 == 0) step(c, 5.0, 0.01, 1); /* an error path with a log line */
            freei(c);
        }
        /* no dlclose: the library's one-time statics (its model description) stay reachable */
        return 0;
    }
""")


def test_1000_instantiate_free_cycles_leak_nothing(fmu, tmp_path):
    if not shutil.which("valgrind") or not shutil.which("gcc"):
        pytest.skip("needs valgrind and gcc")
    src = tmp_path / "cycles.c"
    src.write_text(CYCLES_C)
    exe = tmp_path / "cycles"
    subprocess.run(["gcc", "-O1", "-o", str(exe), str(src), "-ldl"], check=True)
    lib = fmu.dir / "binaries/linux64" / f"{fmu.identifier}.so"
    r = subprocess.run(["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
                        "--error-exitcode=9", str(exe), str(lib), fmu.guid], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "definitely lost: 0 bytes" in r.stderr or "no leaks are possible" in r.stderr, r.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in r.stderr, r.stderr[-2000:]


def test_1000_cycles_do_not_grow_the_resident_set(fmu):
    def rss():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096

    def cycles(n):
        for _ in range(n):
            c = fmu.instantiate("rss")
            fmu.init(c)
            s = fmu.get_state(c)
            fmu.serialize(c, s)
            fmu.lib.fmi2FreeFMUstate(c, C.byref(s))
            fmu.lib.fmi2FreeInstance(c)

    cycles(200)  # warm up allocator and caches
    before = rss()
    cycles(1000)
    assert rss() - before < 512 * 1024

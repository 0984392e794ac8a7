/* A minimal FMI 2.0 co-simulation master in C, for one closed loop of two FMUs, built twice
 * from this one source: with gcc for Linux (dlopen, the FMUs' binaries/linux64/<id>.so) and
 * with MinGW-w64 for Windows (LoadLibrary, binaries/win64/<id>.dll, run here under wine).
 * Only the FMI 2.0 C API (the standard headers in fmi2/) and the platform's loader.
 *
 * Everything model-specific comes from a plain-text configuration that the test driver
 * (tests/wine/test_wine.py) writes from the FMUs' modelDescription.xml, one item per line:
 *
 *   h <communication step>          steps <count>
 *   log <path>                      out <path>
 *   fmu <instance name>             (starts the next FMU; its index is its order, from 0)
 *   library <path>                  guid <guid>          resources <fmuResourceLocation>
 *   connect <from fmu> <vr> <to fmu> <vr>   (a Real output to a Real input: by name in the driver)
 *   record <fmu> <r|i|b> <vr>               (an output written at every communication point)
 *
 * Paths and URIs run to the end of their line (spaces allowed). The loop, at t_k = k h
 * (k = 0 .. steps): set every connection's input from its output, in the order given (the
 * driver lists the plant's outputs to the controller first, then the controller's commands
 * to the plant: direct feedthrough), record every output, then fmi2DoStep on every FMU in
 * index order. The record file is binary: for each communication point, every recorded
 * value as a double, in the order given. Every logger call goes to the log file, one line
 * per message: "<instance> <status> <category> <message>". Exit status: 0 when every call
 * returned fmi2OK or fmi2Warning; 3 (with the failing call on stderr) when one did not or a
 * library could not be loaded; 2 for a bad configuration. */

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE lib_t;
static lib_t lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_t lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static const char *lib_error(void) {
    static char buf[64];
    snprintf(buf, sizeof buf, "Windows error %lu", (unsigned long)GetLastError());
    return buf;
}
#else
#include <dlfcn.h>
typedef void *lib_t;
static lib_t lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_t lib, const char *name) { return dlsym(lib, name); }
static const char *lib_error(void) { return dlerror(); }
#endif

#define MAX_FMUS 4
#define MAX_LINKS 512
#define MAX_RECORDS 1024
#define TOKEN 4096

typedef struct {
    char name[TOKEN], library[TOKEN], guid[TOKEN], resources[TOKEN];
    lib_t lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

typedef struct { int from; fmi2ValueReference from_vr; int to; fmi2ValueReference to_vr; } Link;
typedef struct { int fmu; char type; fmi2ValueReference vr; } Record;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Link links[MAX_LINKS];
static int n_links;
static Record records[MAX_RECORDS];
static int n_records;
static FILE *log_file;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char buf[8192];
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    if (log_file) {
        fprintf(log_file, "%s %d %s %s\n", instance ? instance : "?", (int)status, category ? category : "?", buf);
        fflush(log_file);
    }
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void fail(const char *what, const Fmu *f, double t, int status) {
    fprintf(stderr, "master: %s: %s returned status %d at t = %.17g\n", f ? f->name : "?", what, status, t);
    if (log_file) fclose(log_file);
    exit(3);
}

#define CHECK(call, what, f, t)                                  \
    do {                                                         \
        fmi2Status s_ = (call);                                  \
        if (s_ != fmi2OK && s_ != fmi2Warning) fail(what, f, t, (int)s_); \
    } while (0)

static void *need(Fmu *f, const char *name) {
    void *p = lib_sym(f->lib, name);
    if (!p) {
        fprintf(stderr, "master: %s: %s has no symbol %s\n", f->name, f->library, name);
        exit(3);
    }
    return p;
}

static void load(Fmu *f) {
    f->lib = lib_open(f->library);
    if (!f->lib) {
        fprintf(stderr, "master: cannot load %s: %s\n", f->library, lib_error());
        exit(3);
    }
    f->instantiate = (fmi2InstantiateTYPE *)need(f, "fmi2Instantiate");
    f->setup_experiment = (fmi2SetupExperimentTYPE *)need(f, "fmi2SetupExperiment");
    f->enter_initialization_mode = (fmi2EnterInitializationModeTYPE *)need(f, "fmi2EnterInitializationMode");
    f->exit_initialization_mode = (fmi2ExitInitializationModeTYPE *)need(f, "fmi2ExitInitializationMode");
    f->get_real = (fmi2GetRealTYPE *)need(f, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE *)need(f, "fmi2SetReal");
    f->get_integer = (fmi2GetIntegerTYPE *)need(f, "fmi2GetInteger");
    f->get_boolean = (fmi2GetBooleanTYPE *)need(f, "fmi2GetBoolean");
    f->do_step = (fmi2DoStepTYPE *)need(f, "fmi2DoStep");
    f->terminate = (fmi2TerminateTYPE *)need(f, "fmi2Terminate");
    f->free_instance = (fmi2FreeInstanceTYPE *)need(f, "fmi2FreeInstance");
}

static int index_ok(int i) { return i >= 0 && i < n_fmus; }

int main(int argc, char **argv) {
    double h = 0.0;
    long steps = -1;
    char line[TOKEN], log_path[TOKEN] = "", out_path[TOKEN] = "", key[64];
    FILE *cfg, *out;
    if (argc != 2) {
        fprintf(stderr, "usage: master <configuration>\n");
        return 2;
    }
    cfg = fopen(argv[1], "r");
    if (!cfg) {
        fprintf(stderr, "master: cannot open %s\n", argv[1]);
        return 2;
    }
    while (fgets(line, sizeof line, cfg)) {
        char *value;
        int ok = 1;
        Fmu *f = n_fmus ? &fmus[n_fmus - 1] : NULL;
        line[strcspn(line, "\r\n")] = 0;
        if (sscanf(line, "%63s", key) != 1) continue;
        value = line + strspn(line, " ") + strlen(key);
        while (*value == ' ') value++;
        if (!strcmp(key, "h")) ok = sscanf(value, "%lf", &h) == 1;
        else if (!strcmp(key, "steps")) ok = sscanf(value, "%ld", &steps) == 1;
        else if (!strcmp(key, "log")) strcpy(log_path, value);
        else if (!strcmp(key, "out")) strcpy(out_path, value);
        else if (!strcmp(key, "fmu")) {
            ok = n_fmus < MAX_FMUS && *value;
            if (ok) strcpy(fmus[n_fmus++].name, value);
        } else if (!strcmp(key, "library") && f) strcpy(f->library, value);
        else if (!strcmp(key, "guid") && f) strcpy(f->guid, value);
        else if (!strcmp(key, "resources") && f) strcpy(f->resources, value);
        else if (!strcmp(key, "connect")) {
            Link *l = &links[n_links];
            ok = n_links < MAX_LINKS && sscanf(value, "%d %u %d %u", &l->from, &l->from_vr, &l->to, &l->to_vr) == 4 &&
                 index_ok(l->from) && index_ok(l->to);
            n_links++;
        } else if (!strcmp(key, "record")) {
            Record *r = &records[n_records];
            ok = n_records < MAX_RECORDS && sscanf(value, "%d %c %u", &r->fmu, &r->type, &r->vr) == 3 && index_ok(r->fmu) &&
                 (r->type == 'r' || r->type == 'i' || r->type == 'b');
            n_records++;
        } else ok = 0;
        if (!ok) {
            fprintf(stderr, "master: bad configuration line '%s'\n", line);
            return 2;
        }
    }
    fclose(cfg);
    if (!(h > 0.0) || steps < 0 || !n_fmus || !*log_path || !*out_path) {
        fprintf(stderr, "master: the configuration needs h > 0, steps >= 0, fmu, log and out\n");
        return 2;
    }
    for (int i = 0; i < n_fmus; i++) {
        if (!*fmus[i].library || !*fmus[i].guid) {
            fprintf(stderr, "master: fmu %s needs a library and a guid\n", fmus[i].name);
            return 2;
        }
    }
    log_file = fopen(log_path, "w");
    out = fopen(out_path, "wb");
    if (!log_file || !out) {
        fprintf(stderr, "master: cannot write %s or %s\n", log_path, out_path);
        return 2;
    }

    for (int i = 0; i < n_fmus; i++) {
        Fmu *f = &fmus[i];
        load(f);
        f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, f->resources, &callbacks, fmi2False, fmi2True);
        if (!f->c) fail("fmi2Instantiate", f, 0.0, (int)fmi2Error);
        CHECK(f->setup_experiment(f->c, fmi2False, 0.0, 0.0, fmi2True, (double)steps * h), "fmi2SetupExperiment", f, 0.0);
        CHECK(f->enter_initialization_mode(f->c), "fmi2EnterInitializationMode", f, 0.0);
        CHECK(f->exit_initialization_mode(f->c), "fmi2ExitInitializationMode", f, 0.0);
    }

    for (long k = 0; k <= steps; k++) {
        double t = (double)k * h;
        for (int j = 0; j < n_links; j++) {
            const Link *l = &links[j];
            fmi2Real v;
            CHECK(fmus[l->from].get_real(fmus[l->from].c, &l->from_vr, 1, &v), "fmi2GetReal", &fmus[l->from], t);
            CHECK(fmus[l->to].set_real(fmus[l->to].c, &l->to_vr, 1, &v), "fmi2SetReal", &fmus[l->to], t);
        }
        for (int j = 0; j < n_records; j++) {
            const Record *r = &records[j];
            Fmu *f = &fmus[r->fmu];
            double v;
            if (r->type == 'r') {
                CHECK(f->get_real(f->c, &r->vr, 1, &v), "fmi2GetReal", f, t);
            } else if (r->type == 'i') {
                fmi2Integer x;
                CHECK(f->get_integer(f->c, &r->vr, 1, &x), "fmi2GetInteger", f, t);
                v = (double)x;
            } else {
                fmi2Boolean x;
                CHECK(f->get_boolean(f->c, &r->vr, 1, &x), "fmi2GetBoolean", f, t);
                v = (double)x;
            }
            fwrite(&v, sizeof v, 1, out);
        }
        if (k == steps) break;
        for (int i = 0; i < n_fmus; i++) CHECK(fmus[i].do_step(fmus[i].c, t, h, fmi2True), "fmi2DoStep", &fmus[i], t);
    }
    for (int i = 0; i < n_fmus; i++) {
        CHECK(fmus[i].terminate(fmus[i].c), "fmi2Terminate", &fmus[i], (double)steps * h);
        fmus[i].free_instance(fmus[i].c);
    }
    fclose(out);
    fclose(log_file);
    return 0;
}

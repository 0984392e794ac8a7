/* Writes the model description an FMU library generates about itself (the project's
 * `fmuExportModelDescription`, what tools/packager asks the linux64 library for) to a file,
 * so that the test can compare the win64 DLL's, run under wine, with the packaged one.
 * Usage: describe <library> <generationDateAndTime> <output file> [<library> <date> <output> ...]
 * (several libraries in one run: one wine start-up for all). */

#include <stdio.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define OPEN(p) ((void *)LoadLibraryA(p))
#define SYM(l, n) ((void *)GetProcAddress((HMODULE)(l), n))
#else
#include <dlfcn.h>
#define OPEN(p) dlopen(p, RTLD_NOW | RTLD_LOCAL)
#define SYM(l, n) dlsym(l, n)
#endif

typedef char *describe_t(const char *date);
typedef void free_t(char *s);

static int describe_one(const char *library, const char *date, const char *output) {
    void *lib;
    describe_t *describe;
    free_t *release;
    char *xml;
    FILE *out;
    size_t n;
    lib = OPEN(library);
    if (!lib) {
        fprintf(stderr, "describe: cannot load %s\n", library);
        return 3;
    }
    describe = (describe_t *)SYM(lib, "fmuExportModelDescription");
    release = (free_t *)SYM(lib, "fmuExportFreeString");
    if (!describe || !release) {
        fprintf(stderr, "describe: %s lacks fmuExportModelDescription or fmuExportFreeString\n", library);
        return 3;
    }
    xml = describe(date);
    if (!xml) {
        fprintf(stderr, "describe: %s returned no model description\n", library);
        return 3;
    }
    n = strlen(xml);
    out = fopen(output, "wb");
    if (!out || fwrite(xml, 1, n, out) != n || fclose(out) != 0) {
        fprintf(stderr, "describe: cannot write %s\n", output);
        return 3;
    }
    release(xml);
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 4 || (argc - 1) % 3 != 0) {
        fprintf(stderr, "usage: describe <library> <date> <output> [<library> <date> <output> ...]\n");
        return 2;
    }
    for (int i = 1; i < argc; i += 3) {
        int s = describe_one(argv[i], argv[i + 1], argv[i + 2]);
        if (s) return s;
    }
    return 0;
}

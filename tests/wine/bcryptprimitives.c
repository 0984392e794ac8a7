/* Test-only stand-in for bcryptprimitives.dll, which wine 8 (Debian 12) lacks and Windows 10
 * and later ship: Rust's std takes its random bytes (HashMap keys) from its ProcessPrng.
 * This forwards to advapi32's SystemFunction036 (RtlGenRandom), which wine has. Built by
 * tests/wine/test_wine.py next to the master executable, so the loader finds it there; it is
 * never shipped in an FMU (the FMUs need Windows 10 or later, where the real one exists). */

#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG n = length > 0x7fffffffu ? 0x7fffffffu : (ULONG)length;
        if (!SystemFunction036(data, n)) return FALSE;
        data += n;
        length -= n;
    }
    return TRUE;
}

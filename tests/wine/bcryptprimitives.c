/* Test-only stand-in for Windows 10's bcryptprimitives.dll, which Wine 8.0 (Debian 12)
 * lacks. Rust's standard library on Windows imports ProcessPrng from it (for the random
 * keys of HashMap), so neither the cross-built master nor the FMU DLLs load under that
 * Wine without it. ProcessPrng fills the buffer from the system RNG and always succeeds,
 * as documented by Microsoft; here it is filled from BCryptGenRandom (bcrypt.dll, which
 * Wine has). tools/wine-prefix.sh builds it with zig and puts it into the test prefix's
 * system32. It never goes into an FMU. */
#include <windows.h>
#include <bcrypt.h>

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
    while (len > 0) {
        ULONG chunk = len > 0x40000000 ? 0x40000000 : (ULONG)len;
        if (!BCRYPT_SUCCESS(BCryptGenRandom(NULL, data, chunk, BCRYPT_USE_SYSTEM_PREFERRED_RNG))) {
            return FALSE;
        }
        data += chunk;
        len -= chunk;
    }
    return TRUE;
}

/* Probe for __lsan_default_options in host/core/clctx.c: GCC 12's LeakSanitizer
 * crashes at exit ("Tracer caught signal 11") when a dlopen'ed module's
 * dynamic TLS block sits at page offset 16, and with intercept_tls_get_addr=0
 * it still finds a pointer held only in that block. PoCL's compiler has such
 * a module (libclang-cpp.so.15: 8 bytes of TLS, clang's BottomOfStack), so
 * whether a test crashed depended on the heap layout, hence on the CPU.
 *
 * glibc mallocs the block (8 bytes here: ASan's 32-byte size class, whose
 * chunks start on every page boundary, the user pointer 16 bytes in); LSan
 * then reads ASan's chunk header below it as a glibc 2.19 {size, start}
 * header and scans that range. The probe steers the block to offset 16.
 *   cc -shared -fPIC -O2 -DMODULE -o /tmp/libdtls.so dtls-page-offset.c &&
 *   cc -fsanitize=address -g -o /tmp/dtls dtls-page-offset.c -ldl &&
 *   /tmp/dtls keep       # crashes: LeakSanitizer has encountered a fatal error
 *   LSAN_OPTIONS=intercept_tls_get_addr=0 /tmp/dtls keep   # exit 0, no leak
 *   LSAN_OPTIONS=intercept_tls_get_addr=0 /tmp/dtls drop   # 123 bytes leaked */
#ifdef MODULE
#include <stdlib.h>
__thread void *slot; /* dynamic TLS: global-dynamic model in a -fPIC module */
void dt_plant(int drop) { slot = drop ? NULL : malloc(123); }
void *dt_tls_addr(void) { return &slot; }
#else
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void *filler[100000];

/* Overwrites the dead stack so no stale copy of the planted pointer is left. */
__attribute__((noinline)) static void scrub(void)
{
    volatile char buf[65536];
    memset((char *)buf, 0, sizeof buf);
}

int main(int argc, char **argv)
{
    const char *lib = getenv("DTLS_MODULE") ? getenv("DTLS_MODULE") : "/tmp/libdtls.so";
    void *h = dlopen(lib, RTLD_NOW);
    if (!h) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    void (*plant)(int) = (void (*)(int))dlsym(h, "dt_plant");
    void *(*tls_addr)(void) = (void *(*)(void))dlsym(h, "dt_tls_addr");
    /* Take 8-byte blocks until the last chunk of a page is handed out: the
     * next one, glibc's TLS block, starts a page. */
    for (int i = 0; i < 100000; i++) {
        filler[i] = malloc(8);
        if (((uintptr_t)filler[i] & 4095) == 4096 - 16) break;
    }
    void *tls = tls_addr(); /* first access: ld.so mallocs the block */
    fprintf(stderr, "dynamic TLS block at %p, page offset %lu\n", tls, (unsigned long)((uintptr_t)tls & 4095));
    plant(0);
    if (argc > 1 && !strcmp(argv[1], "drop")) plant(1); /* a real leak */
    scrub();
    return 0;
}
#endif

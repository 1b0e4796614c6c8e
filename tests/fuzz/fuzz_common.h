/* fuzz_common.h - the reader contract every libFuzzer target in tests/fuzz/
 * asserts (docs/fuzzing.md): a call returns 0 or a negative TLBF_E* code;
 * on error err->code is that code and the message is non-empty,
 * NUL-terminated and names the source it was given. A broken contract
 * aborts with the reason on stderr, which libFuzzer reports as a crash and
 * saves the input for. */
#ifndef TLBF_FUZZ_COMMON_H
#define TLBF_FUZZ_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#endif

#include "tlbf_base.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FUZZ_REQUIRE(cond, ...)                                                                    \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "fuzz contract violated (%s:%d): ", __FILE__, __LINE__);               \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

/* The return-code and message contract of one call. `source` is the name the
 * input was given under (NULL: do not require it in the message). */
static inline void fuzz_check_result(const char *call, int rc, const tlbf_error *err,
                                     const char *source)
{
    FUZZ_REQUIRE(rc == TLBF_OK || (rc <= TLBF_EINVAL && rc >= TLBF_ETOLERANCE),
                 "%s returned %d, not 0 or a TLBF_E* code", call, rc);
    if (rc == TLBF_OK) return;
    FUZZ_REQUIRE(memchr(err->message, '\0', sizeof err->message) != NULL,
                 "%s: message not NUL-terminated", call);
    FUZZ_REQUIRE(err->message[0] != '\0', "%s failed with %d and an empty message", call, rc);
    FUZZ_REQUIRE(err->code == rc, "%s returned %d but err->code is %d (\"%s\")", call, rc,
                 err->code, err->message);
    FUZZ_REQUIRE(source == NULL || rc == TLBF_ENOMEM || strstr(err->message, source) != NULL,
                 "%s: message \"%s\" does not name the source \"%s\"", call, err->message, source);
}

/* The fuzzer's bytes as a NUL-terminated string (an embedded NUL ends the
 * text early, as it would for a file read by a C reader). Caller frees. */
static inline char *fuzz_text(const uint8_t *data, size_t size)
{
    char *s = malloc(size + 1);
    FUZZ_REQUIRE(s != NULL, "out of memory copying %zu bytes", size);
    memcpy(s, data, size);
    s[size] = '\0';
    return s;
}

/* Scratch files for readers that only take a path: `slot` 0 or 1 names the
 * file `name` in this process's folder (made once under $TMPDIR by mkdtemp,
 * removed at exit with its files). */
#define FUZZ_SCRATCH_SLOTS 2
static char fuzz_scratch_dir[512];
static char fuzz_scratch_paths[FUZZ_SCRATCH_SLOTS][600];

static void fuzz_scratch_cleanup(void)
{
    for (int i = 0; i < FUZZ_SCRATCH_SLOTS; ++i)
        if (fuzz_scratch_paths[i][0]) remove(fuzz_scratch_paths[i]);
    remove(fuzz_scratch_dir);
}

static inline const char *fuzz_scratch_path(int slot, const char *name)
{
    if (!fuzz_scratch_dir[0]) {
        const char *tmp = getenv("TMPDIR");
        snprintf(fuzz_scratch_dir, sizeof fuzz_scratch_dir, "%s/tlbf-fuzz-XXXXXX",
                 tmp && tmp[0] ? tmp : "/tmp");
        FUZZ_REQUIRE(mkdtemp(fuzz_scratch_dir) != NULL, "cannot make a folder %s",
                     fuzz_scratch_dir);
        atexit(fuzz_scratch_cleanup);
    }
    snprintf(fuzz_scratch_paths[slot], sizeof fuzz_scratch_paths[slot], "%s/%s", fuzz_scratch_dir,
             name);
    return fuzz_scratch_paths[slot];
}

/* Write the bytes to scratch file `slot` and return its path. */
static inline const char *fuzz_scratch_write(int slot, const char *name, const uint8_t *data,
                                             size_t size)
{
    const char *path = fuzz_scratch_path(slot, name);
    FILE *f = fopen(path, "wb");
    FUZZ_REQUIRE(f != NULL, "cannot write %s", path);
    FUZZ_REQUIRE(fwrite(data, 1, size, f) == size && fclose(f) == 0, "cannot write %s", path);
    return path;
}

/* Optional checks can be switched off by name for a run:
 * TLBF_FUZZ_SKIP=roundtrip,kkt (comma-separated; docs/fuzzing.md lists each
 * target's names). Every check is on by default. */
static inline int fuzz_check_enabled(const char *name)
{
    const char *skip = getenv("TLBF_FUZZ_SKIP");
    if (!skip) return 1;
    size_t n = strlen(name);
    for (const char *p = skip; (p = strstr(p, name)) != NULL; p += n)
        if ((p == skip || p[-1] == ',') && (p[n] == '\0' || p[n] == ',')) return 0;
    return 1;
}

#endif

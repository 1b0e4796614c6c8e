/* mesh_guard.c - checks before a file goes to assimp, for damage assimp
 * would not report: Debian's assimp is built with its internal assertions
 * on, and a damaged 3MF archive trips one that aborts the process, so a 3MF
 * is checked here first (zip directory, every entry inflating to its CRC,
 * the package's _rels/.rels present); OFF and PLY files cut short are read
 * by assimp as their first faces, so the lines their headers declare are
 * counted; an ASCII STL cut short is read as its first facets and one with
 * a bad number leaks assimp's half-built mesh, so it must end with
 * "endsolid" and its vertex and normal lines must hold three numbers
 * (docs/meshes.md). Written here: no packaged zip library is a
 * dependency, and zlib does the inflating. */
#include "mesh_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <zlib.h>

static unsigned rd16(const unsigned char *p)
{
    return (unsigned)p[0] | (unsigned)p[1] << 8;
}

static unsigned long rd32(const unsigned char *p)
{
    return (unsigned long)p[0] | (unsigned long)p[1] << 8 | (unsigned long)p[2] << 16 |
        (unsigned long)p[3] << 24;
}

/* Inflate (or copy, method 0) one entry and compare its CRC-32. */
static int entry_ok(const unsigned char *z, size_t size, unsigned long local, unsigned method,
                    unsigned long csize, unsigned long usize, unsigned long crc)
{
    if (local + 30 > size || rd32(z + local) != 0x04034b50UL) return 0;
    const size_t data = local + 30 + rd16(z + local + 26) + rd16(z + local + 28);
    if (data > size || csize > size - data || usize > (1UL << 30)) return 0;
    unsigned char *out = malloc(usize + 1);
    if (!out) return 0;
    int ok = 0;
    if (method == 0) {
        ok = csize == usize;
        if (ok) memcpy(out, z + data, usize);
    } else if (method == 8) {
        z_stream s;
        memset(&s, 0, sizeof s);
        if (inflateInit2(&s, -MAX_WBITS) == Z_OK) {
            s.next_in = (unsigned char *)(z + data);
            s.avail_in = (uInt)csize;
            s.next_out = out;
            s.avail_out = (uInt)usize + 1;
            ok = inflate(&s, Z_FINISH) == Z_STREAM_END && s.total_out == usize;
            inflateEnd(&s);
        }
    }
    ok = ok && crc32(crc32(0L, Z_NULL, 0), out, (uInt)usize) == crc;
    free(out);
    return ok;
}

static int check_zip(const char *path, const unsigned char *z, size_t size, tlbf_error *err)
{
    /* the end-of-central-directory record: the last 22 bytes plus a comment */
    size_t eocd = (size_t)-1;
    for (size_t back = 22; back <= size && back <= 22 + 65535; ++back)
        if (rd32(z + size - back) == 0x06054b50UL) {
            eocd = size - back;
            break;
        }
    if (eocd == (size_t)-1)
        return tlbf_error_set(err, TLBF_EPARSE,
                              "%s: not a whole 3MF archive (no zip directory at its end: cut "
                              "short?)",
                              path);
    const unsigned n = rd16(z + eocd + 10);
    size_t at = rd32(z + eocd + 16);
    int have_rels = 0;
    for (unsigned k = 0; k < n; ++k) {
        if (at + 46 > size || rd32(z + at) != 0x02014b50UL)
            return tlbf_error_set(err, TLBF_EPARSE, "%s: 3MF archive's zip directory is damaged",
                                  path);
        const unsigned method = rd16(z + at + 10), nlen = rd16(z + at + 28);
        const size_t next = at + 46 + nlen + rd16(z + at + 30) + rd16(z + at + 32);
        if (next > size)
            return tlbf_error_set(err, TLBF_EPARSE, "%s: 3MF archive's zip directory is damaged",
                                  path);
        const char *name = (const char *)z + at + 46;
        if (nlen == 11 && !memcmp(name, "_rels/.rels", 11)) have_rels = 1;
        if (!entry_ok(z, size, rd32(z + at + 42), method, rd32(z + at + 20), rd32(z + at + 24),
                      rd32(z + at + 16)))
            return tlbf_error_set(err, TLBF_EPARSE,
                                  "%s: 3MF archive entry '%.*s' is damaged (it does not "
                                  "decompress to its checksum)",
                                  path, (int)nlen, name);
        at = next;
    }
    if (!have_rels)
        return tlbf_error_set(err, TLBF_EPARSE, "%s: 3MF archive without _rels/.rels", path);
    return TLBF_OK;
}

/* Lines holding something (not blank, not a # comment) from s on. */
static long data_lines(const char *s, const char *end)
{
    long n = 0;
    while (s < end) {
        const char *e = memchr(s, '\n', (size_t)(end - s));
        if (!e) e = end;
        const char *c = s;
        while (c < e && (*c == ' ' || *c == '\t' || *c == '\r'))
            ++c;
        if (c < e && *c != '#') ++n;
        s = e + 1;
    }
    return n;
}

/* An ASCII OFF or PLY file must hold a line per vertex and per face its
 * header declares; assimp reads one cut short as its first faces. */
static int check_counts(const char *path, const char *ext, const char *text, size_t size,
                        tlbf_error *err)
{
    const char *end = text + size, *body = NULL;
    long nv = -1, nf = -1;
    if (!strcasecmp(ext, ".off")) {
        const char *s = text;
        while (s < end && (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n'))
            ++s;
        if (end - s < 3 || strncmp(s, "OFF", 3)) return TLBF_OK;
        s += 3;
        for (;;) { /* comments between the keyword and the counts */
            while (s < end && (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n'))
                ++s;
            if (s >= end || *s != '#') break;
            while (s < end && *s != '\n')
                ++s;
        }
        char line[128];
        const char *e = memchr(s, '\n', (size_t)(end - s));
        const size_t len = (size_t)((e ? e : end) - s);
        snprintf(line, sizeof line, "%.*s", (int)(len < 127 ? len : 127), s);
        if (sscanf(line, "%ld %ld", &nv, &nf) != 2) return TLBF_OK;
        body = e ? e + 1 : end;
    } else {
        const char *h = NULL;
        for (const char *s = text; s + 10 <= end && !h; ++s)
            if (*s == 'e' && !memcmp(s, "end_header", 10)) h = s;
        if (!h || size < 20 || memcmp(text, "ply", 3)) return TLBF_OK;
        char head[4096];
        const size_t hl =
            (size_t)(h - text) < sizeof head - 1 ? (size_t)(h - text) : sizeof head - 1;
        memcpy(head, text, hl);
        head[hl] = '\0';
        if (!strstr(head, "format ascii")) return TLBF_OK; /* binary: assimp checks sizes */
        const char *v = strstr(head, "element vertex "), *f = strstr(head, "element face ");
        if (!v || !f || sscanf(v + 15, "%ld", &nv) != 1 || sscanf(f + 13, "%ld", &nf) != 1)
            return TLBF_OK;
        const char *e = memchr(h, '\n', (size_t)(end - h));
        body = e ? e + 1 : end;
    }
    if (nv < 0 || nf < 0) return TLBF_OK;
    const long have = data_lines(body, end);
    if (have < nv + nf)
        return tlbf_error_set(err, TLBF_EPARSE,
                              "%s: cut short: %ld data lines for the %ld vertices and %ld faces "
                              "its header declares",
                              path, have, nv, nf);
    return TLBF_OK;
}

/* Three numbers after s (to the line's end e), each ending at a blank. */
static int three_numbers(const char *s, const char *e)
{
    for (int k = 0; k < 3; ++k) {
        while (s < e && (*s == ' ' || *s == '\t'))
            ++s;
        char buf[64];
        size_t n = 0;
        while (s + n < e && s[n] != ' ' && s[n] != '\t' && s[n] != '\r' && n < sizeof buf - 1)
            ++n;
        memcpy(buf, s, n);
        buf[n] = '\0';
        char *end;
        strtod(buf, &end);
        if (n == 0 || *end) return 0;
        s += n;
    }
    return 1;
}

static int check_ascii_stl(const char *path, const char *text, size_t size, tlbf_error *err)
{
    if (size >= 84) {
        const unsigned char *h = (const unsigned char *)text;
        const unsigned long n = (unsigned long)h[80] | (unsigned long)h[81] << 8 |
            (unsigned long)h[82] << 16 | (unsigned long)h[83] << 24;
        if (size == 84 + 50 * n) return TLBF_OK; /* binary */
    }
    if (size < 5 || strncasecmp(text, "solid", 5)) return TLBF_OK; /* assimp says why */
    const char *end = text + size, *s = text;
    int line = 1, ended = 0;
    while (s < end) {
        const char *e = memchr(s, '\n', (size_t)(end - s));
        if (!e) e = end;
        const char *c = s;
        while (c < e && (*c == ' ' || *c == '\t'))
            ++c;
        const size_t len = (size_t)(e - c);
        int bad = 0;
        if (len >= 6 && !strncasecmp(c, "vertex", 6))
            bad = !three_numbers(c + 6, e);
        else if (len >= 12 && !strncasecmp(c, "facet normal", 12))
            bad = !three_numbers(c + 12, e);
        else if (len >= 8 && !strncasecmp(c, "endsolid", 8))
            ended = 1;
        if (bad) {
            char shown[48];
            size_t n = len < sizeof shown - 1 ? len : sizeof shown - 1;
            for (size_t i = 0; i < n; ++i)
                shown[i] = c[i] >= 32 && c[i] < 127 ? c[i] : '?';
            shown[n] = '\0';
            return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: expected three numbers in '%s'", path,
                                  line, shown);
        }
        s = e + 1;
        ++line;
    }
    if (!ended)
        return tlbf_error_set(err, TLBF_EPARSE,
                              "%s: ASCII STL cut short: no 'endsolid' at its end (%zu bytes)", path,
                              size);
    return TLBF_OK;
}

int mesh_guard_before(const char *path, const char *ext, tlbf_error *err)
{
    if (!ext ||
        (strcasecmp(ext, ".3mf") && strcasecmp(ext, ".off") && strcasecmp(ext, ".ply") &&
         strcasecmp(ext, ".stl")))
        return TLBF_OK;
    FILE *f = fopen(path, "rb");
    if (!f) return TLBF_OK; /* assimp says why */
    fseek(f, 0, SEEK_END);
    const long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (len < 0 || len > (1L << 30)) {
        fclose(f);
        return TLBF_OK;
    }
    if (!strcasecmp(ext, ".stl") && len >= 84) { /* binary: its size says so, nothing to read */
        unsigned char h[84];
        const int binary = fread(h, 1, 84, f) == 84 &&
            (unsigned long)len ==
                84 +
                    50 *
                        ((unsigned long)h[80] | (unsigned long)h[81] << 8 |
                         (unsigned long)h[82] << 16 | (unsigned long)h[83] << 24);
        if (binary) {
            fclose(f);
            return TLBF_OK;
        }
        fseek(f, 0, SEEK_SET);
    }
    unsigned char *buf = malloc((size_t)len + 1);
    if (!buf) {
        fclose(f);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory checking it", path);
    }
    const size_t got = fread(buf, 1, (size_t)len, f);
    fclose(f);
    int rc = TLBF_OK;
    if (!strcasecmp(ext, ".3mf"))
        rc = check_zip(path, buf, got, err);
    else if (!strcasecmp(ext, ".stl"))
        rc = check_ascii_stl(path, (const char *)buf, got, err);
    else
        rc = check_counts(path, ext, (const char *)buf, got, err);
    free(buf);
    return rc;
}

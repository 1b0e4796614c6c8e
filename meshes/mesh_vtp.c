/* mesh_vtp.c - OpenSim's bone geometry: VTK XML PolyData (.vtp), which
 * assimp does not read (docs/meshes.md). XML through libxml2, compressed
 * blocks through zlib; the base64 decoder and the VTK block layout are
 * written here because neither library offers them.
 *
 * What is read: the Points and the Polys (polygons, split as fans) and
 * Strips (triangle strips) of every Piece; DataArrays in format "ascii" or
 * "binary" (inline base64), uncompressed or vtkZLibDataCompressor, header
 * type UInt32 or UInt64, little-endian. Appended data, big-endian files and
 * other compressors are refused with a message. */
#include "mesh_internal.h"

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

typedef struct vtp_ctx {
    const char *path;
    tlbf_error *err;
    int header_size; /* bytes of a binary block header word: 4 (UInt32) or 8 */
    int compressed;  /* vtkZLibDataCompressor */
} vtp_ctx;

/* ------------------------------------------------------------ base64 */

static int b64_value(unsigned char c)
{
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
}

/* Decode the base64 characters s[0..n) (whitespace already removed) into
 * out (room for 3 n / 4 bytes); returns the byte count or -1. '=' padding
 * ends a group. */
static long b64_decode(const char *s, size_t n, unsigned char *out)
{
    long o = 0;
    for (size_t i = 0; i + 4 <= n; i += 4) {
        int v[4], pad = 0;
        for (int k = 0; k < 4; ++k) {
            if (s[i + k] == '=') {
                v[k] = 0;
                ++pad;
            } else if (pad || (v[k] = b64_value((unsigned char)s[i + k])) < 0) {
                return -1;
            }
        }
        if (pad > 2) return -1;
        unsigned long w = ((unsigned long)v[0] << 18) | ((unsigned long)v[1] << 12) |
            ((unsigned long)v[2] << 6) | (unsigned long)v[3];
        out[o++] = (unsigned char)(w >> 16);
        if (pad < 2) out[o++] = (unsigned char)(w >> 8);
        if (pad < 1) out[o++] = (unsigned char)w;
    }
    return (n % 4) ? -1 : o;
}

/* The text without whitespace (malloc'd). */
static char *strip_space(const char *text, size_t *n)
{
    size_t len = strlen(text), k = 0;
    char *s = malloc(len + 1);
    if (!s) return NULL;
    for (size_t i = 0; i < len; ++i)
        if (text[i] != ' ' && text[i] != '\n' && text[i] != '\r' && text[i] != '\t')
            s[k++] = text[i];
    s[k] = '\0';
    *n = k;
    return s;
}

static uint64_t read_word(const unsigned char *p, int size)
{
    if (size == 4) {
        uint32_t w;
        memcpy(&w, p, 4);
        return w;
    }
    uint64_t w;
    memcpy(&w, p, 8);
    return w;
}

/* ------------------------------------------------------- DataArray */

typedef struct vtp_type {
    const char *name;
    int size;
} vtp_type;

static const vtp_type TYPES[] = {{"Float32", 4}, {"Float64", 8}, {"Int8", 1},  {"UInt8", 1},
                                 {"Int16", 2},   {"UInt16", 2},  {"Int32", 4}, {"UInt32", 4},
                                 {"Int64", 8},   {"UInt64", 8}};

static double element_value(const unsigned char *p, int type)
{
    switch (type) {
    case 0: {
        float v;
        memcpy(&v, p, 4);
        return v;
    }
    case 1: {
        double v;
        memcpy(&v, p, 8);
        return v;
    }
    case 2: return (double)(int8_t)p[0];
    case 3: return (double)p[0];
    case 4: {
        int16_t v;
        memcpy(&v, p, 2);
        return v;
    }
    case 5: {
        uint16_t v;
        memcpy(&v, p, 2);
        return v;
    }
    case 6: {
        int32_t v;
        memcpy(&v, p, 4);
        return v;
    }
    case 7: {
        uint32_t v;
        memcpy(&v, p, 4);
        return v;
    }
    case 8: {
        int64_t v;
        memcpy(&v, p, 8);
        return (double)v;
    }
    default: {
        uint64_t v;
        memcpy(&v, p, 8);
        return (double)v;
    }
    }
}

static char *attr(xmlNodePtr n, const char *name)
{
    return (char *)xmlGetProp(n, (const xmlChar *)name);
}

static int fail(vtp_ctx *c, xmlNodePtr n, int code, const char *fmt, const char *what,
                const char *detail)
{
    char msg[600];
    snprintf(msg, sizeof msg, fmt, what, detail);
    return tlbf_error_set(c->err, code, "%s:%ld: %s", c->path, n ? xmlGetLineNo(n) : 0L, msg);
}

/* Inline binary: the block header and the data, each base64 encoded on its
 * own (as VTK writes them) or together (as some writers do). raw gets the
 * decoded, decompressed bytes; *raw_size their count. */
static int wrong_size(vtp_ctx *c, xmlNodePtr n, const char *what, uint64_t got, size_t expected,
                      const char *type)
{
    char detail[160];
    snprintf(detail, sizeof detail, "%llu bytes of %s, %zu expected", (unsigned long long)got, type,
             expected);
    return fail(c, n, TLBF_EPARSE, "%s: wrong array size: %s", what, detail);
}

/* expected: the byte count the piece announces; a header claiming another
 * is refused before anything of its size is allocated */
static int decode_blocks(vtp_ctx *c, xmlNodePtr n, const char *what, const char *b64, size_t len,
                         size_t expected, const char *type, unsigned char **raw, size_t *raw_size)
{
    const int hs = c->header_size;
    unsigned char *all = malloc(len / 4 * 3 + 16);
    if (!all) return tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
    for (int joined = 0; joined < 2; ++joined) {
        /* header: one word (uncompressed) or 3 + nblocks words */
        size_t head_chars = 0, head_bytes = (size_t)hs;
        long got;
        if (c->compressed) {
            size_t first = 4 * (((size_t)hs + 2) / 3);
            if (len < first || (got = b64_decode(b64, first, all)) < hs) continue;
            uint64_t nb = read_word(all, hs);
            if (nb > len) continue;
            head_bytes = (size_t)(3 + nb) * (size_t)hs;
        }
        unsigned char *head, *data;
        size_t data_len;
        if (!joined) {
            head_chars = 4 * ((head_bytes + 2) / 3);
            if (head_chars > len || b64_decode(b64, head_chars, all) < (long)head_bytes) continue;
            head = all;
            got = b64_decode(b64 + head_chars, len - head_chars, all + head_chars / 4 * 3);
            if (got < 0) continue;
            data = all + head_chars / 4 * 3;
            data_len = (size_t)got;
        } else {
            got = b64_decode(b64, len, all);
            if (got < (long)head_bytes) continue;
            head = all;
            data = all + head_bytes;
            data_len = (size_t)got - head_bytes;
        }
        if (!c->compressed) {
            uint64_t nbytes = read_word(head, hs);
            if (nbytes > data_len) continue;
            if (nbytes != expected) {
                free(all);
                return wrong_size(c, n, what, nbytes, expected, type);
            }
            *raw = malloc(nbytes ? (size_t)nbytes : 1);
            if (!*raw) break;
            memcpy(*raw, data, (size_t)nbytes);
            *raw_size = (size_t)nbytes;
            free(all);
            return TLBF_OK;
        }
        uint64_t nb = read_word(head, hs), bs = read_word(head + hs, hs),
                 last = read_word(head + 2 * hs, hs), total_c = 0;
        for (uint64_t b = 0; b < nb; ++b)
            total_c += read_word(head + (3 + b) * (size_t)hs, hs);
        if (total_c != data_len) continue;
        if (nb && bs > (UINT64_MAX - (last ? last : bs)) / nb) continue; /* no overflow */
        uint64_t total = nb ? (nb - 1) * bs + (last ? last : bs) : 0;
        if (total != expected) {
            free(all);
            return wrong_size(c, n, what, total, expected, type);
        }
        unsigned char *out = malloc(total ? (size_t)total : 1);
        if (!out) break;
        size_t at = 0, src = 0;
        int ok = 1;
        for (uint64_t b = 0; b < nb && ok; ++b) {
            uLongf want = (uLongf)((b + 1 == nb && last) ? last : bs);
            uLong cs = (uLong)read_word(head + (3 + b) * (size_t)hs, hs);
            uLongf have = want;
            ok = uncompress(out + at, &have, data + src, cs) == Z_OK && have == want;
            at += want;
            src += cs;
        }
        if (!ok) {
            free(out);
            free(all);
            return fail(c, n, TLBF_EPARSE, "%s: a zlib block does not decompress (%s)", what,
                        "corrupt compressed data");
        }
        *raw = out;
        *raw_size = (size_t)total;
        free(all);
        return TLBF_OK;
    }
    free(all);
    return fail(c, n, TLBF_EPARSE, "%s: the binary data is not %s", what,
                c->compressed ? "valid base64 with a vtkZLibDataCompressor block header"
                              : "valid base64 with a byte-count header");
}

/* DataArray n into out[0..count) (doubles). */
static int read_array(vtp_ctx *c, xmlNodePtr n, const char *what, size_t count, double *out)
{
    char *type = attr(n, "type"), *format = attr(n, "format");
    int t = -1, rc = TLBF_OK;
    for (int k = 0; type && k < (int)(sizeof TYPES / sizeof TYPES[0]); ++k)
        if (!strcmp(type, TYPES[k].name)) t = k;
    xmlChar *content = xmlNodeGetContent(n);
    if (t < 0)
        rc = fail(c, n, TLBF_EUNSUPPORTED, "%s: DataArray type '%s' is not a number type", what,
                  type ? type : "(none)");
    else if (!format || !strcmp(format, "ascii")) {
        const char *s = (const char *)content;
        char *end;
        size_t k = 0;
        while (s && k < count) {
            while (*s == ' ' || *s == '\n' || *s == '\r' || *s == '\t')
                ++s;
            if (!*s) break;
            double v = strtod(s, &end);
            if (end == s) break;
            out[k++] = v;
            s = end;
        }
        while (s && (*s == ' ' || *s == '\n' || *s == '\r' || *s == '\t'))
            ++s;
        if (k < count || (s && *s)) {
            char detail[128];
            snprintf(detail, sizeof detail, "%zu numbers expected, %s", count,
                     k < count ? "fewer found (or a bad number)" : "more found");
            rc = fail(c, n, TLBF_EPARSE, "%s: %s", what, detail);
        }
    } else if (!strcmp(format, "binary")) {
        size_t len = 0;
        char *b64 = strip_space(content ? (const char *)content : "", &len);
        unsigned char *raw = NULL;
        size_t raw_size = 0;
        const size_t expected = count * (size_t)TYPES[t].size;
        rc = b64 ? decode_blocks(c, n, what, b64, len, expected, TYPES[t].name, &raw, &raw_size)
                 : tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
        for (size_t k = 0; !rc && k < count; ++k)
            out[k] = element_value(raw + k * (size_t)TYPES[t].size, t);
        free(raw);
        free(b64);
    } else {
        rc = fail(c, n, TLBF_EUNSUPPORTED,
                  "%s: DataArray format '%s' is not read (ascii and "
                  "binary are)",
                  what, format);
    }
    for (size_t k = 0; !rc && k < count; ++k)
        if (!isfinite(out[k]))
            rc = fail(c, n, TLBF_ENUMERIC, "%s: %s", what, "a NaN or infinite number");
    xmlFree(content);
    xmlFree(type);
    xmlFree(format);
    return rc;
}

/* Whether DataArray n's text can hold count numbers (ascii: a digit and a
 * separator each; base64: 3 bytes per 4 characters, times zlib's largest
 * ratio, 1032, when compressed), so a hostile count is refused before
 * memory of its size is taken. */
static int array_fits(vtp_ctx *c, xmlNodePtr n, const char *what, size_t count)
{
    xmlChar *content = xmlNodeGetContent(n);
    char *format = attr(n, "format");
    const double len = content ? (double)strlen((const char *)content) : 0.0;
    const int binary = format && !strcmp(format, "binary");
    const double most = binary ? len * 0.75 * (c->compressed ? 1032.0 : 1.0) : (len + 1) / 2;
    xmlFree(content);
    xmlFree(format);
    if ((double)count <= most) return TLBF_OK;
    char detail[160];
    snprintf(detail, sizeof detail, "%zu numbers announced, the data holds at most %.0f", count,
             most);
    return fail(c, n, TLBF_EPARSE, "%s: wrong array size: %s", what, detail);
}

/* ------------------------------------------------------------- pieces */

static xmlNodePtr child(xmlNodePtr n, const char *name)
{
    for (xmlNodePtr k = n ? n->children : NULL; k; k = k->next)
        if (k->type == XML_ELEMENT_NODE && !strcmp((const char *)k->name, name)) return k;
    return NULL;
}

static xmlNodePtr named_array(xmlNodePtr n, const char *name)
{
    for (xmlNodePtr k = n ? n->children : NULL; k; k = k->next) {
        if (k->type != XML_ELEMENT_NODE || strcmp((const char *)k->name, "DataArray")) continue;
        char *nm = attr(k, "Name");
        int hit = nm && !strcmp(nm, name);
        xmlFree(nm);
        if (hit) return k;
    }
    return NULL;
}

static int count_attr(vtp_ctx *c, xmlNodePtr n, const char *name, size_t *out)
{
    char *v = attr(n, name), *end = NULL;
    *out = 0;
    if (!v) return TLBF_OK;
    long long x = strtoll(v, &end, 10);
    int bad = end == v || *end || x < 0 || x > MESH_MAX_ELEMENTS;
    if (bad) {
        int rc = fail(c, n, TLBF_EPARSE, "Piece %s: '%s' is not a count tlbf reads", name, v);
        xmlFree(v);
        return rc;
    }
    xmlFree(v);
    *out = (size_t)x;
    return TLBF_OK;
}

/* The cells (Polys or Strips) of a piece: connectivity and offsets. */
typedef struct vtp_cells {
    size_t n;
    double *conn, *offs;
    size_t n_conn;
} vtp_cells;

static int read_cells(vtp_ctx *c, xmlNodePtr piece, const char *kind, size_t n, vtp_cells *cells)
{
    memset(cells, 0, sizeof *cells);
    cells->n = n;
    if (n == 0) return TLBF_OK;
    xmlNodePtr e = child(piece, kind);
    xmlNodePtr conn = named_array(e, "connectivity"), offs = named_array(e, "offsets");
    if (!conn || !offs)
        return fail(c, e ? e : piece, TLBF_EPARSE, "%s: %s", kind,
                    "needs DataArrays 'connectivity' and 'offsets'");
    char what[64];
    snprintf(what, sizeof what, "%s offsets", kind);
    int rc = array_fits(c, offs, what, n);
    if (rc) return rc;
    cells->offs = malloc(n * sizeof(double));
    if (!cells->offs) return tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
    rc = read_array(c, offs, what, n, cells->offs);
    double prev = 0;
    for (size_t k = 0; !rc && k < n; ++k) {
        if (!(cells->offs[k] >= prev) || cells->offs[k] > (double)MESH_MAX_ELEMENTS)
            rc = fail(c, offs, TLBF_EPARSE, "%s: %s", what, "offsets must not decrease");
        prev = cells->offs[k];
    }
    if (rc) return rc;
    cells->n_conn = (size_t)prev;
    snprintf(what, sizeof what, "%s connectivity", kind);
    if ((rc = array_fits(c, conn, what, cells->n_conn))) return rc;
    cells->conn = malloc((cells->n_conn ? cells->n_conn : 1) * sizeof(double));
    if (!cells->conn) return tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
    return read_array(c, conn, what, cells->n_conn, cells->conn);
}

static void free_cells(vtp_cells *cells)
{
    free(cells->conn);
    free(cells->offs);
}

/* Triangles of the cells, appended at tri (or just counted when tri NULL). */
static int cell_triangles(vtp_ctx *c, xmlNodePtr piece, const vtp_cells *cells, int strips,
                          size_t v0, size_t nv, int *tri, size_t *count)
{
    size_t start = 0, t = 0;
    for (size_t k = 0; k < cells->n; ++k) {
        size_t end = (size_t)cells->offs[k], len = end - start;
        if (len < 3)
            return fail(c, piece, TLBF_EPARSE, "%s: %s", strips ? "Strips" : "Polys",
                        "a cell with fewer than 3 points");
        for (size_t i = 2; i < len; ++i) {
            size_t a = strips ? start + i - 2 : start, b = start + i - 1, d = start + i;
            if (strips && (i % 2)) { /* every other strip triangle runs the other way */
                size_t s = a;
                a = b;
                b = s;
            }
            const double idx[3] = {cells->conn[a], cells->conn[b], cells->conn[d]};
            for (int q = 0; q < 3; ++q) {
                if (!(idx[q] >= 0 && idx[q] < (double)nv && idx[q] == floor(idx[q])))
                    return fail(c, piece, TLBF_EPARSE, "%s: %s", strips ? "Strips" : "Polys",
                                "a point index outside the piece's points");
                if (tri) tri[3 * t + q] = (int)(v0 + (size_t)idx[q]);
            }
            ++t;
        }
        start = end;
    }
    *count = t;
    return TLBF_OK;
}

/* One Piece appended to mesh (grown as needed). */
static int read_piece(vtp_ctx *c, xmlNodePtr piece, tlbf_mesh *mesh)
{
    size_t np, npoly, nstrip;
    int rc = count_attr(c, piece, "NumberOfPoints", &np);
    if (!rc) rc = count_attr(c, piece, "NumberOfPolys", &npoly);
    if (!rc) rc = count_attr(c, piece, "NumberOfStrips", &nstrip);
    if (rc) return rc;
    xmlNodePtr pts = child(child(piece, "Points"), "DataArray");
    if (np && !pts) return fail(c, piece, TLBF_EPARSE, "Piece: %s%s", "no Points DataArray", "");
    if (pts) {
        char *nc = attr(pts, "NumberOfComponents");
        int three = nc && !strcmp(nc, "3");
        xmlFree(nc);
        if (!three)
            return fail(c, pts, TLBF_EPARSE, "Points: %s%s", "NumberOfComponents must be 3", "");
    }
    if (pts && (rc = array_fits(c, pts, "Points", 3 * np))) return rc;
    vtp_cells polys = {0}, strips = {0};
    rc = read_cells(c, piece, "Polys", npoly, &polys);
    if (!rc) rc = read_cells(c, piece, "Strips", nstrip, &strips);
    size_t t_poly = 0, t_strip = 0;
    const size_t v0 = (size_t)mesh->n_vertices, t0 = (size_t)mesh->n_triangles;
    if (!rc) rc = cell_triangles(c, piece, &polys, 0, 0, np, NULL, &t_poly);
    if (!rc) rc = cell_triangles(c, piece, &strips, 1, 0, np, NULL, &t_strip);
    if (!rc && (v0 + np > MESH_MAX_ELEMENTS || t0 + t_poly + t_strip > MESH_MAX_ELEMENTS))
        rc = fail(c, piece, TLBF_EUNSUPPORTED, "Piece: %s%s", "more elements than tlbf reads", "");
    if (!rc) {
        double *v = realloc(mesh->vertices, 3 * (v0 + np + 1) * sizeof(double));
        if (v) mesh->vertices = v;
        int *t = realloc(mesh->triangles, 3 * (t0 + t_poly + t_strip + 1) * sizeof(int));
        if (t) mesh->triangles = t;
        if (!v || !t) rc = tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
    }
    if (!rc && np) rc = read_array(c, pts, "Points", 3 * np, mesh->vertices + 3 * v0);
    size_t k;
    if (!rc) rc = cell_triangles(c, piece, &polys, 0, v0, np, mesh->triangles + 3 * t0, &k);
    if (!rc)
        rc = cell_triangles(c, piece, &strips, 1, v0, np, mesh->triangles + 3 * (t0 + t_poly), &k);
    if (!rc) {
        mesh->n_vertices = (int)(v0 + np);
        mesh->n_triangles = (int)(t0 + t_poly + t_strip);
    }
    free_cells(&polys);
    free_cells(&strips);
    return rc;
}

/* The VTKFile element's attributes into c. */
static int read_file_attributes(vtp_ctx *c, xmlNodePtr root)
{
    char *type = attr(root, "type"), *order = attr(root, "byte_order"),
         *header = attr(root, "header_type"), *comp = attr(root, "compressor");
    int rc = TLBF_OK;
    if (strcmp((const char *)root->name, "VTKFile") || !type || strcmp(type, "PolyData"))
        rc = fail(c, root, TLBF_EPARSE, "%s: %s", "not a VTK PolyData file",
                  "the root must be <VTKFile type=\"PolyData\">");
    else if (order && strcmp(order, "LittleEndian"))
        rc = fail(c, root, TLBF_EUNSUPPORTED, "byte_order '%s': %s", order,
                  "only little-endian files are read");
    else if (header && strcmp(header, "UInt32") && strcmp(header, "UInt64"))
        rc = fail(c, root, TLBF_EUNSUPPORTED, "header_type '%s': %s", header,
                  "UInt32 or UInt64 expected");
    else if (comp && comp[0] && strcmp(comp, "vtkZLibDataCompressor"))
        rc = fail(c, root, TLBF_EUNSUPPORTED, "compressor '%s': %s", comp,
                  "only vtkZLibDataCompressor is read");
    c->header_size = header && !strcmp(header, "UInt64") ? 8 : 4;
    c->compressed = comp && !strcmp(comp, "vtkZLibDataCompressor");
    xmlFree(type);
    xmlFree(order);
    xmlFree(header);
    xmlFree(comp);
    return rc;
}

static void quiet_generic(void *ctx, const char *msg, ...)
{
    (void)ctx;
    (void)msg;
}

static void quiet_structured(void *ctx, xmlErrorPtr e)
{
    (void)ctx;
    (void)e;
}

static int parse(vtp_ctx *c, const char *text, size_t size, xmlDocPtr *doc)
{
    /* libxml2 2.9 reports through per-thread global handlers: silence them
     * for this parse and restore them after (as the .osim reader does) */
    xmlGenericErrorFunc old_generic = xmlGenericError;
    void *old_generic_ctx = xmlGenericErrorContext;
    xmlStructuredErrorFunc old_structured = xmlStructuredError;
    void *old_structured_ctx = xmlStructuredErrorContext;
    xmlSetGenericErrorFunc(NULL, quiet_generic);
    xmlSetStructuredErrorFunc(NULL, quiet_structured);
    int rc = TLBF_OK;
    xmlParserCtxtPtr px = xmlNewParserCtxt();
    *doc = NULL;
    if (!px) {
        rc = tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->path);
    } else if (size > (size_t)INT_MAX) {
        rc = tlbf_error_set(c->err, TLBF_EUNSUPPORTED, "%s: larger than 2 GiB", c->path);
    } else {
        const int options = XML_PARSE_NONET | XML_PARSE_BIG_LINES | XML_PARSE_HUGE |
            XML_PARSE_NOERROR | XML_PARSE_NOWARNING;
        *doc = xmlCtxtReadMemory(px, text, (int)size, NULL, NULL, options);
        if (!*doc || !px->wellFormed) {
            xmlErrorPtr e = xmlCtxtGetLastError(px);
            char msg[512] = "malformed or empty XML";
            if (e && e->message) snprintf(msg, sizeof msg, "malformed XML: %s", e->message);
            size_t n = strlen(msg);
            while (n > 0 && (msg[n - 1] == '\n' || msg[n - 1] == ' '))
                msg[--n] = '\0';
            rc = tlbf_error_set(c->err, TLBF_EPARSE, "%s:%d: %s", c->path, e ? e->line : 0, msg);
            if (*doc) xmlFreeDoc(*doc);
            *doc = NULL;
        }
    }
    if (px) xmlFreeParserCtxt(px);
    xmlSetGenericErrorFunc(old_generic_ctx, old_generic);
    xmlSetStructuredErrorFunc(old_structured_ctx, old_structured);
    return rc;
}

int tlbf_mesh_read_vtp_memory(const char *text, size_t size, const char *path, tlbf_mesh *mesh,
                              tlbf_error *err)
{
    memset(mesh, 0, sizeof *mesh);
    const uint16_t one = 1;
    unsigned char first;
    memcpy(&first, &one, 1);
    if (!first)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s: the .vtp reader needs a little-endian machine", path);
    vtp_ctx c = {path, err, 4, 0};
    xmlDocPtr doc;
    int rc = parse(&c, text, size, &doc);
    if (rc) return rc;
    xmlNodePtr root = xmlDocGetRootElement(doc);
    rc = root ? read_file_attributes(&c, root)
              : tlbf_error_set(err, TLBF_EPARSE, "%s: no root element", path);
    xmlNodePtr poly = rc ? NULL : child(root, "PolyData");
    if (!rc && child(root, "AppendedData"))
        rc = fail(&c, child(root, "AppendedData"), TLBF_EUNSUPPORTED, "%s: %s", "AppendedData",
                  "appended arrays are not read (ascii and inline binary are)");
    if (!rc && !poly) rc = fail(&c, root, TLBF_EPARSE, "%s%s", "no <PolyData> element", "");
    int pieces = 0;
    for (xmlNodePtr k = poly ? poly->children : NULL; k && !rc; k = k->next)
        if (k->type == XML_ELEMENT_NODE && !strcmp((const char *)k->name, "Piece")) {
            rc = read_piece(&c, k, mesh);
            ++pieces;
        }
    if (!rc && mesh->n_triangles == 0)
        rc = fail(&c, poly, TLBF_EPARSE, "%s (%s)", "no triangles in the file",
                  pieces ? "its pieces have no polygons or strips" : "no <Piece>");
    xmlFreeDoc(doc);
    if (rc) tlbf_mesh_free(mesh);
    return rc;
}

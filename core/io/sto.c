/* sto.c - OpenSim storage files (.sto, .mot).
 *
 * Reading accepts both header generations OpenSim has written:
 *   OpenSim >= 3.x:  name / version=1 / nRows=.. / nColumns=.. / inDegrees=..
 *                    (free text) / endheader
 *   older (SIMM-era): name / nRows=.. / nColumns=.. / (free text) / endheader
 * followed by one line of column labels (the first is time) and the rows.
 * Fields are separated by any mix of tabs and spaces. nRows/nColumns in the
 * header are advisory: OpenSim itself trusts the data, and so do we, but a
 * row whose length differs from the label line is an error.
 *
 * Writing produces OpenSim 4's layout: name, version=1, nRows, nColumns
 * (time included), inDegrees, endheader, tab-separated labels beginning with
 * "time", numbers as the shortest decimal that round-trips exactly (tlbf_format_double).
 *
 * The tokenizer is written by hand: it is a few lines, and no packaged
 * library reads this format. Numbers go through strtod. */
#define _POSIX_C_SOURCE 200809L /* stat */
#include "tlbf_io.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ helpers */

static char *dup_str(const char *s)
{
    size_t n = strlen(s);
    char *p = malloc(n + 1);
    if (p) memcpy(p, s, n + 1);
    return p;
}

/* --------------------------------------------------------------- table */

int tlbf_table_init(tlbf_table *t, const char *name, int n_cols, const char *const *labels,
                    int in_degrees, tlbf_error *err)
{
    memset(t, 0, sizeof *t);
    if (n_cols < 0 || (n_cols > 0 && !labels))
        return tlbf_error_set(err, TLBF_EINVAL, "table '%s': %d columns without labels",
                              name ? name : "", n_cols);
    t->name = dup_str(name ? name : "");
    t->labels = n_cols ? calloc((size_t)n_cols, sizeof *t->labels) : NULL;
    if (!t->name || (n_cols && !t->labels)) goto nomem;
    t->n_cols = n_cols; /* labels[] is zeroed: tlbf_table_free copes with a partial fill */
    for (int c = 0; c < n_cols; ++c) {
        if (!labels[c] || !labels[c][0]) {
            tlbf_table_free(t);
            return tlbf_error_set(err, TLBF_EINVAL, "table '%s': column %d has no label",
                                  name ? name : "", c + 1);
        }
        t->labels[c] = dup_str(labels[c]);
        if (!t->labels[c]) goto nomem;
    }
    t->in_degrees = in_degrees ? 1 : 0;
    return TLBF_OK;
nomem:
    tlbf_table_free(t);
    return tlbf_error_set(err, TLBF_ENOMEM, "out of memory creating table");
}

static int table_reserve(tlbf_table *t, int rows, tlbf_error *err)
{
    if (rows <= t->capacity) return TLBF_OK;
    int cap = t->capacity ? t->capacity : 64;
    while (cap < rows)
        cap *= 2;
    double *tm = realloc(t->time, (size_t)cap * sizeof *tm);
    if (!tm) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (%d table rows)", rows);
    t->time = tm;
    if (t->line) {
        int *ln = realloc(t->line, (size_t)cap * sizeof *ln);
        if (!ln) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (%d table rows)", rows);
        t->line = ln;
    }
    if (t->n_cols > 0) {
        double *d = realloc(t->data, (size_t)cap * (size_t)t->n_cols * sizeof *d);
        if (!d) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (%d table rows)", rows);
        t->data = d;
    }
    t->capacity = cap;
    return TLBF_OK;
}

int tlbf_table_append(tlbf_table *t, double time, const double *row, tlbf_error *err)
{
    int rc = table_reserve(t, t->n_rows + 1, err);
    if (rc) return rc;
    t->time[t->n_rows] = time;
    if (t->line) t->line[t->n_rows] = 0; /* not from a file line */
    if (t->n_cols > 0)
        memcpy(t->data + (size_t)t->n_rows * (size_t)t->n_cols, row,
               (size_t)t->n_cols * sizeof *row);
    t->n_rows++;
    return TLBF_OK;
}

void tlbf_table_free(tlbf_table *t)
{
    if (!t) return;
    if (t->labels)
        for (int c = 0; c < t->n_cols; ++c)
            free(t->labels[c]);
    free(t->labels);
    free(t->name);
    free(t->time);
    free(t->data);
    free(t->line);
    free(t->unit_note);
    memset(t, 0, sizeof *t);
}

int tlbf_table_find(const tlbf_table *t, const char *label)
{
    for (int c = 0; c < t->n_cols; ++c)
        if (strcmp(t->labels[c], label) == 0) return c;
    return -1;
}

int tlbf_table_find_coordinate(const tlbf_table *t, const char *name)
{
    int c = tlbf_table_find(t, name);
    if (c >= 0) return c;
    size_t ln = strlen(name);
    for (c = 0; c < t->n_cols; ++c) {
        const char *l = t->labels[c];
        size_t ll = strlen(l);
        if (ll > ln + 7 && strcmp(l + ll - 6, "/value") == 0 && l[ll - 7 - ln] == '/' &&
            strncmp(l + ll - 6 - ln, name, ln) == 0)
            return c;
    }
    return -1;
}

/* ------------------------------------------------------------- reading */

typedef struct line_reader {
    FILE *f;
    char *buf;
    size_t cap;
    int line;
} line_reader;

/* Next line without its end-of-line characters; 1 on success, 0 at EOF,
 * negative on error. */
static int next_line(line_reader *lr, tlbf_error *err, const char *file)
{
    size_t len = 0;
    int c;
    int any = 0;
    while ((c = fgetc(lr->f)) != EOF) {
        any = 1;
        if (c == '\n') break;
        if (len + 2 > lr->cap) {
            size_t nc = lr->cap ? 2 * lr->cap : 256;
            char *nb = realloc(lr->buf, nc);
            if (!nb) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
            lr->buf = nb;
            lr->cap = nc;
        }
        lr->buf[len++] = (char)c;
    }
    if (ferror(lr->f))
        return tlbf_error_set(err, TLBF_EIO, "%s:%d: read error", file, lr->line + 1);
    if (!any) return 0;
    if (!lr->buf) {
        lr->buf = malloc(256);
        if (!lr->buf) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
        lr->cap = 256;
    }
    while (len > 0 && (lr->buf[len - 1] == '\r'))
        len--;
    lr->buf[len] = '\0';
    lr->line++;
    return 1;
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t'))
        s[--n] = '\0';
    return s;
}

static int is_blank(const char *s)
{
    for (; *s; ++s)
        if (*s != ' ' && *s != '\t') return 0;
    return 1;
}

/* Split s in place on tabs/spaces; returns the number of fields (up to max,
 * counting beyond max without storing). */
static int split_fields(char *s, char **fields, int max)
{
    int n = 0;
    char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        if (!*p) break;
        char *start = p;
        while (*p && *p != ' ' && *p != '\t')
            p++;
        if (n < max) fields[n] = start;
        n++;
        if (*p) *p++ = '\0';
    }
    return n;
}

/* Labels are tab-separated in OpenSim's files (a label may not contain a
 * tab); files written by hand sometimes use spaces. Split on tabs when the
 * line has any, else on whitespace. */
static int split_labels(char *s, char ***out, int *count, tlbf_error *err, const char *file,
                        int line)
{
    int tabs = strchr(s, '\t') != NULL;
    int cap = 16, n = 0;
    char **v = malloc((size_t)cap * sizeof *v);
    if (!v) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
    char *p = s;
    while (*p) {
        if (tabs) {
            char *e = strchr(p, '\t');
            if (e) *e = '\0';
            char *lab = trim(p);
            if (*lab) {
                if (n == cap) {
                    cap *= 2;
                    char **nv = realloc(v, (size_t)cap * sizeof *nv);
                    if (!nv) goto nomem;
                    v = nv;
                }
                v[n++] = lab;
            }
            if (!e) break;
            p = e + 1;
        } else {
            while (*p == ' ')
                p++;
            if (!*p) break;
            char *start = p;
            while (*p && *p != ' ')
                p++;
            if (*p) *p++ = '\0';
            if (n == cap) {
                cap *= 2;
                char **nv = realloc(v, (size_t)cap * sizeof *nv);
                if (!nv) goto nomem;
                v = nv;
            }
            v[n++] = start;
        }
    }
    if (n == 0) {
        free(v);
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: empty column-label line", file, line);
    }
    *out = v;
    *count = n;
    return TLBF_OK;
nomem:
    free(v);
    return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
}

/* 1 if tok is a plain decimal number: [+-] digits [. digits] [e [+-] digits]
 * with at least one mantissa digit. strtod alone would also take hex
 * ("0x10"), "inf", "nan" and "infinity", none of which is a coordinate. */
static int is_decimal(const char *tok)
{
    const char *p = tok;
    int digits = 0;
    if (*p == '+' || *p == '-') p++;
    while (*p >= '0' && *p <= '9')
        p++, digits++;
    if (*p == '.') {
        p++;
        while (*p >= '0' && *p <= '9')
            p++, digits++;
    }
    if (!digits) return 0;
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-') p++;
        if (!(*p >= '0' && *p <= '9')) return 0;
        while (*p >= '0' && *p <= '9')
            p++;
    }
    return *p == '\0';
}

/* 0, or -1 (not a number at all), -2 (not decimal: hex, inf, nan), -3 (out
 * of range of a double). */
static int parse_number(const char *tok, double *v)
{
    char *end;
    errno = 0;
    double x = strtod(tok, &end);
    if (end == tok || *end != '\0') return -1;
    if (!is_decimal(tok)) return -2;
    if (errno == ERANGE && isinf(x)) return -3;
    *v = x;
    return 0;
}

static int bad_number(tlbf_error *err, const char *path, int line, const char *label,
                      const char *tok, int why)
{
    static const char *const reason[] = {
        "",
        " (numbers must be decimal: hex, inf and nan are not accepted)",
        " (beyond the range of a double)",
    };
    return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: column '%s': bad number '%s'%s", path, line,
                          label, tok, reason[-why - 1]);
}

static int header_int(const char *value, int *out)
{
    char *end;
    long v = strtol(value, &end, 10);
    while (*end == ' ' || *end == '\t')
        end++;
    if (end == value || *end) return -1;
    if (v < 0 || v > 1000000000L) return -1;
    *out = (int)v;
    return 0;
}

/* What the header said. */
typedef struct sto_header {
    char *name;
    int in_degrees, rows, cols; /* rows, cols: -1 when absent */
    int has_in_degrees;         /* an inDegrees= line was present */
    int version;                /* version=; 0 when absent (OpenSim's reading) */
} sto_header;

/* One "key=value" header line (free text without '=' is ignored). */
static int header_field(char *s, const char *file, int line, sto_header *h, tlbf_error *err)
{
    char *eq = strchr(s, '=');
    if (!eq) return TLBF_OK; /* free text: description, units */
    *eq = '\0';
    char *key = trim(s), *value = trim(eq + 1);
    if (strcmp(key, "inDegrees") == 0) {
        h->has_in_degrees = 1;
        if (strcmp(value, "yes") == 0)
            h->in_degrees = 1;
        else if (strcmp(value, "no") == 0)
            h->in_degrees = 0;
        else
            return tlbf_error_set(err, TLBF_EPARSE,
                                  "%s:%d: inDegrees must be 'yes' or 'no', not '%s'", file, line,
                                  value);
    } else if (strcmp(key, "nRows") == 0 || strcmp(key, "datarows") == 0) {
        if (header_int(value, &h->rows))
            return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: bad %s value '%s'", file, line, key,
                                  value);
    } else if (strcmp(key, "nColumns") == 0 || strcmp(key, "datacolumns") == 0) {
        if (header_int(value, &h->cols))
            return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: bad %s value '%s'", file, line, key,
                                  value);
    } else if (strcmp(key, "version") == 0) {
        if (header_int(value, &h->version))
            return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: bad version value '%s'", file, line,
                                  value);
    }
    /* DataType=, OpenSimVersion=, ... are informational. */
    return TLBF_OK;
}

/* The header up to and including "endheader". */
static int read_header(line_reader *lr, const char *file, sto_header *h, tlbf_error *err)
{
    int rc;
    h->rows = h->cols = -1;
    while ((rc = next_line(lr, err, file)) == 1) {
        char *s = trim(lr->buf);
        if (lr->line == 1) {
            h->name = dup_str(s);
            if (!h->name) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
            /* A file whose first line is already "endheader" has no name. */
            if (strcmp(s, "endheader") != 0) continue;
            h->name[0] = '\0';
        }
        if (strcmp(s, "endheader") == 0) return TLBF_OK;
        rc = header_field(s, file, lr->line, h, err);
        if (rc) return rc;
    }
    if (rc < 0) return rc;
    return tlbf_error_set(err, TLBF_EPARSE,
                          "%s:%d: no 'endheader' line: not an OpenSim storage file", file,
                          lr->line);
}

/* The column-label line (after blank lines); initializes t. */
static int read_labels(line_reader *lr, const char *file, const sto_header *h, tlbf_table *t,
                       tlbf_error *err)
{
    int rc;
    while ((rc = next_line(lr, err, file)) == 1 && is_blank(lr->buf)) {
    }
    if (rc < 0) return rc;
    if (rc == 0)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: no column labels after endheader", file,
                              lr->line);
    char **labels = NULL;
    int n_labels = 0;
    rc = split_labels(lr->buf, &labels, &n_labels, err, file, lr->line);
    if (rc) return rc;
    if (strcmp(labels[0], "time") != 0 && strcmp(labels[0], "Time") != 0)
        rc = tlbf_error_set(err, TLBF_EPARSE, "%s:%d: the first column must be 'time', not '%s'",
                            file, lr->line, labels[0]);
    else if (h->cols >= 0 && h->cols != n_labels)
        /* nColumns counts time; some writers get it wrong: trust the labels,
         * but a mismatch usually means a broken file, so say so. */
        rc = tlbf_error_set(err, TLBF_EPARSE,
                            "%s:%d: %d column labels but the header says nColumns=%d", file,
                            lr->line, n_labels, h->cols);
    else {
        rc = tlbf_table_init(t, h->name, n_labels - 1, (const char *const *)(labels + 1),
                             h->in_degrees, err);
        if (rc) tlbf_error_prefix(err, "%s:%d: ", file, lr->line);
    }
    free(labels); /* points into the line buffer, which the rows overwrite */
    return rc;
}

/* One data line into t (time checked finite and increasing). */
static int read_row(line_reader *lr, const char *file, char **fields, double *row, tlbf_table *t,
                    tlbf_error *err)
{
    const int nf = t->n_cols + 1;
    int n = split_fields(lr->buf, fields, nf + 1);
    if (n != nf)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: %s row: %d values for %d columns", file,
                              lr->line, n < nf ? "short" : "long", n, nf);
    double tm = 0.0;
    for (int c = 0; c < nf; ++c) {
        double v;
        int why = parse_number(fields[c], &v);
        if (why)
            return bad_number(err, file, lr->line, c == 0 ? "time" : t->labels[c - 1], fields[c],
                              why);
        if (c == 0)
            tm = v;
        else
            row[c - 1] = v;
    }
    if (t->n_rows > 0 && !(tm > t->time[t->n_rows - 1]))
        return tlbf_error_set(err, TLBF_EPARSE,
                              "%s:%d: time %.10g is not after the previous row's %.10g", file,
                              lr->line, tm, t->time[t->n_rows - 1]);
    int rc = tlbf_table_append(t, tm, row, err);
    if (rc) return rc;
    t->line[t->n_rows - 1] = lr->line;
    return TLBF_OK;
}

static int read_rows(line_reader *lr, const char *file, int hint_rows, tlbf_table *t,
                     tlbf_error *err)
{
    int rc = TLBF_OK;
    if (hint_rows > 0) /* a hint only: a wrong or hostile nRows must not allocate gigabytes */
        rc = table_reserve(t, hint_rows < 1000000 ? hint_rows : 1000000, err);
    if (rc) return rc;
    /* rows remember their line, so later checks (tlbf_invdyn_run) can name it */
    t->line = malloc((size_t)(t->capacity > 0 ? t->capacity : 1) * sizeof *t->line);
    const int nf = t->n_cols + 1;
    char **fields = malloc((size_t)(nf + 1) * sizeof *fields);
    double *row = malloc((size_t)nf * sizeof *row);
    if (!t->line || !fields || !row)
        rc = tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", file);
    while (!rc && (rc = next_line(lr, err, file)) == 1)
        rc = is_blank(lr->buf) ? TLBF_OK : read_row(lr, file, fields, row, t, err);
    free(fields);
    free(row);
    return rc;
}

/* OpenSim's unit rule for files whose header does not settle it
 * (tlbf_io.h): sets h->in_degrees and returns the note to show, or NULL. */
static char *assumed_unit(const char *file, sto_header *h)
{
    const char *dot = strrchr(file, '.');
    const int is_mot = dot && strcmp(dot, ".mot") == 0;
    char buf[512];
    if (h->version < 1 && is_mot) {
        const int contradicted = h->has_in_degrees && !h->in_degrees;
        h->in_degrees = 1;
        snprintf(buf, sizeof buf,
                 "%s: angles read as degrees: the header has no version= line, so this is a "
                 "SIMM-era motion file, and OpenSim reads those in degrees%s",
                 file, contradicted ? " (its inDegrees=no is overridden, as OpenSim does)" : "");
    } else if (!h->has_in_degrees) {
        snprintf(buf, sizeof buf, "%s: angles read as radians: the header has no inDegrees line%s",
                 file, h->version < 1 ? " and the file is not a .mot" : "");
    } else {
        return NULL;
    }
    return dup_str(buf);
}

int tlbf_table_read(const char *path, tlbf_table *t, tlbf_error *err)
{
    memset(t, 0, sizeof *t);
    const char *file = path; /* messages name the path as given */
    int rc = tlbf_check_input_file(path, "motion file", err);
    if (rc) return rc;
    FILE *f = fopen(path, "r");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    line_reader lr = {f, NULL, 0, 0};
    sto_header h = {0};
    rc = read_header(&lr, file, &h, err);
    char *unit_note = rc ? NULL : assumed_unit(file, &h);
    if (!rc) rc = read_labels(&lr, file, &h, t, err);
    if (!rc) {
        t->version = h.version;
        t->unit_note = unit_note;
        unit_note = NULL;
    }
    free(unit_note);
    if (!rc) rc = read_rows(&lr, file, h.rows, t, err);
    free(h.name);
    free(lr.buf);
    fclose(f);
    if (rc < 0) tlbf_table_free(t);
    return rc < 0 ? rc : TLBF_OK;
}

/* ------------------------------------------------------------- writing */

/* nRows is written as a fixed-width field so the streaming writer can patch
 * it in place at close. */
#define NROWS_WIDTH 10

static int write_header(FILE *f, const char *name, long n_rows, int n_cols,
                        const char *const *labels, int in_degrees, long *nrows_offset)
{
    if (fprintf(f, "%s\nversion=1\n", (name && name[0]) ? name : "tlbf") < 0) return -1;
    if (nrows_offset) *nrows_offset = ftell(f);
    if (fprintf(f, "nRows=%-*ld\n", NROWS_WIDTH, n_rows) < 0) return -1;
    if (fprintf(f, "nColumns=%d\ninDegrees=%s\nendheader\ntime", n_cols + 1,
                in_degrees ? "yes" : "no") < 0)
        return -1;
    for (int c = 0; c < n_cols; ++c)
        if (fprintf(f, "\t%s", labels[c]) < 0) return -1;
    if (fputc('\n', f) == EOF) return -1;
    return 0;
}

static int write_row(FILE *f, double time, const double *row, int n_cols)
{
    char num[40];
    tlbf_format_double(time, num, sizeof num);
    if (fputs(num, f) == EOF) return -1;
    for (int c = 0; c < n_cols; ++c) {
        tlbf_format_double(row[c], num, sizeof num);
        if (fputc('\t', f) == EOF || fputs(num, f) == EOF) return -1;
    }
    return fputc('\n', f) == EOF ? -1 : 0;
}

static int check_labels(const char *path, int n_cols, const char *const *labels, tlbf_error *err)
{
    for (int c = 0; c < n_cols; ++c) {
        if (!labels || !labels[c] || !labels[c][0])
            return tlbf_error_set(err, TLBF_EINVAL, "%s: column %d has no label", path, c + 1);
        if (strpbrk(labels[c], "\t\n\r"))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: column label '%s' contains a tab or line break", path,
                                  labels[c]);
    }
    return TLBF_OK;
}

int tlbf_table_write(const char *path, const tlbf_table *t, tlbf_error *err)
{
    int rc = check_labels(path, t->n_cols, (const char *const *)t->labels, err);
    if (rc) return rc;
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    int bad = write_header(f, t->name, t->n_rows, t->n_cols, (const char *const *)t->labels,
                           t->in_degrees, NULL);
    /* a time-only table has no data array: no offset from NULL */
    for (int r = 0; !bad && r < t->n_rows; ++r)
        bad = write_row(f, t->time[r], t->n_cols ? t->data + (size_t)r * (size_t)t->n_cols : NULL,
                        t->n_cols);
    if (fclose(f) != 0) bad = 1;
    if (bad) return tlbf_error_set(err, TLBF_EIO, "%s: write failed: %s", path, strerror(errno));
    return TLBF_OK;
}

/* ------------------------------------------------------ streaming writer */

int tlbf_sto_writer_open(tlbf_sto_writer *w, const char *path, const char *name, int n_cols,
                         const char *const *labels, int in_degrees, tlbf_error *err)
{
    memset(w, 0, sizeof *w);
    if (n_cols < 0) return tlbf_error_set(err, TLBF_EINVAL, "%s: %d columns", path, n_cols);
    int rc = check_labels(path, n_cols, labels, err);
    if (rc) return rc;
    w->path = dup_str(path);
    if (!w->path) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    w->f = fopen(path, "w");
    if (!w->f) {
        rc = tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
        free(w->path);
        w->path = NULL;
        return rc;
    }
    if (write_header(w->f, name, 0, n_cols, labels, in_degrees, &w->nrows_offset) ||
        fflush(w->f) != 0 || w->nrows_offset < 0) {
        rc = tlbf_error_set(err, TLBF_EIO, "%s: write failed: %s", path, strerror(errno));
        fclose(w->f);
        free(w->path);
        memset(w, 0, sizeof *w);
        return rc;
    }
    w->n_cols = n_cols;
    return TLBF_OK;
}

int tlbf_sto_writer_row(tlbf_sto_writer *w, double time, const double *row, tlbf_error *err)
{
    if (!w->f) return tlbf_error_set(err, TLBF_EINVAL, "storage writer is not open");
    /* Flushed per row: a run that stops early keeps every row it produced.
     * Rows are few (one per output interval), so this costs nothing. */
    if (write_row(w->f, time, row, w->n_cols) || fflush(w->f) != 0)
        return tlbf_error_set(err, TLBF_EIO, "%s: write failed at row %ld: %s", w->path,
                              w->rows + 1, strerror(errno));
    w->rows++;
    return TLBF_OK;
}

int tlbf_sto_writer_close(tlbf_sto_writer *w, tlbf_error *err)
{
    if (!w->f) {
        free(w->path);
        w->path = NULL;
        return TLBF_OK;
    }
    int bad = 0;
    if (fseek(w->f, w->nrows_offset, SEEK_SET) != 0)
        bad = 1;
    else if (fprintf(w->f, "nRows=%-*ld", NROWS_WIDTH, w->rows) < 0)
        bad = 1;
    if (fclose(w->f) != 0) bad = 1;
    int rc = TLBF_OK;
    if (bad)
        rc = tlbf_error_set(err, TLBF_EIO, "%s: could not finish the file: %s", w->path,
                            strerror(errno));
    free(w->path);
    memset(w, 0, sizeof *w);
    return rc;
}

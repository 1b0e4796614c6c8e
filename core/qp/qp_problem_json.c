/* qp_problem_json.c - QPs in JSON with MATLAB quadprog's names (jansson).
 *
 *   {"H": [[2, 0], [0, 2]], "f": [-2, -5],
 *    "A": [[1, 2]], "b": [3], "Aeq": [[1, -1]], "beq": [0],
 *    "lb": [0, null], "ub": ["inf", 4]}
 *
 * Matrices are arrays of rows. H omitted means the identity, f omitted zero,
 * lb / ub omitted unbounded; a bound may be null or "inf" / "-inf". Numbers
 * may also be written as the strings "nan", "inf", "-inf" (JSON has no NaN):
 * NaN anywhere and infinities outside the bounds are rejected by validation.
 * Keys "name" and "comment" are ignored; any other key is an error. */
#include "qp_internal.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void tlbf_qp_owned_free(tlbf_qp_owned *o)
{
    if (!o) return;
    free(o->storage);
    memset(o, 0, sizeof *o);
}

static int number(json_t *v, double *out, const char *src, const char *what, tlbf_error *err)
{
    if (json_is_number(v)) {
        *out = json_number_value(v);
        return 0;
    }
    if (json_is_null(v) && (!strncmp(what, "lb", 2) || !strncmp(what, "ub", 2))) {
        *out = what[0] == 'l' ? -INFINITY : INFINITY;
        return 0;
    }
    if (json_is_string(v)) {
        const char *s = json_string_value(v);
        if (!strcasecmp(s, "nan")) {
            *out = NAN;
            return 0;
        }
        if (!strcasecmp(s, "inf") || !strcasecmp(s, "+inf") || !strcasecmp(s, "infinity")) {
            *out = INFINITY;
            return 0;
        }
        if (!strcasecmp(s, "-inf") || !strcasecmp(s, "-infinity")) {
            *out = -INFINITY;
            return 0;
        }
    }
    return tlbf_error_set(err, TLBF_EPARSE,
                          "%s: %s is not a number (use a number, or \"inf\", "
                          "\"-inf\", null for bounds)",
                          src, what);
}

/* a vector: sets *len; values into out (if not NULL) */
static int vec_len(json_t *v, const char *key, const char *src, int *len, tlbf_error *err)
{
    if (!json_is_array(v))
        return tlbf_error_set(err, TLBF_EPARSE, "%s: \"%s\" must be an array of numbers", src, key);
    *len = (int)json_array_size(v);
    return 0;
}

static int vec_read(json_t *v, const char *key, const char *src, double *out, tlbf_error *err)
{
    char what[64];
    for (size_t i = 0; i < json_array_size(v); ++i) {
        snprintf(what, sizeof what, "%s[%zu]", key, i);
        int rc = number(json_array_get(v, i), &out[i], src, what, err);
        if (rc) return rc;
    }
    return 0;
}

/* matrix as rows: sets rows/cols, checks that all rows have one length */
static int mat_shape(json_t *v, const char *key, const char *src, int *rows, int *cols,
                     tlbf_error *err)
{
    if (!json_is_array(v))
        return tlbf_error_set(err, TLBF_EPARSE, "%s: \"%s\" must be an array of rows", src, key);
    *rows = (int)json_array_size(v);
    *cols = -1;
    for (size_t i = 0; i < json_array_size(v); ++i) {
        json_t *r = json_array_get(v, i);
        if (!json_is_array(r))
            return tlbf_error_set(err, TLBF_EPARSE, "%s: row %zu of \"%s\" is not an array", src, i,
                                  key);
        int c = (int)json_array_size(r);
        if (*cols >= 0 && c != *cols)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: row %zu of \"%s\" has %d entries, row 0 has %d", src, i, key,
                                  c, *cols);
        *cols = c;
    }
    if (*cols < 0) *cols = 0;
    return 0;
}

static int mat_read(json_t *v, const char *key, const char *src, double *out, int ld,
                    tlbf_error *err)
{
    char what[64];
    for (size_t i = 0; i < json_array_size(v); ++i) {
        json_t *r = json_array_get(v, i);
        for (size_t j = 0; j < json_array_size(r); ++j) {
            snprintf(what, sizeof what, "%s[%zu][%zu]", key, i, j);
            int rc = number(json_array_get(r, j), &out[i + j * (size_t)ld], src, what, err);
            if (rc) return rc;
        }
    }
    return 0;
}

static int dim_agree(int *n, int got, const char *what, const char *first, const char *src,
                     tlbf_error *err, const char **named)
{
    if (*n < 0) {
        *n = got;
        *named = what;
        return 0;
    }
    if (got != *n)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: mismatched dimensions: %s gives %d variables but %s gives %d",
                              src, what, got, *named ? *named : first, *n);
    return 0;
}

/* A constraint block: matrix `mkey` (its rows into *rows, its columns, named
 * `cols_what` in messages, agreeing with n) and right-hand side `vkey` (one
 * entry per row); the matrix needs the vector. The same checks for A, b and
 * for Aeq, beq. */
static int constraint_shape(json_t *jm, json_t *jv, const char *mkey, const char *vkey,
                            const char *cols_what, const char *src, int *n, int *rows,
                            const char **named, tlbf_error *err)
{
    int rc, cols = 0, len = 0;
    if (jm) {
        if ((rc = mat_shape(jm, mkey, src, rows, &cols, err))) return rc;
        if (*rows > 0 && (rc = dim_agree(n, cols, cols_what, mkey, src, err, named))) return rc;
        if (!jv)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: \"%s\" given without \"%s\"", src, mkey,
                                  vkey);
    }
    if (jv) {
        if ((rc = vec_len(jv, vkey, src, &len, err))) return rc;
        if (len != *rows)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: mismatched dimensions: %s has %d rows but %s "
                                  "has %d entries",
                                  src, mkey, *rows, vkey, len);
    }
    return 0;
}

int tlbf_qp_parse_json(const char *text, const char *name, tlbf_qp_owned *out, tlbf_error *err)
{
    memset(out, 0, sizeof *out);
    const char *src = name ? name : "(qp json)";
    json_error_t je;
    json_t *root = json_loads(text, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d:%d: malformed JSON: %s", src, je.line,
                              je.column, je.text);
    int rc = 0;
    if (!json_is_object(root)) {
        rc = tlbf_error_set(err, TLBF_EPARSE,
                            "%s: the top level must be an object with keys H, f, "
                            "A, b, Aeq, beq, lb, ub",
                            src);
        goto done;
    }
    const char *key;
    json_t *val;
    json_object_foreach(root, key, val)
    {
        static const char *known[] = {"H",   "f",  "A",  "b",    "Aeq",
                                      "beq", "lb", "ub", "name", "comment"};
        int ok = 0;
        for (size_t k = 0; k < sizeof known / sizeof known[0]; ++k)
            ok |= !strcmp(key, known[k]);
        if (!ok) {
            rc = tlbf_error_set(err, TLBF_EPARSE,
                                "%s: unknown key \"%s\" (expected H, f, A, b, Aeq, "
                                "beq, lb, ub)",
                                src, key);
            goto done;
        }
    }
    json_t *jH = json_object_get(root, "H"), *jf = json_object_get(root, "f"),
           *jA = json_object_get(root, "A"), *jb = json_object_get(root, "b"),
           *jAeq = json_object_get(root, "Aeq"), *jbeq = json_object_get(root, "beq"),
           *jlb = json_object_get(root, "lb"), *jub = json_object_get(root, "ub");
    int n = -1, hr = 0, hc = 0, ar = 0, er = 0, fl = 0, lbl = 0, ubl = 0;
    const char *named = NULL;
    if (jf &&
        ((rc = vec_len(jf, "f", src, &fl, err)) ||
         (rc = dim_agree(&n, fl, "f", "f", src, err, &named))))
        goto done;
    if (jH) {
        if ((rc = mat_shape(jH, "H", src, &hr, &hc, err))) goto done;
        if (hr != hc) {
            rc = tlbf_error_set(err, TLBF_EINVAL,
                                "%s: mismatched dimensions: H is %d x %d, not square", src, hr, hc);
            goto done;
        }
        if ((rc = dim_agree(&n, hr, "H", "H", src, err, &named))) goto done;
    }
    if ((rc = constraint_shape(jA, jb, "A", "b", "the columns of A", src, &n, &ar, &named, err)) ||
        (rc = constraint_shape(jAeq, jbeq, "Aeq", "beq", "the columns of Aeq", src, &n, &er, &named,
                               err)))
        goto done;
    if (jlb && !json_is_null(jlb) &&
        ((rc = vec_len(jlb, "lb", src, &lbl, err)) ||
         (rc = dim_agree(&n, lbl, "lb", "lb", src, err, &named))))
        goto done;
    if (jub && !json_is_null(jub) &&
        ((rc = vec_len(jub, "ub", src, &ubl, err)) ||
         (rc = dim_agree(&n, ubl, "ub", "ub", src, err, &named))))
        goto done;
    if (n <= 0) {
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "%s: no variables: give at least one of f, H, A, Aeq, lb, "
                            "ub with a nonzero size",
                            src);
        goto done;
    }
    size_t total = (size_t)n * n + n + (size_t)ar * n + ar + (size_t)er * n + er + 2 * (size_t)n;
    double *st = qp_calloc(total, sizeof(double), err);
    if (!st) {
        rc = TLBF_ENOMEM;
        goto done;
    }
    out->storage = st;
    tlbf_qp_problem *p = &out->p;
    double *H = st, *f = H + (size_t)n * n, *A = f + n, *b = A + (size_t)ar * n, *Aeq = b + ar,
           *beq = Aeq + (size_t)er * n, *lb = beq + er, *ub = lb + n;
    p->n = n;
    p->m_ineq = ar;
    p->m_eq = er;
    p->ldh = n;
    p->lda = ar > 0 ? ar : 1;
    p->ldaeq = er > 0 ? er : 1;
    if (jH && (rc = mat_read(jH, "H", src, H, n, err))) goto done;
    p->H = jH ? H : NULL;
    if (jf && (rc = vec_read(jf, "f", src, f, err))) goto done;
    p->f = f;
    if (ar > 0) {
        if ((rc = mat_read(jA, "A", src, A, ar, err)) || (rc = vec_read(jb, "b", src, b, err)))
            goto done;
        p->A = A;
        p->b = b;
    }
    if (er > 0) {
        if ((rc = mat_read(jAeq, "Aeq", src, Aeq, er, err)) ||
            (rc = vec_read(jbeq, "beq", src, beq, err)))
            goto done;
        p->Aeq = Aeq;
        p->beq = beq;
    }
    for (int j = 0; j < n; ++j) {
        lb[j] = -INFINITY;
        ub[j] = INFINITY;
    }
    if (lbl && (rc = vec_read(jlb, "lb", src, lb, err))) goto done;
    if (ubl && (rc = vec_read(jub, "ub", src, ub, err))) goto done;
    p->lb = lb;
    p->ub = ub;
    if ((rc = tlbf_qp_validate(p, err))) tlbf_error_prefix(err, "%s: ", src);
done:
    json_decref(root);
    if (rc) tlbf_qp_owned_free(out);
    return rc;
}

int tlbf_qp_read_json(const char *path, tlbf_qp_owned *out, tlbf_error *err)
{
    memset(out, 0, sizeof *out);
    int rc = tlbf_check_input_file(path, "QP problem file", err);
    if (rc) return rc;
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open the QP file", path);
    if (fseek(f, 0, SEEK_END) != 0) {
        fclose(f);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot read", path);
    }
    long size = ftell(f);
    rewind(f);
    if (size < 0 || size > (1L << 30)) {
        fclose(f);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot read (size %ld)", path, size);
    }
    char *text = malloc((size_t)size + 1);
    if (!text) {
        fclose(f);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    }
    size_t got = fread(text, 1, (size_t)size, f);
    fclose(f);
    text[got] = '\0';
    rc = tlbf_qp_parse_json(text, path, out, err);
    free(text);
    return rc;
}

static void write_num(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.17g", v);
    else if (isnan(v))
        fprintf(f, "\"nan\"");
    else
        fprintf(f, v > 0 ? "\"inf\"" : "\"-inf\"");
}

static void write_rows(FILE *f, const char *key, const double *M, int rows, int cols, int ld)
{
    fprintf(f, "  \"%s\": [", key);
    for (int i = 0; i < rows; ++i) {
        fprintf(f, "%s[", i ? ",\n    " : "");
        for (int j = 0; j < cols; ++j) {
            if (j) fputs(", ", f);
            write_num(f, M[i + (size_t)j * ld]);
        }
        fputc(']', f);
    }
    fputs("]", f);
}

static void write_vec(FILE *f, const char *key, const double *v, int n)
{
    fprintf(f, "  \"%s\": [", key);
    for (int i = 0; i < n; ++i) {
        if (i) fputs(", ", f);
        write_num(f, v[i]);
    }
    fputs("]", f);
}

int tlbf_qp_write_json(const char *path, const tlbf_qp_problem *p, tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc) return rc;
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path);
    fputs("{\n", f);
    int first = 1;
#define SEP()                                                                                      \
    do {                                                                                           \
        if (!first) fputs(",\n", f);                                                               \
        first = 0;                                                                                 \
    } while (0)
    if (p->H) {
        SEP();
        write_rows(f, "H", p->H, p->n, p->n, p->ldh);
    }
    if (p->f) {
        SEP();
        write_vec(f, "f", p->f, p->n);
    }
    if (p->m_ineq > 0) {
        SEP();
        write_rows(f, "A", p->A, p->m_ineq, p->n, p->lda);
        SEP();
        write_vec(f, "b", p->b, p->m_ineq);
    }
    if (p->m_eq > 0) {
        SEP();
        write_rows(f, "Aeq", p->Aeq, p->m_eq, p->n, p->ldaeq);
        SEP();
        write_vec(f, "beq", p->beq, p->m_eq);
    }
    if (p->lb) {
        SEP();
        write_vec(f, "lb", p->lb, p->n);
    }
    if (p->ub) {
        SEP();
        write_vec(f, "ub", p->ub, p->n);
    }
    if (first) {
        /* a problem with nothing but the identity: state n through lb */
        fprintf(f, "  \"lb\": [");
        for (int j = 0; j < p->n; ++j)
            fprintf(f, "%snull", j ? ", " : "");
        fprintf(f, "]");
    }
#undef SEP
    fputs("\n}\n", f);
    if (fclose(f) != 0) return tlbf_error_set(err, TLBF_EIO, "%s: write failed", path);
    return 0;
}

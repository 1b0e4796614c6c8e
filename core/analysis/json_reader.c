/* json_reader.c - the shared layer of core/analysis's JSON-file readers
 * (json_reader_internal.h). jansson parses; the line of a key is found in the
 * text, as jansson keeps no positions for values. */
#include "json_reader_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int json_reader_line(const json_reader *r, const char *key)
{
    if (!key || !r->text) return 0;
    char needle[160];
    snprintf(needle, sizeof needle, "\"%s\"", key);
    const char *hit = strstr(r->from ? r->from : r->text, needle);
    if (!hit) return 0;
    int line = 1;
    for (const char *p = r->text; p < hit; ++p)
        line += *p == '\n';
    return line;
}

int json_reader_fail(json_reader *r, const char *key, const char *fmt, ...)
{
    char msg[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int line = json_reader_line(r, key);
    if (line > 0) return tlbf_error_set(r->err, TLBF_EINVAL, "%.200s:%d: %s", r->src, line, msg);
    return tlbf_error_set(r->err, TLBF_EINVAL, "%.200s: %s", r->src, msg);
}

int json_reader_check_keys(json_reader *r, json_t *obj, const char *what,
                           const char *const *allowed)
{
    const char *key;
    json_t *v;
    json_object_foreach(obj, key, v)
    {
        int ok = 0;
        for (int i = 0; allowed[i]; ++i)
            ok |= strcmp(key, allowed[i]) == 0;
        if (!ok) return json_reader_fail(r, key, "%s: unknown key \"%s\"", what, key);
    }
    return 0;
}

int json_reader_number(json_reader *r, json_t *v, const char *key, const char *what, double limit,
                       double *out)
{
    if (!json_is_number(v)) return json_reader_fail(r, key, "%s: expected a number", what);
    *out = json_number_value(v);
    if (!isfinite(*out) || fabs(*out) > limit)
        return json_reader_fail(r, key, "%s: %g is out of range", what, *out);
    return 0;
}

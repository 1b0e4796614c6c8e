/* model_json_file.c - the native model format at the file level
 * (docs/model-format.md): variants and their bases, parsing through jansson,
 * validation, the entry points, and tlbf_model_read's dispatch by
 * extension. The elements are read by model_json_read.c. */
#include "model_json_common.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Metadata: an object of strings; entries of `shared` first, then the model's
 * own (replacing a shared entry of the same key in place). */
static int read_metadata(rd *r, const json_t *meta, const char *path)
{
    if (!meta) return TLBF_OK;
    int rc = mj_need_object(r, meta, path);
    if (rc) return rc;
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)meta, key, v)
    {
        if (!json_is_string(v)) {
            char got[80];
            mj_describe(v, got, sizeof got);
            return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be a string, not %s", path, key, got);
        }
        int found = -1;
        for (int i = 0; i < r->d->n_metadata; ++i)
            if (strcmp(r->d->metadata_keys[i], key) == 0) found = i;
        if (found >= 0) {
            char *s = tlbf_strdup(json_string_value(v));
            if (!s) return mj_rfail(r, TLBF_ENOMEM, "out of memory");
            free(r->d->metadata_values[found]);
            r->d->metadata_values[found] = s;
        } else if ((rc = tlbf_model_add_metadata(r->d, key, json_string_value(v), r->err)) < 0) {
            return rc;
        }
    }
    return TLBF_OK;
}

static const char *const model_keys[] = {
    "format",      "name",      "ground",       "gravity", "metadata", "bodies", "joints",
    "coordinates", "couplings", "wrap_objects", "muscles", "meshes",   NULL};

/* One model object (a variant already merged with its base). */
static int read_model(rd *r, const json_t *m, const json_t *shared_meta, const char *default_name)
{
    int rc = mj_need_object(r, m, "the model");
    if (rc) return rc;
    if ((rc = mj_check_keys(r, m, model_keys, "model"))) return rc;
    const char *name, *ground, *format;
    if ((rc = mj_get_str(r, m, "format", &format, 0, NULL, "model")) ||
        (rc = mj_get_str(r, m, "name", &name, 0, default_name, "model")) ||
        (rc = mj_get_str(r, m, "ground", &ground, 0, "ground", "model")))
        return rc;
    if (format && strcmp(format, "tlbf-model-1") != 0)
        return mj_rfail(r, TLBF_EUNSUPPORTED,
                        "format '%s' is not supported (this reader knows tlbf-model-1)", format);
    if ((rc = tlbf_model_desc_init(r->d, name ? name : "", r->err))) return rc;
    free(r->d->source);
    r->d->source = tlbf_strdup(r->source);
    if (!r->d->source) return mj_rfail(r, TLBF_ENOMEM, "out of memory");
    if (strcmp(ground, "ground") != 0) {
        char *g = tlbf_strdup(ground);
        if (!g) return mj_rfail(r, TLBF_ENOMEM, "out of memory");
        free(r->d->bodies[0].name);
        r->d->bodies[0].name = g;
    }
    /* absent gravity: the description's default (tlbf_model_desc_init) */
    if ((rc = mj_get_vec(r, m, "gravity", r->d->gravity, 3, 0, r->d->gravity, "model")) ||
        (rc = read_metadata(r, shared_meta, "metadata")) ||
        (rc = read_metadata(r, json_object_get(m, "metadata"), "metadata")) ||
        (rc = mj_read_bodies(r, m)) || (rc = mj_read_coordinates(r, m)) ||
        (rc = mj_read_joints(r, m)) || (rc = mj_read_couplings(r, m)) ||
        (rc = mj_read_wrap_objects(r, m)) || (rc = mj_read_muscles(r, m)) ||
        (rc = mj_read_meshes(r, m)))
        return rc;
    return TLBF_OK;
}

/* The merged object of variant `name`: its base's (recursively), with each of
 * the variant's top-level keys replacing the base's, and metadata merged by
 * key. Returns a new reference or NULL with the error set. */
static json_t *resolve_variant(rd *r, const json_t *variants, const char *name, int depth)
{
    const json_t *v = json_object_get(variants, name);
    if (!v) {
        mj_rfail(r, TLBF_EINVAL, "no variant '%s'", name);
        return NULL;
    }
    if (!json_is_object(v)) {
        mj_rfail(r, TLBF_EINVAL, "variants: '%s' must be an object", name);
        return NULL;
    }
    if (depth > (int)json_object_size(variants)) {
        mj_rfail(r, TLBF_EINVAL, "variants: the 'base' chain of '%s' is cyclic", name);
        return NULL;
    }
    const json_t *bv = json_object_get(v, "base");
    json_t *out;
    if (bv) {
        if (!json_is_string(bv)) {
            mj_rfail(r, TLBF_EINVAL, "variants: '%s': 'base' must be the name of another variant",
                     name);
            return NULL;
        }
        out = resolve_variant(r, variants, json_string_value(bv), depth + 1);
        if (!out) return NULL;
    } else {
        out = json_object();
        if (!out) {
            mj_rfail(r, TLBF_ENOMEM, "out of memory");
            return NULL;
        }
    }
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)v, key, val)
    {
        if (strcmp(key, "base") == 0) continue;
        int rc;
        json_t *old = json_object_get(out, key);
        if (strcmp(key, "metadata") == 0 && json_is_object(old) && json_is_object(val)) {
            json_t *merged = json_deep_copy(old);
            rc =
                !merged || json_object_update(merged, val) || json_object_set_new(out, key, merged);
        } else {
            rc = json_object_set(out, key, val);
        }
        if (rc) {
            json_decref(out);
            mj_rfail(r, TLBF_ENOMEM, "out of memory");
            return NULL;
        }
    }
    return out;
}

static int parse_text(const char *text, size_t len, const char *source, json_t **root,
                      tlbf_error *err)
{
    json_error_t je;
    *root = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_INT_AS_REAL, &je);
    if (!*root) {
        if (je.line > 0)
            return tlbf_error_set(err, TLBF_EPARSE, "%.400s:%d:%d: %.500s", source, je.line,
                                  je.column, je.text);
        return tlbf_error_set(err, TLBF_EPARSE, "%.400s: %.500s", source, je.text);
    }
    if (!json_is_object(*root)) {
        json_decref(*root);
        *root = NULL;
        return tlbf_error_set(err, TLBF_EPARSE, "%.400s: the top level must be a JSON object",
                              source);
    }
    return TLBF_OK;
}

/* Rewrite every "bodies[N]" (N >= 1) in msg as "bodies[N-1]". */
static void renumber_bodies(char *msg, size_t size)
{
    char out[TLBF_ERROR_MESSAGE_SIZE];
    size_t o = 0;
    const char *p = msg;
    while (*p && o + 1 < sizeof out) {
        if (strncmp(p, "bodies[", 7) == 0 && isdigit((unsigned char)p[7])) {
            char *end;
            long n = strtol(p + 7, &end, 10);
            if (*end == ']' && n >= 1) {
                int w = snprintf(out + o, sizeof out - o, "bodies[%ld]", n - 1);
                if (w < 0 || (size_t)w >= sizeof out - o) break;
                o += (size_t)w;
                p = end + 1;
                continue;
            }
        }
        out[o++] = *p++;
    }
    out[o] = '\0';
    if (o >= size) o = size - 1;
    memcpy(msg, out, o);
    msg[o] = '\0';
}

static int read_root(const json_t *root, const char *source, const char *variant,
                     tlbf_model_desc *d, tlbf_error *err)
{
    rd r;
    memset(&r, 0, sizeof r);
    r.source = source;
    r.d = d;
    r.err = err;
    memset(d, 0, sizeof *d);
    const json_t *variants = json_object_get(root, "variants");
    int rc;
    if (!variants) {
        if (variant && variant[0]) {
            rc = mj_rfail(&r, TLBF_EINVAL, "variant '%s' requested, but the file has no variants",
                          variant);
        } else {
            rc = read_model(&r, root, NULL, NULL);
        }
    } else {
        static const char *const top[] = {"format", "variants", "default_variant", "metadata",
                                          NULL};
        const char *def = NULL, *format = NULL;
        if ((rc = mj_need_object(&r, variants, "variants")) ||
            (rc = mj_check_keys(&r, root, top, "top level")) ||
            (rc = mj_get_str(&r, root, "default_variant", &def, 0, NULL, "top level")) ||
            (rc = mj_get_str(&r, root, "format", &format, 0, NULL, "top level")))
            goto done;
        if (format && strcmp(format, "tlbf-model-1") != 0) {
            rc = mj_rfail(&r, TLBF_EUNSUPPORTED,
                          "format '%s' is not supported (this reader knows tlbf-model-1)", format);
            goto done;
        }
        if (json_object_size(variants) == 0) {
            rc = mj_rfail(&r, TLBF_EINVAL, "'variants' is empty");
            goto done;
        }
        const char *pick = variant && variant[0] ? variant : def;
        if (!pick) {
            if (json_object_size(variants) == 1) {
                void *it = json_object_iter((json_t *)variants);
                pick = json_object_iter_key(it);
            } else {
                rc = mj_rfail(&r, TLBF_EINVAL,
                              "the file has %zu variants and no 'default_variant': choose one",
                              json_object_size(variants));
                goto done;
            }
        }
        if (def && !json_object_get(variants, def)) {
            rc = mj_rfail(&r, TLBF_EINVAL, "default_variant '%s' is not one of the variants", def);
            goto done;
        }
        if (!json_object_get(variants, pick)) {
            char list[400] = "";
            size_t len = 0;
            const char *key;
            json_t *val;
            json_object_foreach((json_t *)variants, key, val)
            {
                (void)val;
                int w = snprintf(list + len, sizeof list - len, "%s%s", len ? ", " : "", key);
                if (w < 0 || (size_t)w >= sizeof list - len) break;
                len += (size_t)w;
            }
            rc = mj_rfail(&r, TLBF_EINVAL, "no variant '%s' (the file has: %s)", pick, list);
            goto done;
        }
        json_t *merged = resolve_variant(&r, variants, pick, 0);
        if (!merged) {
            rc = err ? err->code : TLBF_EINVAL;
            goto done;
        }
        snprintf(r.prefix, sizeof r.prefix, "variant '%.100s': ", pick);
        rc = read_model(&r, merged, json_object_get(root, "metadata"), pick);
        json_decref(merged);
    }
done:
    free(r.coord_has_range);
    free(r.coord_has_motion);
    if (rc == TLBF_OK) {
        /* zero-mass moving bodies are for the compiler to judge (tlbf_system) */
        rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, err);
        if (rc && err) {
            /* validation counts the implicit ground as bodies[0]: give the
             * index in the file's "bodies" array instead */
            renumber_bodies(err->message, sizeof err->message);
            /* validation names the source already; add the variant */
            if (r.prefix[0]) {
                char msg[TLBF_ERROR_MESSAGE_SIZE];
                memcpy(msg, err->message, sizeof msg);
                size_t sl = strlen(source);
                if (strncmp(msg, source, sl) == 0 && msg[sl] == ':')
                    tlbf_error_set(err, rc, "%.300s: %.150s%.560s", source, r.prefix, msg + sl + 2);
            }
        }
    }
    if (rc != TLBF_OK) tlbf_model_desc_free(d);
    return rc;
}

static int slurp(const char *path, char **text, size_t *len, tlbf_error *err)
{
    int rc = tlbf_check_input_file(path, "model file", err);
    if (rc) return rc;
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap) break;
        char *nb = realloc(buf, cap * 2);
        if (!nb) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = nb;
        cap *= 2;
    }
    const int bad = ferror(f), read_errno = errno;
    fclose(f);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    if (bad) {
        free(buf);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot read: %s", path, strerror(read_errno));
    }
    *text = buf;
    *len = n;
    return TLBF_OK;
}

int tlbf_model_read_json_string(const char *text, const char *source_name, const char *variant,
                                tlbf_model_desc *d, tlbf_error *err)
{
    if (!text || !d) return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    const char *src = source_name && source_name[0] ? source_name : "(string)";
    json_t *root;
    int rc = parse_text(text, strlen(text), src, &root, err);
    if (rc) {
        memset(d, 0, sizeof *d);
        return rc;
    }
    rc = read_root(root, src, variant, d, err);
    json_decref(root);
    return rc;
}

int tlbf_model_read_json(const char *path, const char *variant, tlbf_model_desc *d, tlbf_error *err)
{
    if (!path || !d) return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    memset(d, 0, sizeof *d);
    char *text;
    size_t len;
    int rc = slurp(path, &text, &len, err);
    if (rc) return rc;
    json_t *root;
    rc = parse_text(text, len, path, &root, err);
    free(text);
    if (rc) return rc;
    rc = read_root(root, path, variant, d, err);
    json_decref(root);
    return rc;
}

int tlbf_model_json_variants(const char *path, char ***names, int *count, tlbf_error *err)
{
    if (!path || !names || !count)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    *names = NULL;
    *count = 0;
    char *text;
    size_t len;
    int rc = slurp(path, &text, &len, err);
    if (rc) return rc;
    json_t *root;
    rc = parse_text(text, len, path, &root, err);
    free(text);
    if (rc) return rc;
    const json_t *variants = json_object_get(root, "variants");
    if (variants && !json_is_object(variants)) {
        json_decref(root);
        return tlbf_error_set(err, TLBF_EINVAL, "%s: 'variants' must be an object", path);
    }
    const size_t n = variants ? json_object_size(variants) : 0;
    if (n > 0) {
        char **out = calloc(n, sizeof *out);
        if (!out) {
            json_decref(root);
            return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
        }
        int k = 0;
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)variants, key, val)
        {
            (void)val;
            out[k] = tlbf_strdup(key);
            if (!out[k]) {
                for (int i = 0; i < k; ++i)
                    free(out[i]);
                free(out);
                json_decref(root);
                return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
            }
            ++k;
        }
        *names = out;
        *count = k;
    }
    json_decref(root);
    return TLBF_OK;
}

/* ============================================================== dispatch */

static int ends_with_ci(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    if (n < m) return 0;
    for (size_t i = 0; i < m; ++i)
        if (tolower((unsigned char)s[n - m + i]) != tolower((unsigned char)suffix[i])) return 0;
    return 1;
}

int tlbf_model_read(const char *path, const char *variant, const tlbf_osim_options *opt,
                    tlbf_model_desc *d, tlbf_notes *notes, tlbf_error *err)
{
    if (!path || !d) return tlbf_error_set(err, TLBF_EINVAL, "model: NULL argument");
    if (ends_with_ci(path, ".osim")) {
        if (variant && variant[0])
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: OpenSim files have no variants ('%s' requested)", path,
                                  variant);
        int rc = tlbf_model_read_osim(path, opt, d, notes, err);
        if (rc) return rc;
        /* the same structural checks as a native file gets */
        rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, err);
        if (rc) tlbf_model_desc_free(d);
        return rc;
    }
    return tlbf_model_read_json(path, variant, d, err);
}

/* test_robust_model.c - the model readers against hostile input: numbers
 * that strtod takes but are not decimal (hex, inf, nan), document versions,
 * coordinate defaults outside their ranges, folders and unreadable files
 * given as models, `tlbf convert` on a model the native reader would refuse
 * or onto its own input; plus the shared helpers the readers now use
 * (tlbf_same_file, tlbf_check_input_file, the joint-name table, the
 * builders' defaults). Every failure asserts the exact code and the message
 * text, including the file as the caller spelled it. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_model.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* A one-body OpenSim 3 model; MASS, DEFAULT, RANGE, CLAMPED and VERSION are
 * substituted. Line 4 holds the mass, line 9 the default value. */
static const char osim_template[] =
    "<?xml version=\"1.0\"?>\n"                                                   /* 1 */
    "<OpenSimDocument Version=\"VERSION\"><Model name=\"m\"><BodySet><objects>\n" /* 2 */
    "<Body name=\"ground\"/>\n"                                                   /* 3 */
    "<Body name=\"b\"><mass>MASS</mass><inertia_xx>0.1</inertia_xx>\n"            /* 4 */
    "<inertia_yy>0.1</inertia_yy><inertia_zz>0.1</inertia_zz>\n"                  /* 5 */
    "<Joint><PinJoint name=\"j\"><parent_body>ground</parent_body>\n"             /* 6 */
    "<CoordinateSet><objects>\n"                                                  /* 7 */
    "<Coordinate name=\"q\">\n"                                                   /* 8 */
    "<default_value>DEFAULT</default_value>\n"                                    /* 9 */
    "<range>RANGE</range><clamped>CLAMPED</clamped>\n"                            /* 10 */
    "</Coordinate></objects></CoordinateSet></PinJoint></Joint></Body>\n"         /* 11 */
    "</objects></BodySet></Model></OpenSimDocument>\n";                           /* 12 */

/* The template with each "KEY" replaced (keys: MASS DEFAULT RANGE CLAMPED
 * VERSION); values NULL keep the defaults 1, 0, "-1 1", false, 30000. */
static char *osim_text(const char *mass, const char *def, const char *range, const char *clamped,
                       const char *version)
{
    const char *keys[5] = {"MASS", "DEFAULT", "RANGE", "CLAMPED", "VERSION"};
    const char *vals[5] = {mass ? mass : "1", def ? def : "0", range ? range : "-1 1",
                           clamped ? clamped : "false", version ? version : "30000"};
    char *out = malloc(4096);
    assert_non_null(out);
    size_t o = 0;
    for (const char *p = osim_template; *p;) {
        int hit = -1;
        for (int k = 0; k < 5 && hit < 0; ++k)
            if (strncmp(p, keys[k], strlen(keys[k])) == 0) hit = k;
        if (hit >= 0) {
            size_t n = strlen(vals[hit]);
            assert_true(o + n < 4096);
            memcpy(out + o, vals[hit], n);
            o += n;
            p += strlen(keys[hit]);
        } else {
            assert_true(o + 1 < 4096);
            out[o++] = *p++;
        }
    }
    out[o] = '\0';
    return out;
}

static int read_osim_text(const char *text, tlbf_model_desc *d, tlbf_notes *n, tlbf_error *err)
{
    tlbf_error_clear(err);
    return tlbf_model_read_osim_memory(text, strlen(text), "dir/mem.osim", NULL, d, n, err);
}

/* The read fails with `code` and the message equals `message` exactly. */
static void osim_fails(const char *text, int code, const char *message)
{
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    print_message("-> %s\n", err.message);
    assert_int_equal(rc, code);
    assert_int_equal(err.code, code);
    assert_string_equal(err.message, message);
    assert_null(d.bodies);
    assert_int_equal(n.count, 0);
}

static char *write_file(const char *name, const char *text)
{
    char *path = malloc(4096);
    assert_non_null(path);
    snprintf(path, 4096, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fputs(text, f) >= 0, 1);
    assert_int_equal(fclose(f), 0);
    return path;
}

/* ----------------------------------------------------- decimal numbers */

static void test_osim_numbers_are_decimal(void **state)
{
    (void)state;
    /* strtod reads "0x10" as 16, "inf" and "nan" as such: all refused */
    static const struct {
        const char *mass;
        int code;
        const char *message;
    } bad[] = {
        {"0x10", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '0x10': '0x10' is not a decimal number"},
        {"0X1p4", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '0X1p4': '0X1p4' is not a decimal number"},
        {"inf", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is 'inf': 'inf' is not a decimal number"},
        {"-Infinity", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '-Infinity': '-Infinity' is not a decimal "
         "number"},
        {"nan", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is 'nan': 'nan' is not a decimal number"},
        {"1.5kg", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '1.5kg': '1.5kg' is not a decimal number"},
        {"1e", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '1e': '1e' is not a decimal number"},
        {".", TLBF_EPARSE,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '.': '.' is not a decimal number"},
        {"", TLBF_EPARSE, "dir/mem.osim:4: <mass> of <Body> 'b' is ''; it needs 1 number"},
        {"1 2", TLBF_EPARSE, "dir/mem.osim:4: <mass> of <Body> 'b' is '1 2'; it needs 1 number"},
        {"1e999", TLBF_ENUMERIC,
         "dir/mem.osim:4: <mass> of <Body> 'b' is '1e999': not a finite number"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char *text = osim_text(bad[i].mass, NULL, NULL, NULL, NULL);
        osim_fails(text, bad[i].code, bad[i].message);
        free(text);
    }
    /* a bad token inside a list names the token */
    char *text = osim_text(NULL, NULL, "-1 0x1", NULL, NULL);
    osim_fails(
        text, TLBF_EPARSE,
        "dir/mem.osim:10: <range> of <Coordinate> 'q' is '-1 0x1': '0x1' is not a decimal number");
    free(text);
    /* decimal spellings are read exactly as strtod reads them */
    static const struct {
        const char *mass;
        double value;
    } good[] = {{"16", 16.0}, {"+2.5e-1", 0.25}, {".5", 0.5},
                {"5.", 5.0},  {" 3E+2 ", 300.0}, {"1.0000000000000002", 1.0000000000000002}};
    for (size_t i = 0; i < sizeof good / sizeof good[0]; ++i) {
        text = osim_text(good[i].mass, NULL, NULL, NULL, NULL);
        tlbf_model_desc d;
        tlbf_notes n;
        tlbf_error err;
        int rc = read_osim_text(text, &d, &n, &err);
        if (rc) fail_msg("mass '%s': %s", good[i].mass, err.message);
        assert_int_equal(d.n_bodies, 2);
        assert_true(d.bodies[1].mass == good[i].value);
        tlbf_notes_free(&n);
        tlbf_model_desc_free(&d);
        free(text);
    }
}

/* Native JSON numbers are JSON's own grammar (jansson): hex is a syntax
 * error with line and column, a number in a string is refused by name. */
static void test_json_numbers(void **state)
{
    (void)state;
    static const struct {
        const char *mass;
        int code;
        const char *message;
    } bad[] = {
        {"\"0x10\"", TLBF_ENUMERIC,
         "dir/m.json: bodies[0] 'b': 'mass' must be a finite number, not the string \"0x10\" "
         "(JSON has no NaN or infinity)"},
        {"\"nan\"", TLBF_ENUMERIC,
         "dir/m.json: bodies[0] 'b': 'mass' must be a finite number, not the string \"nan\" "
         "(JSON has no NaN or infinity)"},
        {"\"\"", TLBF_ENUMERIC,
         "dir/m.json: bodies[0] 'b': 'mass' must be a finite number, not the string \"\" "
         "(JSON has no NaN or infinity)"},
        {"0x10", TLBF_EPARSE, "dir/m.json:1:36: '}' expected near 'x'"},
        {"1.5kg", TLBF_EPARSE, "dir/m.json:1:39: '}' expected near 'kg'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char text[512];
        snprintf(text, sizeof text, "{\"bodies\": [{\"name\": \"b\", \"mass\": %s}]}", bad[i].mass);
        tlbf_model_desc d;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_model_read_json_string(text, "dir/m.json", NULL, &d, &err);
        print_message("-> %s\n", err.message);
        assert_int_equal(rc, bad[i].code);
        assert_string_equal(err.message, bad[i].message);
        assert_null(d.bodies);
    }
}

/* ------------------------------------------------------------- versions */

static void test_osim_version(void **state)
{
    (void)state;
    static const struct {
        const char *version;
        int code;
        const char *message;
    } bad[] = {
        {"abc", TLBF_EPARSE,
         "dir/mem.osim:2: <OpenSimDocument> Version 'abc' is not a number (10902 to 40000 are "
         "read)"},
        {"30000x", TLBF_EPARSE,
         "dir/mem.osim:2: <OpenSimDocument> Version '30000x' is not a number (10902 to 40000 are "
         "read)"},
        {"", TLBF_EPARSE,
         "dir/mem.osim:2: <OpenSimDocument> Version '' is not a number (10902 to 40000 are read)"},
        {"-30000", TLBF_EPARSE,
         "dir/mem.osim:2: <OpenSimDocument> Version '-30000' is not a number (10902 to 40000 are "
         "read)"},
        {"10901", TLBF_EUNSUPPORTED,
         "dir/mem.osim:2: <OpenSimDocument> Version 10901 is outside the versions this reader "
         "knows "
         "(10902 to 40000)"},
        {"40001", TLBF_EUNSUPPORTED,
         "dir/mem.osim:2: <OpenSimDocument> Version 40001 is outside the versions this reader "
         "knows "
         "(10902 to 40000)"},
        {"99999999999", TLBF_EUNSUPPORTED,
         "dir/mem.osim:2: <OpenSimDocument> Version 99999999999 is outside the versions this "
         "reader "
         "knows (10902 to 40000)"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char *text = osim_text(NULL, NULL, NULL, NULL, bad[i].version);
        osim_fails(text, bad[i].code, bad[i].message);
        free(text);
    }
    /* the two ends of the range read, and the version is kept as metadata */
    const char *ok[2] = {"10902", "40000"};
    for (int i = 0; i < 2; ++i) {
        char *text = osim_text(NULL, NULL, NULL, NULL, ok[i]);
        tlbf_model_desc d;
        tlbf_notes n;
        tlbf_error err;
        assert_int_equal(read_osim_text(text, &d, &n, &err), 0);
        int found = 0;
        for (int k = 0; k < d.n_metadata; ++k)
            found |= !strcmp(d.metadata_keys[k], "opensim_document_version") &&
                !strcmp(d.metadata_values[k], ok[i]);
        assert_true(found);
        tlbf_notes_free(&n);
        tlbf_model_desc_free(&d);
        free(text);
    }
}

/* ------------------------------------------------- defaults outside range */

static void test_osim_default_outside_range(void **state)
{
    (void)state;
    char *text = osim_text(NULL, "2", "-1 1", "false", NULL);
    osim_fails(text, TLBF_EINVAL,
               "dir/mem.osim:9: coordinate 'q': default_value 2 is outside its range [-1, 1]");
    free(text);
    /* clamped (the range enforced) changes nothing: the model would start
     * outside its own range */
    text = osim_text(NULL, "-1.5", "-1 1", "true", NULL);
    osim_fails(text, TLBF_EINVAL,
               "dir/mem.osim:9: coordinate 'q': default_value -1.5 is outside its range [-1, 1]");
    free(text);
    /* just above the tolerance (1e-6 of the width 2) is still an error */
    text = osim_text(NULL, "1.0000021", "-1 1", "false", NULL);
    osim_fails(
        text, TLBF_EINVAL,
        "dir/mem.osim:9: coordinate 'q': default_value 1.0000021 is outside its range [-1, 1]");
    free(text);
    /* a miss by rounding (as MoBL 2016's elbow_flexion) is clamped with a note */
    text = osim_text(NULL, "1.000000001", "-1 1", "false", NULL);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    assert_int_equal(read_osim_text(text, &d, &n, &err), 0);
    assert_true(d.coords[0].default_value == 1.0);
    assert_int_equal(n.count, 1);
    assert_string_equal(n.lines[0],
                        "dir/mem.osim:9: coordinate 'q': default_value 1.000000001 is "
                        "outside its range [-1, 1] by rounding; clamped to 1");
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
    free(text);
    /* --strict makes that note an error */
    text = osim_text(NULL, "-1.000000001", "-1 1", "false", NULL);
    tlbf_osim_options strict = {1};
    assert_int_equal(
        tlbf_model_read_osim_memory(text, strlen(text), "dir/mem.osim", &strict, &d, &n, &err),
        TLBF_EUNSUPPORTED);
    assert_string_equal(err.message,
                        "dir/mem.osim:9: coordinate 'q': default_value -1.000000001 is outside its "
                        "range [-1, 1] by rounding; clamped to -1 (--strict: 1 kind of element not "
                        "imported; the first is shown)");
    tlbf_notes_free(&n);
    free(text);
}

static void test_json_default_outside_range(void **state)
{
    (void)state;
    static const struct {
        const char *coordinate;
        const char *message;
    } bad[] = {
        {"{\"name\": \"q\", \"range\": [-1, 1], \"default_value\": 4}",
         "dir/m.json: coordinates[0] 'q': default_value 4 is outside its range [-1, 1]"},
        {"{\"name\": \"q\", \"range\": [-1, 1], \"default_value\": -1.0000000001, \"clamped\": "
         "true}",
         "dir/m.json: coordinates[0] 'q': default_value -1.0000000001 is outside its range [-1, "
         "1]"},
        /* no range given: the default range of a rotation, [-pi, pi] */
        {"{\"name\": \"q\", \"default_value\": 3.2}",
         "dir/m.json: coordinates[0] 'q': default_value 3.2 is outside its range "
         "[-3.141592653589793, 3.141592653589793]"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char text[1024];
        snprintf(text, sizeof text,
                 "{\"bodies\": [{\"name\": \"b\", \"mass\": 1, \"inertia\": [1, 1, 1, 0, 0, 0]}],"
                 " \"coordinates\": [%s],"
                 " \"joints\": [{\"name\": \"j\", \"type\": \"pin\", \"parent\": \"ground\","
                 " \"child\": \"b\", \"coordinates\": [\"q\"]}]}",
                 bad[i].coordinate);
        tlbf_model_desc d;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_model_read_json_string(text, "dir/m.json", NULL, &d, &err);
        print_message("-> %s\n", err.message);
        assert_int_equal(rc, TLBF_EINVAL);
        assert_string_equal(err.message, bad[i].message);
        assert_null(d.bodies);
    }
}

/* ------------------------------------------- folders and unreadable files */

static void test_not_a_file(void **state)
{
    (void)state;
    char dir_osim[4096], dir_json[4096], missing[4096];
    snprintf(dir_osim, sizeof dir_osim, "%s/folder.osim", tlbf_test_tmpdir());
    snprintf(dir_json, sizeof dir_json, "%s/folder.json", tlbf_test_tmpdir());
    snprintf(missing, sizeof missing, "%s/no/such.osim", tlbf_test_tmpdir());
    assert_int_equal(mkdir(dir_osim, 0755), 0);
    assert_int_equal(mkdir(dir_json, 0755), 0);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    char expect[8300];
    const char *dirs[2] = {dir_osim, dir_json};
    for (int i = 0; i < 2; ++i) {
        snprintf(expect, sizeof expect, "%s: is a directory, not a model file", dirs[i]);
        tlbf_error_clear(&err);
        assert_int_equal(tlbf_model_read(dirs[i], NULL, NULL, &d, &n, &err), TLBF_EIO);
        assert_string_equal(err.message, expect);
        assert_null(d.bodies);
    }
    tlbf_error_clear(&err);
    assert_int_equal(tlbf_model_read_osim(dir_json, NULL, &d, &n, &err), TLBF_EIO);
    snprintf(expect, sizeof expect, "%s: is a directory, not a model file", dir_json);
    assert_string_equal(err.message, expect);
    tlbf_error_clear(&err);
    assert_int_equal(tlbf_model_read_json(dir_osim, NULL, &d, &err), TLBF_EIO);
    snprintf(expect, sizeof expect, "%s: is a directory, not a model file", dir_osim);
    assert_string_equal(err.message, expect);
    char **names = NULL;
    int count = -1;
    assert_int_equal(tlbf_model_json_variants(dir_json, &names, &count, &err), TLBF_EIO);
    snprintf(expect, sizeof expect, "%s: is a directory, not a model file", dir_json);
    assert_string_equal(err.message, expect);
    /* a missing file: the errno text */
    tlbf_error_clear(&err);
    assert_int_equal(tlbf_model_read(missing, NULL, NULL, &d, &n, &err), TLBF_EIO);
    snprintf(expect, sizeof expect, "%s: cannot open: %s", missing, strerror(ENOENT));
    assert_string_equal(err.message, expect);
    /* an unreadable file (root reads anything: then only said) */
    char *locked = write_file("locked.json", "{}");
    assert_int_equal(chmod(locked, 0), 0);
    FILE *probe = fopen(locked, "rb");
    if (probe) {
        fclose(probe);
        print_message("running as a user who reads mode-0 files: unreadable case not checked\n");
    } else {
        tlbf_error_clear(&err);
        assert_int_equal(tlbf_model_read(locked, NULL, NULL, &d, &n, &err), TLBF_EIO);
        snprintf(expect, sizeof expect, "%s: cannot open: %s", locked, strerror(EACCES));
        assert_string_equal(err.message, expect);
    }
    free(locked);
    /* the CLI says the same */
    char cmd[9000];
    char *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' info '%s'", tlbf_test_exe(), dir_osim);
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    snprintf(expect, sizeof expect, "tlbf: error: %s: is a directory, not a model file", dir_osim);
    assert_non_null(strstr(out, expect));
    free(out);
}

/* -------------------------------------------------------------- convert */

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

static void test_convert_validates(void **state)
{
    (void)state;
    char *text = osim_text("-2", NULL, NULL, NULL, NULL);
    char *in = write_file("negative.osim", text);
    free(text);
    char out[4200], cmd[9000], expect[4400];
    snprintf(out, sizeof out, "%s/negative.json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' convert --quiet '%s' '%s'", tlbf_test_exe(), in, out);
    char *log = NULL;
    int rc = tlbf_test_run(cmd, &log);
    print_message("%s", log ? log : "");
    assert_int_equal(rc, 1);
    snprintf(expect, sizeof expect, "tlbf: error: %s:4: bodies[1] 'b': mass -2 must be positive\n",
             in);
    assert_string_equal(log, expect);
    assert_false(exists(out));
    free(log);
    /* what the reader accepts and validation passes is written and reads back equal */
    text = osim_text("2", "0.5", NULL, NULL, NULL);
    free(in);
    in = write_file("good.osim", text);
    free(text);
    snprintf(out, sizeof out, "%s/good.json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' convert --quiet '%s' '%s'", tlbf_test_exe(), in, out);
    assert_int_equal(tlbf_test_run(cmd, &log), 0);
    assert_string_equal(log, "");
    free(log);
    tlbf_model_desc a, b;
    tlbf_notes n;
    tlbf_error err;
    assert_int_equal(tlbf_model_read_osim(in, NULL, &a, &n, &err), 0);
    assert_int_equal(tlbf_model_read_json(out, NULL, &b, &err), 0);
    assert_true(tlbf_model_desc_equal(&a, &b));
    assert_true(b.coords[0].default_value == 0.5);
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
    free(in);
}

static void test_convert_refuses_its_input(void **state)
{
    (void)state;
    char *text = osim_text(NULL, NULL, NULL, NULL, NULL);
    char *in = write_file("self.osim", text);
    char sub[4200], other[4400], link_path[4200];
    snprintf(sub, sizeof sub, "%s/sub", tlbf_test_tmpdir());
    assert_int_equal(mkdir(sub, 0755), 0);
    /* the same file spelled three ways, and a hard link to it */
    snprintf(other, sizeof other, "%s/../self.osim", sub);
    snprintf(link_path, sizeof link_path, "%s/linked.json", tlbf_test_tmpdir());
    assert_int_equal(link(in, link_path), 0);
    const char *outs[3] = {in, other, link_path};
    for (int i = 0; i < 3; ++i) {
        char cmd[13000], expect[9000];
        snprintf(cmd, sizeof cmd, "'%s' convert '%s' '%s'", tlbf_test_exe(), in, outs[i]);
        char *log = NULL;
        int rc = tlbf_test_run(cmd, &log);
        print_message("%s", log ? log : "");
        assert_int_equal(rc, 1);
        snprintf(expect, sizeof expect,
                 "tlbf: error: %s: is the input model %s; refusing to overwrite it\n", outs[i], in);
        assert_string_equal(log, expect);
        free(log);
        char *now = tlbf_test_slurp(in);
        assert_string_equal(now, text);
        free(now);
    }
    free(text);
    free(in);
}

static void test_same_file(void **state)
{
    (void)state;
    char *a = write_file("a.txt", "a");
    char *b = write_file("b.txt", "a");
    char spelled[4200], missing[4200];
    snprintf(spelled, sizeof spelled, "%s/./a.txt", tlbf_test_tmpdir());
    snprintf(missing, sizeof missing, "%s/missing.txt", tlbf_test_tmpdir());
    assert_int_equal(tlbf_same_file(a, a), 1);
    assert_int_equal(tlbf_same_file(a, spelled), 1);
    assert_int_equal(tlbf_same_file(a, b), 0); /* same content, other file */
    assert_int_equal(tlbf_same_file(a, missing), 0);
    assert_int_equal(tlbf_same_file(missing, missing), 0);
    assert_int_equal(tlbf_same_file(NULL, a), 0);
    tlbf_error err;
    assert_int_equal(tlbf_check_input_file(a, "model file", &err), TLBF_OK);
    assert_int_equal(tlbf_check_input_file(tlbf_test_tmpdir(), "problem file", &err), TLBF_EIO);
    char expect[4200];
    snprintf(expect, sizeof expect, "%s: is a directory, not a problem file", tlbf_test_tmpdir());
    assert_string_equal(err.message, expect);
    free(a);
    free(b);
}

/* ----------------------------------------- shared tables and builders */

static void test_joint_type_names(void **state)
{
    (void)state;
    static const char *const expected[TLBF_JOINT_TYPE_COUNT] = {
        "weld", "pin", "universal", "gimbal", "ball", "free", "custom"};
    for (int t = 0; t < TLBF_JOINT_TYPE_COUNT; ++t) {
        assert_string_equal(tlbf_joint_type_name((tlbf_joint_type)t), expected[t]);
        assert_int_equal(tlbf_joint_type_from_name(expected[t]), t);
    }
    assert_null(tlbf_joint_type_name(TLBF_JOINT_TYPE_COUNT));
    assert_null(tlbf_joint_type_name((tlbf_joint_type)-1));
    assert_int_equal(tlbf_joint_type_from_name("hinge"), -1);
    assert_int_equal(tlbf_joint_type_from_name("Pin"), -1);
    assert_int_equal(tlbf_joint_type_from_name(NULL), -1);
}

/* The .osim reader builds through tlbf_model_add_*: what it does not set
 * is the builders' default (a wrap object without quadrant or active is
 * active over "all"; a fixed point has no coordinates; a mesh without
 * scale factors has scale 1). */
static void test_osim_builder_defaults(void **state)
{
    (void)state;
    static const char text[] =
        "<OpenSimDocument Version=\"40000\"><Model name=\"m\">\n"
        "<Ground name=\"ground\"/>\n"
        "<BodySet><objects><Body name=\"b\"><mass>1</mass><inertia>1 1 1 0 0 0</inertia>\n"
        "<attached_geometry><Mesh "
        "name=\"g\"><mesh_file>b.vtp</mesh_file></Mesh></attached_geometry>\n"
        "<WrapObjectSet><objects><WrapSphere name=\"s\"><radius>0.1</radius></WrapSphere>\n"
        "</objects></WrapObjectSet></Body></objects></BodySet>\n"
        "<JointSet><objects><PinJoint "
        "name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>\n"
        "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates><Coordinate name=\"q\"/>\n"
        "</coordinates></PinJoint></objects></JointSet>\n"
        "<ForceSet><objects><PathActuator name=\"a\"><GeometryPath><PathPointSet><objects>\n"
        "<PathPoint name=\"p1\"><socket_parent_frame>/ground</socket_parent_frame>"
        "<location>0 0 0</location></PathPoint>\n"
        "<PathPoint name=\"p2\"><socket_parent_frame>/bodyset/b</socket_parent_frame>"
        "<location>0 1 0</location></PathPoint>\n"
        "</objects></PathPointSet></GeometryPath></PathActuator></objects></ForceSet>\n"
        "</Model></OpenSimDocument>\n";
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    assert_int_equal(d.n_wrap_objects, 1);
    assert_int_equal(d.wrap_objects[0].active, 1);
    assert_string_equal(d.wrap_objects[0].quadrant, "all");
    assert_int_equal(d.wrap_objects[0].loc.line, 5);
    assert_int_equal(d.n_muscles, 1);
    assert_int_equal(d.muscles[0].n_points, 2);
    assert_int_equal(d.muscles[0].points[1].body, 1);
    assert_int_equal(d.muscles[0].points[1].coordinate, -1);
    for (int k = 0; k < 3; ++k)
        assert_int_equal(d.muscles[0].points[1].moving_coordinate[k], -1);
    assert_int_equal(d.n_meshes, 1);
    for (int k = 0; k < 3; ++k)
        assert_true(d.meshes[0].scale[k] == 1.0);
    /* the coordinate is listed by its joint once, with OpenSim's default range */
    assert_int_equal(d.joints[0].n_coords, 1);
    assert_int_equal(d.joints[0].coords[0], 0);
    assert_true(d.coords[0].range[0] == -10.0 && d.coords[0].range[1] == 10.0);
    assert_true(d.gravity[1] == -9.80665);
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_osim_numbers_are_decimal),
        cmocka_unit_test(test_json_numbers),
        cmocka_unit_test(test_osim_version),
        cmocka_unit_test(test_osim_default_outside_range),
        cmocka_unit_test(test_json_default_outside_range),
        cmocka_unit_test(test_not_a_file),
        cmocka_unit_test(test_convert_validates),
        cmocka_unit_test(test_convert_refuses_its_input),
        cmocka_unit_test(test_same_file),
        cmocka_unit_test(test_joint_type_names),
        cmocka_unit_test(test_osim_builder_defaults),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

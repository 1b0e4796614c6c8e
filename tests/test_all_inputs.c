#define _POSIX_C_SOURCE 200809L
/* test_all_inputs.c - every subcommand that reads a file, on every file of
 * tests/data/ and models/: info (text and --json, every variant), check,
 * convert (and info on what it wrote), simulate and then invdyn on the
 * motion it wrote, invdyn on the storage files of tests/fuzz/corpus/table,
 * qpsolve with every solver, simulate on scenarios; short
 * durations and few samples. Each run must end without a signal (exit <
 * 128), without a sanitizer report in its output, and either succeed (exit
 * 0) or fail with exit 1 and a "tlbf: error:" line naming the file. Built
 * with TLBF_SANITIZE this is the "every subcommand under ASan" check
 * (docs/fuzzing.md). demo and qpbench take no input file (test_qp_cli runs
 * qpbench). */
#include "tlbf_test_util.h"
#include "tlbf_model.h"

#include <dirent.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef enum input_kind {
    KIND_MODEL,
    KIND_QP,
    KIND_SCENARIO,
    KIND_MOTION,
    KIND_OTHER,
    KIND_COUNT
} input_kind;
static const char *const kind_names[KIND_COUNT] = {"model", "QP", "scenario", "motion", "other"};

enum { MAX_INPUTS = 512 };
typedef struct input {
    char path[1024];
    input_kind kind;
} input;

static input inputs[MAX_INPUTS];
static int n_inputs;
static int failures; /* runs that broke the contract, each printed */
static int runs;

static int has_suffix(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && !strcmp(s + n - m, suffix);
}

/* JSON files by content: a scenario has "tasks" (or "task"/"scenario"), a QP
 * only quadprog's keys; anything else (malformed files too) is read as a
 * model, except malformed files in a qp/ folder. */
static input_kind classify_json(const char *path)
{
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!json_is_object(root)) {
        json_decref(root);
        return strstr(path, "/qp/") ? KIND_QP : KIND_MODEL;
    }
    input_kind k = KIND_QP;
    const char *key;
    json_t *val;
    json_object_foreach(root, key, val)
    {
        static const char *const qp_keys[] = {"H",   "f",  "A",  "b",    "Aeq",
                                              "beq", "lb", "ub", "name", "comment"};
        int known = 0;
        for (size_t i = 0; i < sizeof qp_keys / sizeof qp_keys[0]; ++i)
            known |= !strcmp(key, qp_keys[i]);
        if (!known) k = KIND_MODEL;
    }
    if (json_object_get(root, "tasks") || json_object_get(root, "task") ||
        json_object_get(root, "scenario"))
        k = KIND_SCENARIO;
    json_decref(root);
    return k;
}

static void collect(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        struct stat st;
        assert_int_equal(stat(path, &st), 0);
        if (S_ISDIR(st.st_mode)) {
            collect(path);
            continue;
        }
        assert_true(n_inputs < MAX_INPUTS);
        input *in = &inputs[n_inputs++];
        snprintf(in->path, sizeof in->path, "%s", path);
        if (has_suffix(path, ".osim"))
            in->kind = KIND_MODEL;
        else if (has_suffix(path, ".json"))
            in->kind = classify_json(path);
        else if (has_suffix(path, ".sto") || has_suffix(path, ".mot"))
            in->kind = KIND_MOTION;
        else
            in->kind = KIND_OTHER;
    }
    closedir(d);
}

static int by_path(const void *a, const void *b)
{
    return strcmp(((const input *)a)->path, ((const input *)b)->path);
}

static int setup(void **state)
{
    (void)state;
    collect(tlbf_test_source("tests/data"));
    collect(tlbf_test_source("models"));
    /* the storage files: tests/data has none, the fuzz corpus has valid and
     * edge-case ones (old header, degrees, nan, a motion of arm2) */
    collect(tlbf_test_source("tests/fuzz/corpus/table"));
    qsort(inputs, (size_t)n_inputs, sizeof inputs[0], by_path);
    return 0;
}

/* snprintf that fails the test instead of truncating a command line */
static void format_checked(char *buf, size_t size, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void format_checked(char *buf, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    const int n = vsnprintf(buf, size, fmt, ap);
    va_end(ap);
    assert_true(n >= 0 && (size_t)n < size);
}

static const char *base_name(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

/* Does a "tlbf: error:" line of out name one of files (as given, or by its
 * base name, which is how the storage reader names files)? */
static int error_names_file(const char *out, const char *const *files, int n_files)
{
    for (const char *line = out; line && *line;
         line = strchr(line, '\n') ? strchr(line, '\n') + 1 : NULL) {
        if (strncmp(line, "tlbf: error:", 12) != 0) continue;
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        for (int i = 0; i < n_files; ++i) {
            const char *names[2] = {files[i], base_name(files[i])};
            for (int k = 0; k < 2; ++k) {
                const char *hit = strstr(line, names[k]);
                if (hit && (size_t)(hit - line) < len) return 1;
            }
        }
    }
    return 0;
}

/* Run `tlbf ARGS` and check the contract; returns the exit status. files are
 * the inputs the command reads (one of them must be named on failure). */
static int run_checked(const char *args, const char *const *files, int n_files)
{
    char cmd[8192], *out = NULL;
    /* a hang is a finding too: timeout exits 124, outside 0..1 */
    format_checked(cmd, sizeof cmd, "timeout 300 %s %s", tlbf_test_exe(), args);
    const int rc = tlbf_test_run(cmd, &out);
    runs++;
    const char *why = NULL;
    if (!out)
        why = "no output captured";
    else if (rc < 0 || rc >= 128)
        why = "killed by a signal";
    else if (strstr(out, "AddressSanitizer") || strstr(out, "LeakSanitizer") ||
             strstr(out, "runtime error:"))
        why = "sanitizer report";
    else if (rc != 0 && rc != 1)
        why = "exit status neither 0 nor 1";
    else if (rc == 1 && !error_names_file(out, files, n_files))
        why = "exit 1 without a \"tlbf: error:\" line naming the input file";
    if (why) {
        failures++;
        print_message("FAIL (%s): tlbf %s\n  exit %d, output:\n%s\n", why, args, rc,
                      out ? out : "");
    }
    free(out);
    return rc;
}

static int count_kind(input_kind k)
{
    int n = 0;
    for (int i = 0; i < n_inputs; ++i)
        n += inputs[i].kind == k;
    return n;
}

/* The inventory: every kind is present, so no part below can pass by
 * running nothing. */
static void test_inventory(void **state)
{
    (void)state;
    for (int k = 0; k < KIND_COUNT; ++k)
        print_message("%-8s %d files\n", kind_names[k], count_kind((input_kind)k));
    assert_true(count_kind(KIND_MODEL) >= 20);
    assert_true(count_kind(KIND_QP) >= 5);
    assert_true(count_kind(KIND_SCENARIO) >= 2);
    assert_true(count_kind(KIND_MOTION) >= 5);
    assert_true(count_kind(KIND_OTHER) >= 1);
}

/* info, info --json and check for one model (and variant) */
static void inspect_model(const char *path, const char *variant)
{
    char args[4096], opt[512] = "";
    if (variant) format_checked(opt, sizeof opt, " --variant '%s'", variant);
    const char *files[] = {path};
    format_checked(args, sizeof args, "info '%s'%s", path, opt);
    run_checked(args, files, 1);
    format_checked(args, sizeof args, "info '%s' --json%s", path, opt);
    run_checked(args, files, 1);
    /* --duration 0: the check's simulation costs seconds per model under ASan,
     * and `simulate` below integrates every model anyway */
    format_checked(args, sizeof args, "check '%s' --samples 2 --duration 0%s", path, opt);
    run_checked(args, files, 1);
}

/* simulate a little, then inverse dynamics over the motion just written */
static void simulate_then_invdyn(const char *path, int index)
{
    char args[4096], motion[2048], forces[2048];
    format_checked(motion, sizeof motion, "%s/motion%d.sto", tlbf_test_tmpdir(), index);
    format_checked(forces, sizeof forces, "%s/invdyn%d.sto", tlbf_test_tmpdir(), index);
    const char *files[] = {path, motion};
    format_checked(args, sizeof args, "simulate '%s' --duration 0.05 --out '%s'", path, motion);
    if (run_checked(args, files, 1) != 0) return;
    format_checked(args, sizeof args, "invdyn '%s' '%s' --out '%s'", path, motion, forces);
    run_checked(args, files, 2);
}

static void test_models(void **state)
{
    (void)state;
    failures = runs = 0;
    for (int i = 0; i < n_inputs; ++i) {
        const input *in = &inputs[i];
        if (in->kind != KIND_MODEL && in->kind != KIND_OTHER) continue;
        const char *files[] = {in->path};
        inspect_model(in->path, NULL);
        char **variants = NULL;
        int n_variants = 0;
        tlbf_error err;
        if (has_suffix(in->path, ".json") &&
            tlbf_model_json_variants(in->path, &variants, &n_variants, &err) == TLBF_OK) {
            for (int v = 0; v < n_variants; ++v) {
                inspect_model(in->path, variants[v]);
                free(variants[v]);
            }
            free(variants);
        }
        char args[4096], converted[2048];
        format_checked(converted, sizeof converted, "%s/converted%d.json", tlbf_test_tmpdir(), i);
        format_checked(args, sizeof args, "convert '%s' '%s' --quiet", in->path, converted);
        if (run_checked(args, files, 1) == 0) {
            const char *out_files[] = {converted};
            format_checked(args, sizeof args, "info '%s'", converted);
            /* what convert wrote must read back */
            if (run_checked(args, out_files, 1) != 0) {
                failures++;
                print_message("FAIL: the model converted from %s does not read back\n", in->path);
            }
        }
        simulate_then_invdyn(in->path, i);
    }
    print_message("%d runs on model files, %d broke the contract\n", runs, failures);
    assert_int_equal(failures, 0);
}

static void test_motions(void **state)
{
    (void)state;
    failures = runs = 0;
    const char *model = tlbf_test_source("tests/data/models/arm2.json");
    for (int i = 0; i < n_inputs; ++i) {
        if (inputs[i].kind != KIND_MOTION) continue;
        char args[4096], forces[2048];
        format_checked(forces, sizeof forces, "%s/motion_invdyn%d.sto", tlbf_test_tmpdir(), i);
        const char *files[] = {model, inputs[i].path};
        format_checked(args, sizeof args, "invdyn '%s' '%s' --out '%s'", model, inputs[i].path,
                       forces);
        run_checked(args, files, 2);
    }
    print_message("%d runs on motion files, %d broke the contract\n", runs, failures);
    assert_int_equal(failures, 0);
}

static void test_qps(void **state)
{
    (void)state;
    failures = runs = 0;
    static const char *const solvers[] = {"sphere", "sphere-literal", "ipopt", "active-set"};
    for (int i = 0; i < n_inputs; ++i) {
        const input *in = &inputs[i];
        if (in->kind != KIND_QP) continue;
        const char *files[] = {in->path};
        char args[4096];
        for (size_t s = 0; s < sizeof solvers / sizeof solvers[0]; ++s) {
            format_checked(args, sizeof args, "qpsolve '%s' --solver %s", in->path, solvers[s]);
            run_checked(args, files, 1);
        }
        format_checked(args, sizeof args, "qpsolve '%s' --json", in->path);
        run_checked(args, files, 1);
        format_checked(args, sizeof args, "qpsolve '%s' --reserve-weight 100", in->path);
        run_checked(args, files, 1);
    }
    print_message("%d runs on QP files, %d broke the contract\n", runs, failures);
    assert_int_equal(failures, 0);
}

static void test_scenarios(void **state)
{
    (void)state;
    failures = runs = 0;
    for (int i = 0; i < n_inputs; ++i) {
        const input *in = &inputs[i];
        if (in->kind != KIND_SCENARIO) continue;
        const char *files[] = {in->path};
        char args[4096];
        format_checked(args, sizeof args,
                       "simulate '%s' --duration 0.02 --no-plots --out '%s/scenario%d'", in->path,
                       tlbf_test_tmpdir(), i);
        run_checked(args, files, 1);
    }
    print_message("%d runs on scenario files, %d broke the contract\n", runs, failures);
    assert_int_equal(failures, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_inventory), cmocka_unit_test(test_models),
        cmocka_unit_test(test_motions),   cmocka_unit_test(test_qps),
        cmocka_unit_test(test_scenarios),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}

/* test_cli_momentarms.c - `tlbf momentarms` and the muscle listing of
 * `tlbf info`, run as programs, against independent references: a path over
 * a cylinder about the joint axis (closed-form length and moment arm:
 * the radius while wrapped, the line's distance from the axis when lifted
 * off), the CSV's own length column differentiated numerically (a coupled
 * chain: the moment arm along the constraint manifold), the muscle library
 * evaluated at the CSV's lengths, exact exit codes and messages for bad
 * options. Reference group: arm26's six paths over the elbow's and the
 * shoulder's ranges (continuous, and equal to -dl/dq of their own lengths)
 * and their lengths at the CMC tutorial's poses (docs/cli.md). */
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_dynamics.h"
#include "tlbf_io.h"
#include "tlbf_muscle.h"

#define DEG (3.14159265358979323846 / 180.0)

/* The drum: a cylinder of radius R about the hinge's axis (z), origin O on
 * ground at distance A from the axis, insertion on the arm at distance B. */
static const double A = 0.2, B = 0.15, R = 0.06;

static char cyl_path[4096], chain_path[4096];

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static int setup(void **state)
{
    (void)state;
    snprintf(cyl_path, sizeof cyl_path, "%s/drum.json", tlbf_test_tmpdir());
    write_file(cyl_path,
               "{\"format\": \"tlbf-model-1\", \"name\": \"drum\", \"gravity\": [0, 0, 0],\n"
               " \"bodies\": [{\"name\": \"arm\", \"mass\": 1, \"mass_center\": [0.1, 0, 0],\n"
               "   \"inertia\": [0.01, 0.01, 0.01, 0, 0, 0]}],\n"
               " \"coordinates\": [{\"name\": \"theta\", \"range\": [-3.14159, 3.14159]}],\n"
               " \"joints\": [{\"name\": \"hinge\", \"type\": \"pin\", \"parent\": \"ground\",\n"
               "   \"child\": \"arm\", \"coordinates\": [\"theta\"]}],\n"
               " \"wrap_objects\": [{\"name\": \"drum\", \"type\": \"cylinder\", \"body\": "
               "\"ground\",\n"
               "   \"radius\": 0.06, \"length\": 1}],\n"
               " \"muscles\": [{\"name\": \"m1\", \"class\": \"Thelen2003Muscle\",\n"
               "   \"max_isometric_force\": 1000, \"optimal_fiber_length\": 0.2,\n"
               "   \"tendon_slack_length\": 0.1, \"pennation_angle\": 0,\n"
               "   \"max_contraction_velocity\": 10,\n"
               "   \"path_points\": [\n"
               "     {\"name\": \"origin\", \"body\": \"ground\", \"location\": [0.2, 0, 0]},\n"
               "     {\"name\": \"insertion\", \"body\": \"arm\", \"location\": [0.15, 0, 0]}],\n"
               "   \"path_wraps\": [{\"wrap_object\": \"drum\"}]}]}\n");
    snprintf(chain_path, sizeof chain_path, "%s/chain.json", tlbf_test_tmpdir());
    write_file(
        chain_path,
        "{\"format\": \"tlbf-model-1\", \"name\": \"chain\", \"gravity\": [0, -9.81, 0],\n"
        " \"bodies\": [{\"name\": \"a\", \"mass\": 1, \"mass_center\": [0, -0.15, 0],\n"
        "   \"inertia\": [0.01, 0.004, 0.01, 0, 0, 0]},\n"
        "  {\"name\": \"b\", \"mass\": 1, \"mass_center\": [0, -0.15, 0],\n"
        "   \"inertia\": [0.01, 0.004, 0.01, 0, 0, 0]},\n"
        "  {\"name\": \"c\", \"mass\": 1, \"mass_center\": [0, -0.15, 0],\n"
        "   \"inertia\": [0.01, 0.004, 0.01, 0, 0, 0]}],\n"
        " \"coordinates\": [{\"name\": \"q1\", \"range\": [-2, 2]},\n"
        "   {\"name\": \"q2\", \"range\": [-2, 2]}, {\"name\": \"q3\", \"range\": [-2, 2]}],\n"
        " \"joints\": [{\"name\": \"ja\", \"type\": \"pin\", \"parent\": \"ground\",\n"
        "   \"child\": \"a\", \"coordinates\": [\"q1\"]},\n"
        "  {\"name\": \"jb\", \"type\": \"pin\", \"parent\": \"a\", \"child\": \"b\",\n"
        "   \"in_parent\": {\"translation\": [0, -0.3, 0]}, \"coordinates\": [\"q2\"]},\n"
        "  {\"name\": \"jc\", \"type\": \"pin\", \"parent\": \"b\", \"child\": \"c\",\n"
        "   \"in_parent\": {\"translation\": [0, -0.3, 0]}, \"coordinates\": [\"q3\"]}],\n"
        " \"couplings\": [{\"name\": \"q2_of_q1\", \"dependent\": \"q2\",\n"
        "   \"independent\": [\"q1\"],\n"
        "   \"function\": {\"type\": \"linear\", \"coefficients\": [0.5, 0.1]}}],\n"
        " \"muscles\": [{\"name\": \"flexor\", \"class\": \"Thelen2003Muscle\",\n"
        "   \"max_isometric_force\": 500, \"optimal_fiber_length\": 0.25,\n"
        "   \"tendon_slack_length\": 0.15, \"pennation_angle\": 0.1,\n"
        "   \"max_contraction_velocity\": 10,\n"
        "   \"path_points\": [\n"
        "     {\"name\": \"o\", \"body\": \"ground\", \"location\": [0.05, 0.1, 0]},\n"
        "     {\"name\": \"v\", \"body\": \"a\", \"location\": [0.04, -0.2, 0.01]},\n"
        "     {\"name\": \"i\", \"body\": \"b\", \"location\": [0.03, -0.1, 0]}]},\n"
        "  {\"name\": \"wrist\", \"class\": \"Thelen2003Muscle\",\n"
        "   \"max_isometric_force\": 100, \"optimal_fiber_length\": 0.08,\n"
        "   \"tendon_slack_length\": 0.02, \"max_contraction_velocity\": 10,\n"
        "   \"path_points\": [\n"
        "     {\"name\": \"o\", \"body\": \"b\", \"location\": [0.05, -0.3, 0]},\n"
        "     {\"name\": \"i\", \"body\": \"c\", \"location\": [0, -0.1, 0]}]}]}\n");
    return 0;
}


/* A CSV of numbers with one header line. */
typedef struct csv {
    int rows, cols;
    char **labels;
    double *v; /* row-major */
} csv;

static void csv_read(const char *path, csv *c)
{
    FILE *f = fopen(path, "r");
    if (!f) fail_msg("cannot open %s", path);
    static char line[1 << 16];
    memset(c, 0, sizeof *c);
    assert_non_null(fgets(line, sizeof line, f));
    line[strcspn(line, "\r\n")] = '\0';
    for (char *tok = strtok(line, ","); tok; tok = strtok(NULL, ",")) {
        c->labels = realloc(c->labels, sizeof *c->labels * (size_t)(c->cols + 1));
        c->labels[c->cols++] = tlbf_strdup(tok);
    }
    while (fgets(line, sizeof line, f)) {
        c->v = realloc(c->v, sizeof *c->v * (size_t)(c->rows + 1) * (size_t)c->cols);
        char *p = line;
        for (int j = 0; j < c->cols; ++j) {
            char *end = NULL;
            c->v[(size_t)c->rows * (size_t)c->cols + (size_t)j] = strtod(p, &end);
            assert_true(end != p);
            p = *end == ',' ? end + 1 : end;
        }
        ++c->rows;
    }
    fclose(f);
}

static int csv_col(const csv *c, const char *label)
{
    for (int j = 0; j < c->cols; ++j)
        if (!strcmp(c->labels[j], label)) return j;
    fail_msg("column '%s' missing", label);
    return -1;
}

static double at(const csv *c, int row, int col)
{
    return c->v[(size_t)row * (size_t)c->cols + (size_t)col];
}

static void csv_free(csv *c)
{
    for (int j = 0; j < c->cols; ++j)
        free(c->labels[j]);
    free(c->labels);
    free(c->v);
}

static json_t *load_json(const char *path)
{
    json_error_t je;
    json_t *j = json_load_file(path, 0, &je);
    if (!j) fail_msg("%s: not JSON: %s", path, je.text);
    return j;
}

/* The drum's closed form at hinge angle t in (0, pi): length and moment arm. */
static void drum_closed_form(double t, double *length, double *arm, int *wrapped)
{
    const double ls = sqrt(A * A + B * B - 2 * A * B * cos(t)), d = A * B * sin(t) / ls;
    *wrapped = d < R;
    if (*wrapped) {
        *length = sqrt(A * A - R * R) + sqrt(B * B - R * R) + R * (t - acos(R / A) - acos(R / B));
        *arm = -R;
    } else {
        *length = ls;
        *arm = -d;
    }
}

/* Lengths, moment arms and the contact column equal the closed form; the
 * path lifts off at d = R with a continuous length and moment arm; the
 * isometric force is the muscle library's at the CSV's length and the
 * capacity is their product. */
static void test_drum_closed_form(void **state)
{
    (void)state;
    char args[16384], dir[4200], path[4300], *out = NULL, *eout = NULL;
    snprintf(dir, sizeof dir, "%s/drum", tlbf_test_tmpdir());
    snprintf(args, sizeof args,
             "momentarms '%s' --coord theta --from 90 --to 175 --steps 850 --out '%s'", cyl_path,
             dir);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("exit %d\n%s\n%s", rc, out, eout);
    free(out);
    free(eout);
    snprintf(path, sizeof path, "%s/momentarms.csv", dir);
    csv c;
    csv_read(path, &c);
    assert_int_equal(c.rows, 851);
    const int cd = csv_col(&c, "theta_deg"), cr = csv_col(&c, "theta_rad"),
              cl = csv_col(&c, "m1_length"), cm = csv_col(&c, "m1_moment_arm"),
              cf = csv_col(&c, "m1_isometric_force"), cc = csv_col(&c, "m1_capacity"),
              ck = csv_col(&c, "m1_contact_drum");
    double worst_l = 0, worst_r = 0;
    int changes = 0, n_wrapped = 0;
    tlbf_muscle_input in = {
        "m1", "Thelen2003Muscle", "", 0, 1000, 0.2, 0.1, 0, 10, 0, NULL, NULL, NULL, NULL, NULL,
        NULL};
    tlbf_muscle *m = NULL;
    tlbf_error err = {0};
    if (tlbf_muscle_create(&in, &m, &err)) fail_msg("%s", err.message);
    for (int k = 0; k < c.rows; ++k) {
        const double t = at(&c, k, cr);
        assert_near(at(&c, k, cd), t / DEG, 1e-9);
        double l, r;
        int wrapped;
        drum_closed_form(t, &l, &r, &wrapped);
        worst_l = fmax(worst_l, fabs(at(&c, k, cl) - l));
        worst_r = fmax(worst_r, fabs(at(&c, k, cm) - r));
        assert_int_equal((int)at(&c, k, ck), wrapped);
        n_wrapped += wrapped;
        if (k) changes += at(&c, k, ck) != at(&c, k - 1, ck);
        tlbf_muscle_eval ev;
        if (tlbf_muscle_eval_rigid(m, at(&c, k, cl), 0, 1, &ev, &err)) fail_msg("%s", err.message);
        assert_near_rel(at(&c, k, cf), ev.isometric_force, 1e-12, 1e-9);
        assert_near_rel(at(&c, k, cc), at(&c, k, cm) * at(&c, k, cf), 1e-12, 1e-9);
    }
    tlbf_muscle_free(m);
    print_message("drum: max |l - closed form| %.3g m, max |r - closed form| %.3g m, %d of %d "
                  "samples wrapped\n",
                  worst_l, worst_r, n_wrapped, c.rows);
    assert_below(worst_l, 1e-9);
    assert_below(worst_r, 1e-8);
    assert_int_equal(changes, 1); /* one lift-off, at d = R (138.96 deg) */
    assert_true(n_wrapped > 100 && n_wrapped < c.rows - 100);
    csv_free(&c);
    /* the summary: no moment-arm jump without a contact change */
    snprintf(path, sizeof path, "%s/momentarms_summary.json", dir);
    json_t *j = load_json(path);
    json_t *run = json_array_get(json_object_get(j, "runs"), 0);
    assert_int_equal(json_integer_value(json_object_get(run, "n_jumps_without_contact_change")), 0);
    assert_int_equal(json_integer_value(json_object_get(run, "n_length_jumps")), 0); /* lift-off */
    assert_int_equal(json_integer_value(json_object_get(run, "samples")), 851);
    json_decref(j);
    snprintf(path, sizeof path, "%s/momentarms.svg", dir);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    fclose(f);
}

/* Five-point central difference of column `col` at row k (uniform step h). */
static double fd5(const csv *c, int col, int k, double h)
{
    return (8 * (at(c, k + 1, col) - at(c, k - 1, col)) - (at(c, k + 2, col) - at(c, k - 2, col))) /
        (12 * h);
}

/* The coupled chain: q2 follows q1 (slope 0.5), so the moment arm about q1
 * is the total derivative of -l along the manifold: the CSV's own length
 * column, differentiated, gives it. Run with q3 held by --set. */
static void test_chain_manifold_fd(void **state)
{
    (void)state;
    char args[16384], dir[4200], path[4300], *out = NULL, *eout = NULL;
    snprintf(dir, sizeof dir, "%s/chain", tlbf_test_tmpdir());
    snprintf(args, sizeof args,
             "momentarms '%s' --coord q1 --from -30 --to 60 --steps 900 --set q3=20 --no-plot "
             "--out '%s'",
             chain_path, dir);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("exit %d\n%s\n%s", rc, out, eout);
    free(out);
    free(eout);
    snprintf(path, sizeof path, "%s/momentarms.csv", dir);
    csv c;
    csv_read(path, &c);
    const int cr = csv_col(&c, "q1_rad"), cl = csv_col(&c, "flexor_length"),
              cm = csv_col(&c, "flexor_moment_arm");
    const double h = at(&c, 1, cr) - at(&c, 0, cr);
    double worst = 0, largest = 0;
    for (int k = 2; k + 2 < c.rows; ++k) {
        worst = fmax(worst, fabs(at(&c, k, cm) + fd5(&c, cl, k, h)));
        largest = fmax(largest, fabs(at(&c, k, cm)));
    }
    print_message("chain: max |r + dl/dq1 (5-point FD of the CSV)| = %.3g m, max |r| %.3g m\n",
                  worst, largest);
    assert_below(worst, 1e-9);
    assert_true(largest > 0.01); /* a real moment arm, not zero */
    /* the wrist muscle spans q3 only, held at 20 deg by --set: its length is
     * the closed form there at every sample and its moment arm about q1 is 0 */
    const int wl = csv_col(&c, "wrist_length"), wm = csv_col(&c, "wrist_moment_arm");
    const double want = sqrt(0.0125 - 0.01 * sin(20 * DEG));
    for (int k = 0; k < c.rows; ++k) {
        assert_near(at(&c, k, wl), want, 1e-15);
        assert_near(at(&c, k, wm), 0.0, 1e-15);
    }
    csv_free(&c);
}

/* Wrong options: exit 2 and a message naming the culprit. */
static void test_bad_options(void **state)
{
    (void)state;
    static const struct {
        const char *args, *message;
    } cases[] = {
        {"--from 0 --to 10 --steps 10 --out X", "--coord is required"},
        {"--coord q1 --from 0 --to 10 --out X", "--steps is required"},
        {"--coord q1 --from zero --to 10 --steps 10 --out X",
         "--from: 'zero' is not a finite number"},
        {"--coord q1 --from 0 --to 10 --steps 0 --out X", "--steps 0 is not between 1 and 1000000"},
        {"--coord q9 --from 0 --to 10 --steps 10 --out X",
         "has no coordinate 'q9' (it has: q1, q2, q3)"},
        {"--coord q2 --from 0 --to 10 --steps 10 --out X",
         "coordinate 'q2' is dependent (it follows coupling 'q2_of_q1')"},
        {"--coord q1 --from 0 --to 10 --steps 10 --set q2=5 --out X",
         "--set: coordinate 'q2' is dependent"},
        {"--coord q1 --from 0 --to 10 --steps 10 --set q3 --out X",
         "--set 'q3' is not COORD=VALUE"},
        {"--coord q1 --from 0 --to 10 --steps 10 --set q1=3 --out X",
         "'q1' is the swept coordinate"},
        {"--coord q1 --from 0 --to 10 --steps 10 --muscles flexor,biceps --out X",
         "has no muscle 'biceps'"},
        {"--coord q1 --from 0 --to 10 --steps 10 --paths geodesic --out X",
         "--paths 'geodesic' is not an engine (analytic or simbody)"},
        {"--coord q1 --from 0 --to 10 --steps 10 --wobble --out X", "unknown option '--wobble'"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        char args[8192], *out = NULL, *eout = NULL;
        snprintf(args, sizeof args, "momentarms '%s' %s", chain_path, cases[k].args);
        /* X: a folder inside the test's temporary one */
        char *x = strstr(args, "--out X");
        snprintf(x, sizeof args - (size_t)(x - args), "--out '%s/bad'", tlbf_test_tmpdir());
        int rc = tlbf_test_run_tlbf(args, &out, &eout);
        print_message("%s -> %d: %s", cases[k].args, rc, eout ? eout : "");
        assert_int_equal(rc, 2);
        assert_non_null(strstr(eout, "tlbf: error: "));
        if (!strstr(eout, cases[k].message)) fail_msg("expected '%s'", cases[k].message);
        free(out);
        free(eout);
    }
}

/* `tlbf info` lists the muscle: class, parameters, points with type and
 * body, the wrap with object, type, size, method and range. */
static void test_info_listing(void **state)
{
    (void)state;
    char args[8192], *out = NULL;
    snprintf(args, sizeof args, "info '%s'", cyl_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, NULL), 0);
    const char *want[] = {
        "  muscles: 1, wrap objects: 1\n",
        "    m1 (Thelen2003Muscle): F0 1000 N, l_opt 0.2 m, l_ts 0.1 m, pennation 0 rad, "
        "vmax 10 l_opt/s",
        "      path: 2 points, 1 wraps\n",
        "origin                 fixed       on ground           (  0.20000,   0.00000,   0.00000) "
        "m",
        "insertion              fixed       on arm              (  0.15000,   0.00000,   0.00000) "
        "m",
        "drum                   cylinder  on ground           radius 0.06 m, length 1 m, quadrant "
        "all, method hybrid, whole path",
    };
    for (size_t k = 0; k < sizeof want / sizeof want[0]; ++k)
        if (!strstr(out, want[k])) fail_msg("'%s' not in:\n%s", want[k], out);
    free(out);
    snprintf(args, sizeof args, "info '%s' --json", cyl_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, NULL), 0);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "muscles")), 1);
    json_t *m = json_array_get(json_object_get(j, "muscle_details"), 0);
    assert_string_equal(json_string_value(json_object_get(m, "class")), "Thelen2003Muscle");
    assert_near(json_number_value(json_object_get(m, "max_isometric_force")), 1000, 0);
    assert_near(json_number_value(json_object_get(m, "optimal_fiber_length")), 0.2, 0);
    json_t *p1 = json_array_get(json_object_get(m, "points"), 1);
    assert_string_equal(json_string_value(json_object_get(p1, "body")), "arm");
    assert_string_equal(json_string_value(json_object_get(p1, "type")), "fixed");
    assert_near(json_number_value(json_array_get(json_object_get(p1, "location"), 0)), 0.15, 0);
    json_t *w = json_array_get(json_object_get(m, "wraps"), 0);
    assert_string_equal(json_string_value(json_object_get(w, "object")), "drum");
    assert_string_equal(json_string_value(json_object_get(w, "type")), "cylinder");
    assert_string_equal(json_string_value(json_object_get(w, "method")), "hybrid");
    assert_near(json_number_value(json_object_get(w, "radius")), R, 0);
    assert_int_equal(json_array_size(json_object_get(w, "range")), 0);
    json_decref(j);
    free(out);
}

/* The example `tlbf momentarms --help` ends with runs as printed from the
 * source root ("/tmp/" made this test's folder) and writes the files
 * docs/cli.md names: one CSV per variant, the summary and the figure. */
static void test_help_example(void **state)
{
    (void)state;
    char cmd[16384], *help = NULL;
    snprintf(cmd, sizeof cmd, "'%s' momentarms --help", tlbf_test_exe());
    assert_int_equal(tlbf_test_run(cmd, &help), 0);
    const char *mark = "Example (from the project's root):\n  build/tlbf ";
    const char *at = strstr(help, mark);
    assert_non_null(at);
    at += strlen(mark);
    char example[4096], out_dir[4200] = "";
    snprintf(example, sizeof example, "%.*s", (int)strcspn(at, "\n"), at);
    free(help);
    char root[4096];
    snprintf(root, sizeof root, "%s", tlbf_test_source("."));
    int n = snprintf(cmd, sizeof cmd, "cd '%s' && '%s' ", root, tlbf_test_exe());
    for (const char *p = example; *p && n < (int)sizeof cmd - 4400;) {
        if (!strncmp(p, "/tmp/", 5)) {
            const int len = (int)strcspn(p + 5, " ");
            snprintf(out_dir, sizeof out_dir, "%s/%.*s", tlbf_test_tmpdir(), len, p + 5);
            n += snprintf(cmd + n, sizeof cmd - (size_t)n, "'%s'", out_dir);
            p += 5 + len;
        } else {
            cmd[n++] = *p++;
            cmd[n] = '\0';
        }
    }
    char *out = NULL;
    int rc = tlbf_test_run(cmd, &out);
    print_message("%s\n-> %d\n%s", example, rc, out ? out : "");
    free(out);
    assert_int_equal(rc, 0);
    assert_true(out_dir[0]);
    const char *variants = strstr(example, "--variant ");
    char path[8400];
    for (const char *v = variants ? variants + 10 : NULL; v && *v && *v != ' ';) {
        const int len = (int)strcspn(v, ", ");
        snprintf(path, sizeof path, "%s/momentarms_%.*s.csv", out_dir, len, v);
        csv c;
        csv_read(path, &c);
        assert_true(c.rows > 1);
        csv_free(&c);
        v += len + (v[len] == ',');
    }
    snprintf(path, sizeof path, "%s/momentarms_summary.json", out_dir);
    json_t *j = load_json(path);
    json_t *runs = json_object_get(j, "runs");
    assert_true(json_array_size(runs) >= 1);
    for (size_t k = 0; k < json_array_size(runs); ++k)
        assert_int_equal(json_integer_value(json_object_get(json_array_get(runs, k),
                                                            "n_jumps_without_contact_change")),
                         0);
    json_decref(j);
    snprintf(path, sizeof path, "%s/momentarms.png", out_dir);
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fclose(f);
}

/* ------------------------------------------------------- reference group */

/* arm26 over the elbow's range (shoulder at 0) and the shoulder's range:
 * every moment arm equals the 5-point derivative of its own length column
 * away from contact changes, and no moment arm jumps without one. */
static void sweep_arm26(const char *model, const char *coord, double from, double to,
                        const char *set, const char *tag, double tolerance, int length_jumps)
{
    char args[16384], dir[4200], path[4300], *out = NULL, *eout = NULL;
    snprintf(dir, sizeof dir, "%s/arm26_%s", tlbf_test_tmpdir(), tag);
    snprintf(args, sizeof args,
             "momentarms '%s' --coord %s --from %g --to %g --steps 1000 %s --no-plot --out '%s'",
             model, coord, from, to, set, dir);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("exit %d\n%s\n%s", rc, out, eout);
    print_message("%s", out);
    free(out);
    free(eout);
    snprintf(path, sizeof path, "%s/momentarms_summary.json", dir);
    json_t *j = load_json(path);
    json_t *run = json_array_get(json_object_get(j, "runs"), 0);
    assert_int_equal(json_integer_value(json_object_get(run, "n_jumps_without_contact_change")), 0);
    assert_int_equal(json_integer_value(json_object_get(run, "n_length_jumps")), length_jumps);
    json_decref(j);
    snprintf(path, sizeof path, "%s/momentarms.csv", dir);
    csv c;
    csv_read(path, &c);
    char label[128];
    snprintf(label, sizeof label, "%s_rad", coord);
    const int cr = csv_col(&c, label);
    const double h = at(&c, 1, cr) - at(&c, 0, cr);
    static const char *names[] = {"TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"};
    for (int m = 0; m < 6; ++m) {
        snprintf(label, sizeof label, "%s_length", names[m]);
        const int cl = csv_col(&c, label);
        snprintf(label, sizeof label, "%s_moment_arm", names[m]);
        const int cm = csv_col(&c, label);
        double worst = 0;
        int skipped = 0;
        for (int k = 2; k + 2 < c.rows; ++k) {
            int changed = 0; /* a contact change inside the stencil: one-sided slopes */
            for (int col = 0; col < c.cols; ++col)
                if (strncmp(c.labels[col], names[m], strlen(names[m])) == 0 &&
                    strstr(c.labels[col], "_contact_"))
                    for (int s = k - 2; s < k + 2; ++s)
                        changed |= at(&c, s, col) != at(&c, s + 1, col);
            if (changed) {
                ++skipped;
                continue;
            }
            worst = fmax(worst, fabs(at(&c, k, cm) + fd5(&c, cl, k, h)));
        }
        print_message("arm26 %s %-8s max |r + dl/dq| %.3g m (%d samples at contact changes)\n", tag,
                      names[m], worst, skipped);
        assert_below(worst, tolerance);
    }
    csv_free(&c);
}

static void test_arm26_continuity(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(arm26, "arm26/arm26.osim");
    char model[4096];
    snprintf(model, sizeof model, "%s", arm26);
    sweep_arm26(model, "r_elbow_flex", 0, 130, "--set r_shoulder_elev=0", "elbow", 1e-6, 0);
    sweep_arm26(model, "r_elbow_flex", 0, 130, "--set r_shoulder_elev=60", "elbow60", 1e-6, 0);
    /* the shoulder over -70 .. 60 deg only: below about -78 deg both engines
     * flip BIClong over its ellipsoid (a length jump this command reports as
     * a defect); above 62 deg TRIlong wraps its ellipsoid and the analytic
     * moment arm leaves -dl/dq (by 10 mm at 105 deg), and near 108.9 deg
     * neither engine solves it. Over the shoulder, BIClong lies on its
     * ellipsoid, where OpenSim's wrap plane is not a shortest path and the
     * unit-tension moment arm differs from -dl/dq by up to 0.74 mm: hence 1e-3
     * there. Both engines give the same two length jumps, where TRIlong's and
     * BIClong's quadrant-limited surfaces engage or release at a finite depth
     * as OpenSim's quadrant rule has it (docs/cli.md, measured there) */
    sweep_arm26(model, "r_shoulder_elev", -70, 60, "--set r_elbow_flex=45", "shoulder", 1e-3, 2);
}

/* At each pose of the tutorial's IK motion, every muscle's fibre length
 * from its path length with a rigid tendon (constant-thickness pennation)
 * is physiological (0.5 .. 1.5 l_opt), and at the CMC states' poses it
 * agrees with OpenSim's own fibre length to within what the elastic tendon
 * OpenSim computes can stretch (FmaxTendonStrain 0.033 of l_ts). */
static void test_arm26_tutorial_lengths(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(arm26, "arm26/arm26.osim");
    char model[4096], ik[4096], cmc[4096];
    snprintf(model, sizeof model, "%s", arm26);
    snprintf(ik, sizeof ik, "%s",
             tlbf_test_data("arm26/reference_results_opensim-models/InverseKinematics/"
                            "arm26_InverseKinematics.mot"));
    snprintf(cmc, sizeof cmc, "%s",
             tlbf_test_data("arm26/reference_results_opensim-models/ComputedMuscleControl/"
                            "Results/arm26_states.sto"));
    tlbf_error err = {0};
    tlbf_model_desc d;
    tlbf_notes notes = {0};
    if (tlbf_model_read(model, NULL, NULL, &d, &notes, &err)) fail_msg("%s", err.message);
    tlbf_notes_free(&notes);
    tlbf_system *sys = NULL;
    tlbf_muscle_set *set = NULL;
    tlbf_state *st = NULL;
    if (tlbf_system_build(&d, &sys, &err) ||
        tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, &err) ||
        tlbf_state_create(sys, &st, &err))
        fail_msg("%s", err.message);
    const int r = tlbf_muscle_set_count(set), n = tlbf_system_n(sys);
    assert_int_equal(r, 6);
    const int i_sh = tlbf_system_find_coordinate(sys, "r_shoulder_elev"),
              i_el = tlbf_system_find_coordinate(sys, "r_elbow_flex");
    double q[8] = {0}, length[6], lo[6], hi[6];
    for (int m = 0; m < r; ++m) {
        lo[m] = INFINITY;
        hi[m] = -INFINITY;
    }
    assert_true(n <= 8);
    for (int pass = 0; pass < 2; ++pass) {
        tlbf_table t;
        if (tlbf_table_read(pass ? cmc : ik, &t, &err)) fail_msg("%s", err.message);
        const int cs = tlbf_table_find(&t, "r_shoulder_elev"),
                  ce = tlbf_table_find(&t, "r_elbow_flex");
        const double scale = t.in_degrees ? DEG : 1.0;
        double dlo[6], dhi[6];
        for (int m = 0; m < r; ++m) {
            dlo[m] = INFINITY;
            dhi[m] = -INFINITY;
        }
        for (int row = 0; row < t.n_rows; ++row) {
            q[i_sh] = t.data[row * t.n_cols + cs] * scale;
            q[i_el] = t.data[row * t.n_cols + ce] * scale;
            if (tlbf_state_set_q(sys, st, q, &err) ||
                tlbf_muscle_paths(set, st, length, NULL, NULL, &err))
                fail_msg("%s", err.message);
            for (int m = 0; m < r; ++m) {
                const tlbf_muscle_desc *md = tlbf_muscle_set_desc(set, m);
                const double w = md->optimal_fiber_length * sin(md->pennation_angle);
                const double fibre = hypot(length[m] - md->tendon_slack_length, w);
                if (!pass) {
                    lo[m] = fmin(lo[m], fibre / md->optimal_fiber_length);
                    hi[m] = fmax(hi[m], fibre / md->optimal_fiber_length);
                    continue;
                }
                char label[128];
                snprintf(label, sizeof label, "%s.fiber_length", md->name);
                const int cf = tlbf_table_find(&t, label);
                assert_true(cf >= 0);
                /* the elastic tendon only lengthens (l_T >= l_ts under
                 * tension), so OpenSim's fibre is shorter than the rigid one,
                 * by at most FmaxTendonStrain l_ts along the tendon */
                const double diff = fibre - t.data[row * t.n_cols + cf];
                dlo[m] = fmin(dlo[m], diff);
                dhi[m] = fmax(dhi[m], diff / md->tendon_slack_length);
            }
        }
        for (int m = 0; pass && m < r; ++m) {
            const tlbf_muscle_desc *md = tlbf_muscle_set_desc(set, m);
            print_message("arm26 CMC states (%d poses): %-8s rigid-tendon fibre - OpenSim fibre "
                          "%.3f .. %.3f mm (at most %.4f l_ts)\n",
                          t.n_rows, md->name, 1000 * dlo[m],
                          1000 * dhi[m] * md->tendon_slack_length, dhi[m]);
            assert_true(dlo[m] > -1e-4); /* a path 0.1 mm short of OpenSim's would show */
            assert_below(dhi[m], 0.033 / cos(md->pennation_angle));
        }
        tlbf_table_free(&t);
    }
    for (int m = 0; m < r; ++m) {
        const tlbf_muscle_desc *md = tlbf_muscle_set_desc(set, m);
        print_message("arm26 IK poses: %-8s fibre length %.3f .. %.3f l_opt\n", md->name, lo[m],
                      hi[m]);
        assert_true(lo[m] >= 0.5 && hi[m] <= 1.5);
    }
    tlbf_state_free(st);
    tlbf_muscle_set_free(set);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_drum_closed_form), cmocka_unit_test(test_chain_manifold_fd),
        cmocka_unit_test(test_bad_options),      cmocka_unit_test(test_info_listing),
        cmocka_unit_test(test_help_example),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_continuity),
        cmocka_unit_test(test_arm26_tutorial_lengths),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, setup, NULL);
}

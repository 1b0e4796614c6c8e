/* cli.c - error printing and option parsing shared by the subcommands. */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* "<prefix><message>\n" on stderr. */
static void print_line(const char *prefix, const char *fmt, va_list ap)
{
    fputs(prefix, stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
}

int tlbf_cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    print_line("tlbf: error: ", fmt, ap);
    va_end(ap);
    return TLBF_EXIT_FAIL;
}

int tlbf_cli_report(const tlbf_error *err)
{
    return tlbf_cli_error(
        "%s", err && err->message[0] ? err->message : tlbf_strerror(err ? err->code : TLBF_EINVAL));
}

void tlbf_cli_note(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    print_line("tlbf: note: ", fmt, ap);
    va_end(ap);
}

int tlbf_cli_parse(int argc, char **argv, tlbf_cli_option *options, int n_options,
                   const char **positional, int max_positional, int *n_positional)
{
    *n_positional = 0;
    for (int k = 0; k < n_options; ++k)
        options[k].value = NULL;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) return -1;
        if (a[0] == '-' && a[1] == '-') {
            const char *eq = strchr(a, '=');
            size_t len = eq ? (size_t)(eq - a) : strlen(a);
            int found = 0;
            for (int k = 0; k < n_options; ++k) {
                if (strlen(options[k].name) == len && !strncmp(options[k].name, a, len)) {
                    found = 1;
                    if (options[k].takes_value) {
                        if (eq)
                            options[k].value = eq + 1;
                        else if (i + 1 < argc)
                            options[k].value = argv[++i];
                        else {
                            tlbf_cli_error("%s: option %s needs a value", argv[0], options[k].name);
                            return TLBF_EXIT_USAGE;
                        }
                    } else {
                        if (eq) {
                            tlbf_cli_error("%s: option %s takes no value", argv[0],
                                           options[k].name);
                            return TLBF_EXIT_USAGE;
                        }
                        options[k].value = "1";
                    }
                    break;
                }
            }
            if (!found) {
                tlbf_cli_error("%s: unknown option '%s' (see 'tlbf %s --help')", argv[0], a,
                               argv[0]);
                return TLBF_EXIT_USAGE;
            }
        } else {
            if (*n_positional >= max_positional) {
                tlbf_cli_error("%s: unexpected argument '%s' (see 'tlbf %s --help')", argv[0], a,
                               argv[0]);
                return TLBF_EXIT_USAGE;
            }
            positional[(*n_positional)++] = a;
        }
    }
    return 0;
}

/* One worked example per subcommand, run as printed from the project's
 * root after a build into build/ (tests/test_robust_io.c runs each one).
 * Those needing OpenSim's reference data reach it as ../shared/data. Kept
 * here so a subcommand's own file needs no edit to show its example. */
static const struct {
    const char *command, *example;
} cli_examples[] = {
    {"demo", "build/tlbf demo --only fig7 --out /tmp/tlbf-demo"},
    {"info", "build/tlbf info models/shoulder_desapio13.json --variant constrained"},
    {"check",
     "build/tlbf check models/shoulder_desapio13.json --variant constrained "
     "--samples 3 --duration 0.2"},
    {"simulate",
     "build/tlbf simulate models/shoulder_desapio13.json --variant constrained "
     "--duration 0.5 --out /tmp/tlbf-shoulder.sto"},
    {"convert", "build/tlbf convert ../shared/data/arm26/arm26.osim /tmp/tlbf-arm26.json"},
    {"invdyn",
     "build/tlbf invdyn ../shared/data/arm26/arm26.osim ../shared/data/arm26/"
     "reference_results_opensim-models/InverseKinematics/arm26_InverseKinematics.mot "
     "--lowpass 6 --out /tmp/tlbf-arm26-id.sto"},
    {"forward",
     "build/tlbf forward ../shared/data/arm26/arm26.osim --controls ../shared/data/arm26/"
     "reference_results_opensim-models/ForwardDynamics/PhysiologicalResults/arm26_controls.sto "
     "--initial-states ../shared/data/arm26/reference_results_opensim-models/ForwardDynamics/"
     "PhysiologicalResults/arm26_states.sto --to 0.1 --out /tmp/tlbf-forward"},
    {"qpsolve", "build/tlbf qpsolve tests/data/qp/simple.json --json"},
    {"qpbench",
     "build/tlbf qpbench --muscles 6 --equalities 1 --instances 20 "
     "--ipopt-instances 2 --no-plot --out /tmp/tlbf-qpbench"},
    {"momentarms",
     "build/tlbf momentarms models/shoulder_desapio13.json --variant constrained,simple "
     "--coord shoulder_elv --from 0 --to 120 --steps 60 --muscles DELT1,DELT2,DELT3 "
     "--out /tmp/tlbf-momentarms"},
    {"mesh", "build/tlbf mesh info ../shared/data/arm26/Geometry/arm_r_humerus.vtp --json"},
    {"posture", "build/tlbf posture models/scenarios/fig11.json --out /tmp/tlbf-fig11"},
    {"reach", "build/tlbf reach models/scenarios/fig13.json --out /tmp/tlbf-fig13"},
    {"study", "build/tlbf study models/scenarios/arm26_so_study.json --out /tmp/tlbf-study"},
    {"effort",
     "build/tlbf effort ../shared/data/arm26/arm26.osim --state ../shared/data/arm26/"
     "reference_results_opensim-models/InverseKinematics/arm26_InverseKinematics.mot"},
    {"so",
     "build/tlbf so ../shared/data/arm26/arm26.osim ../shared/data/arm26/"
     "reference_results_opensim-models/InverseKinematics/arm26_InverseKinematics.mot "
     "--lowpass 6 --out /tmp/tlbf-arm26-so"},
    {"scene",
     "build/tlbf scene models/shoulder_desapio13.json --variant constrained --out "
     "/tmp/tlbf-shoulder.gltf"},
    {"render",
     "build/tlbf render ../shared/data/arm26/arm26.osim --view side --size 640x480 --out "
     "/tmp/tlbf-arm26.png"},
    {"view", "build/tlbf view models/shoulder_desapio13.json --variant simple --out /tmp/tlbf-view"},
};

const char *tlbf_cli_example(const char *command)
{
    for (size_t i = 0; i < sizeof cli_examples / sizeof cli_examples[0]; ++i)
        if (!strcmp(cli_examples[i].command, command)) return cli_examples[i].example;
    return NULL;
}

int tlbf_cli_begin(int argc, char **argv, tlbf_cli_option *options, int n_options,
                   const char **positional, int min_pos, int max_pos, int *n_positional,
                   void (*help)(void), const char *expected_args_message, int *exit_code)
{
    const int rc =
        tlbf_cli_parse(argc, argv, options, n_options, positional, max_pos, n_positional);
    if (rc < 0) {
        if (help) help();
        const char *example = tlbf_cli_example(argv[0]);
        if (help && example) printf("\nExample (from the project's root):\n  %s\n", example);
        *exit_code = TLBF_EXIT_OK;
        return 1;
    }
    if (rc) {
        *exit_code = rc;
        return 1;
    }
    if (expected_args_message && (*n_positional < min_pos || *n_positional > max_pos)) {
        tlbf_cli_error("%s", expected_args_message);
        *exit_code = TLBF_EXIT_USAGE;
        return 1;
    }
    *exit_code = TLBF_EXIT_OK;
    return 0;
}

int tlbf_cli_double(const char *option, const char *text, double *value)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (!text[0] || *end || errno || !isfinite(v)) {
        tlbf_cli_error("%s: '%s' is not a finite number", option, text);
        return TLBF_EXIT_USAGE;
    }
    *value = v;
    return 0;
}

int tlbf_cli_int(const char *option, const char *text, long *value)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (!text[0] || *end || errno) {
        tlbf_cli_error("%s: '%s' is not an integer", option, text);
        return TLBF_EXIT_USAGE;
    }
    *value = v;
    return 0;
}

const char *tlbf_cli_source_dir(void)
{
    const char *env = getenv("TLBF_SOURCE_DIR");
    return env && *env ? env : TLBF_SOURCE_DIR;
}

int tlbf_cli_make_dirs(const char *dir)
{
    char buf[4096];
    if (snprintf(buf, sizeof buf, "%s", dir) >= (int)sizeof buf) return -1;
    for (char *p = buf + 1; *p; ++p) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(buf, 0777) && errno != EEXIST) return -1;
        *p = '/';
    }
    return mkdir(buf, 0777) && errno != EEXIST ? -1 : 0;
}

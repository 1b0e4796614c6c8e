/* cmd_study.c - `tlbf study STUDY.json --out DIR`: a Monte Carlo study of
 * muscle parameters, one static optimization or moment-arm sweep per
 * sampled model, as one sweep on threads and, under mpirun, over MPI ranks
 * (docs/scaling.md, "Parameter studies"). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "sweep_cli.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf study STUDY.json --out DIR [--threads N] [--restart] [--quiet]\n"
           "       tlbf study STUDY.json --out DIR --write-model UNIT\n"
           "       mpirun -n N tlbf study STUDY.json --out DIR\n\n"
           "A Monte Carlo study of muscle parameters: the study names a base model, a motion,\n"
           "static optimization's options, N samples, a seed and the distributions of scale\n"
           "factors of max_isometric_force, optimal_fiber_length and tendon_slack_length.\n"
           "Each sample is one model, drawn from (seed, sample) alone, on which static\n"
           "optimization runs over the motion. A study with \"momentarms\" instead sweeps a\n"
           "coordinate of each model (path_point_offset displaces its path points, metres)\n"
           "and gives per muscle the peak |moment arm|, the one at mid-range and the length\n"
           "range (docs/scaling.md). Writes to DIR:\n"
           "  study.csv       one row per sample, in sample order: the factors drawn, per\n"
           "                  muscle the activation RMS, peak activation and peak force\n"
           "  summary.json    statistics over the samples, and the samples that failed\n"
           "  sweep.journal   the finished samples: a run stopped half-way resumes from it\n\n"
           "  --out DIR           output folder (created)\n"
           "  --threads N         threads of this process (default: every core; 1 per rank\n"
           "                      under mpirun unless given)\n"
           "  --restart           ignore and replace an existing journal instead of resuming\n"
           "  --quiet             no progress lines\n"
           "  --write-model UNIT  write sample UNIT's model to DIR/unitUNIT.json and stop\n"
           "                      (`tlbf so`/`momentarms` on it recompute the row)\n\n"
           "Progress (done/total, rate, time left) goes to stderr.\n");
}

static int write_model(const tlbf_study *st, const char *out, long unit)
{
    if (unit < 0 || unit >= tlbf_study_units(st))
        return tlbf_cli_error("study: --write-model %ld: the study has samples 0 to %ld", unit,
                              tlbf_study_units(st) - 1);
    char path[4200];
    snprintf(path, sizeof path, "%s/unit%ld.json", out, unit);
    tlbf_error err = {0};
    tlbf_model_desc d;
    int rc = tlbf_study_model(st, unit, &d, &err);
    if (rc) return tlbf_cli_report(&err);
    rc = tlbf_model_write_json(&d, path, &err);
    tlbf_model_desc_free(&d);
    if (rc) return tlbf_cli_report(&err);
    printf("sample %ld's model: %s\n", unit, path);
    return TLBF_EXIT_OK;
}

static int run(const tlbf_study *st, const tlbf_cli_sweep *c, int root)
{
    tlbf_error err = {0};
    char signature[512];
    if (tlbf_study_signature(st, signature, sizeof signature, &err)) return tlbf_cli_report(&err);
    tlbf_sweep_ops ops;
    tlbf_study_sweep_ops(st, &ops);
    tlbf_sweep_result res;
    if (tlbf_cli_sweep_run(c, signature, tlbf_study_units(st), &ops, root, &res))
        return TLBF_EXIT_FAIL;
    int code = TLBF_EXIT_OK;
    if (res.is_root) {
        if (tlbf_study_write(st, &res, c->out, &err)) code = tlbf_cli_report(&err);
        for (long u = 0; u < res.n_units; ++u)
            if (res.units[u].code)
                tlbf_cli_error("%s", res.units[u].message ? res.units[u].message : "failed");
        tlbf_cli_sweep_summary(c, &res);
        if (res.failed) code = TLBF_EXIT_FAIL;
    }
    tlbf_sweep_result_free(&res);
    return code;
}

int tlbf_cmd_study(int argc, char **argv)
{
    tlbf_cli_option o[] = {{"--out", 1, NULL},
                           {"--threads", 1, NULL},
                           {"--restart", 0, NULL},
                           {"--quiet", 0, NULL},
                           {"--write-model", 1, NULL}};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, 5, pos, 1, 1, &npos, help,
                       "study: expected one study file (tlbf study STUDY.json --out DIR)", &code))
        return code;
    if (!o[0].value) {
        tlbf_cli_error("study: --out DIR is required");
        return TLBF_EXIT_USAGE;
    }
    long threads = 0, unit = -1;
    if (o[1].value && tlbf_cli_threads(o[1].value, &threads)) return TLBF_EXIT_USAGE;
    if (o[4].value && tlbf_cli_int("--write-model", o[4].value, &unit)) return TLBF_EXIT_USAGE;
    if (tlbf_cli_sweep_check_mpi("study")) return TLBF_EXIT_FAIL;
    int root = tlbf_cli_launcher_rank() == 0;
    tlbf_study st;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    int rc = tlbf_study_read(pos[0], &st, &notes, &err);
    for (int i = 0; root && i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) return root ? tlbf_cli_report(&err) : TLBF_EXIT_FAIL;
    if (tlbf_cli_make_dirs(o[0].value)) {
        tlbf_study_free(&st);
        return tlbf_cli_error("%s: cannot create the output folder: %s", o[0].value,
                              strerror(errno));
    }
    code = o[4].value ? write_model(&st, o[0].value, unit)
                      : run(&st,
                            &(const tlbf_cli_sweep){"study", "samples", o[0].value, threads,
                                                    o[2].value != NULL, o[3].value != NULL},
                            root);
    tlbf_study_free(&st);
    return code;
}

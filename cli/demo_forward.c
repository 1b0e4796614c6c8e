/* demo_forward.c - the demo's `forward` step (demo_forward.h). */
#define _POSIX_C_SOURCE 200809L /* mkdtemp, clock_gettime */
#include "demo_forward.h"

#include "tlbf_analysis.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define FD "/arm26/reference_results_opensim-models/ForwardDynamics/PhysiologicalResults/"

/* RMS and worst of (ours - OpenSim) in column `label`; the rows coincide
 * (tlbf writes at the control nodes, which are OpenSim's steps). */
static double column_rms(const tlbf_table *ours, const tlbf_table *ref, const char *label,
                         double scale, double *worst, double *t_worst)
{
    int co = tlbf_table_find(ours, label), cr = tlbf_table_find(ref, label);
    int n = ours->n_rows < ref->n_rows ? ours->n_rows : ref->n_rows;
    if (co < 0 || cr < 0 || n == 0) return NAN;
    double s = 0;
    *worst = 0;
    for (int k = 0; k < n; ++k) {
        double e = scale *
            (ours->data[(size_t)k * ours->n_cols + co] - ref->data[(size_t)k * ref->n_cols + cr]);
        s += e * e;
        if (fabs(e) >= fabs(*worst)) *worst = e, *t_worst = ref->time[k];
    }
    return sqrt(s / n);
}

static int compare(const tlbf_system *sys, const tlbf_table *ref, const char *path,
                   tlbf_demo_forward *r, tlbf_error *err)
{
    tlbf_table ours;
    int rc = tlbf_table_read(path, &ours, err);
    if (rc) return rc;
    const char *angles[2] = {"r_shoulder_elev", "r_elbow_flex"};
    for (int k = 0; k < 2; ++k)
        r->angle_rms_deg[k] = column_rms(&ours, ref, angles[k], 180.0 / 3.14159265358979323846,
                                         &r->angle_worst_deg[k], &r->angle_worst_t[k]);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    r->activation_rms_max = 0;
    for (int i = 0; i < d->n_muscles; ++i) {
        char label[256];
        double w, tw;
        snprintf(label, sizeof label, "%s.activation", d->muscles[i].name);
        double rms = column_rms(&ours, ref, label, 1.0, &w, &tw);
        if (!(rms <= r->activation_rms_max)) {
            r->activation_rms_max = rms;
            snprintf(r->activation_worst_muscle, sizeof r->activation_worst_muscle, "%s",
                     d->muscles[i].name);
        }
    }
    tlbf_table_free(&ours);
    return 0;
}

int tlbf_demo_forward_run(const char *data_dir, const char *out_dir, tlbf_demo_forward *r,
                          tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    char model[4096], controls[4096], states[4096], tmp[64] = "";
    snprintf(model, sizeof model, "%s/arm26/arm26.osim", data_dir);
    snprintf(controls, sizeof controls, "%s" FD "arm26_controls.sto", data_dir);
    snprintf(states, sizeof states, "%s" FD "arm26_states.sto", data_dir);
    if (access(model, R_OK) || access(controls, R_OK) || access(states, R_OK))
        return tlbf_error_set(err, TLBF_EIO,
                              "%s: OpenSim's arm26 forward-dynamics results are "
                              "not there",
                              data_dir);
    if (!out_dir) {
        snprintf(tmp, sizeof tmp, "/tmp/tlbf-forward-XXXXXX");
        if (!mkdtemp(tmp)) return tlbf_error_set(err, TLBF_EIO, "cannot make a temporary folder");
        out_dir = tmp;
    }
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_controls c;
    tlbf_table ref;
    memset(&c, 0, sizeof c);
    memset(&ref, 0, sizeof ref);
    tlbf_osim_options oo = {0};
    tlbf_notes notes = {0, NULL};
    int rc = tlbf_model_read_osim(model, &oo, &d, &notes, err);
    tlbf_notes_free(&notes);
    if (rc) return rc;
    if (!rc) rc = tlbf_system_build(&d, &sys, err);
    if (!rc) rc = tlbf_controls_read(controls, &c, err);
    if (!rc) rc = tlbf_table_read(states, &ref, err);
    tlbf_forward_options o;
    tlbf_forward_options_default(&o);
    o.dynamics = TLBF_MUSCLE_DYNAMICS_OPENSIM2;
    o.states_source = states;
    tlbf_forward_result res;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (!rc) rc = tlbf_forward_run(sys, &c, &ref, &o, out_dir, &res, NULL, err);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    r->seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    if (!rc) {
        r->rows = res.rows;
        r->steps = res.steps;
        snprintf(r->states_path, sizeof r->states_path, "%s", tmp[0] ? "" : res.states_path);
        rc = compare(sys, &ref, res.states_path, r, err);
    }
    if (tmp[0] && !rc) {
        remove(res.states_path);
        remove(res.forces_path);
        remove(res.controls_path);
        rmdir(tmp);
    }
    tlbf_controls_free(&c);
    tlbf_table_free(&ref);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return rc;
}

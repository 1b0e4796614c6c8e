/* demo_forward.h - the demo's `forward` step: OpenSim's published arm26
 * forward run reproduced by tlbf forward (docs/forward.md). */
#ifndef TLBF_DEMO_FORWARD_H
#define TLBF_DEMO_FORWARD_H

#include "tlbf_base.h"

typedef struct tlbf_demo_forward {
    double angle_rms_deg[2]; /* r_shoulder_elev, r_elbow_flex */
    double angle_worst_deg[2], angle_worst_t[2];
    double activation_rms_max; /* the worst muscle's RMS */
    char activation_worst_muscle[128];
    long rows, steps;
    double seconds; /* wall time of the run */
    char states_path[1024];
} tlbf_demo_forward;

/* Runs the arm26 forward simulation of data_dir's ForwardDynamics/
 * PhysiologicalResults with OpenSim 2's muscle dynamics into out_dir (a
 * temporary folder, removed afterwards, when NULL) and compares the states
 * with OpenSim's. TLBF_EIO when the data are not there. */
int tlbf_demo_forward_run(const char *data_dir, const char *out_dir, tlbf_demo_forward *r,
                          tlbf_error *err);

#endif

/* so_compare.h - static optimization of arm26 against OpenSim's own results
 * (the reference data's StaticOptimization folder), for `tlbf demo`'s so
 * step; defined in cmd_so.c. */
#ifndef TLBF_CLI_SO_COMPARE_H
#define TLBF_CLI_SO_COMPARE_H

#include "tlbf_base.h"

typedef struct tlbf_so_comparison {
    int frames;
    double activation_rms; /* worst muscle's RMS difference */
    double force_rms;      /* N */
    char activation_muscle[64], force_muscle[64];
} tlbf_so_comparison;

/* Runs arm26's tutorial motion (lowpass 6 Hz, exponent 2) with or without
 * physiology (OpenSim 2's rules, as the reference was made) and compares with OpenSim's PhysiologicalResults or
 * NonphysiologicalResults under data_dir/arm26/. */
int tlbf_so_compare_arm26(const char *data_dir, int physiology, tlbf_so_comparison *out,
                          tlbf_error *err);

#endif

/* effort_options.c - defaults of the activation QP (tlbf_analysis.h). */
#include "tlbf_analysis.h"

#include <string.h>

void tlbf_effort_options_default(tlbf_effort_options *o) {
    memset(o, 0, sizeof *o);
    o->solver = TLBF_QP_SPHERE;
    o->physiology = 1;
    o->speed_scale = 1.0;
    tlbf_qp_options_default(&o->qp);
}

/* so_internal.h - static optimization's frame solver, shared by so_*.c only
 * (docs/static-optimization.md). */
#ifndef TLBF_SO_INTERNAL_H
#define TLBF_SO_INTERNAL_H

#include "forward_internal.h"
#include "tlbf_analysis.h"

typedef struct so_nlp so_nlp;

/* Everything one frame needs, sized at creation: no allocation per frame
 * (Ipopt, for P != 2, allocates inside its own solve). */
typedef struct so_ws {
    const tlbf_system *sys;
    tlbf_muscle_set *set;
    tlbf_so_options opt;
    int n, r, nres, nx;            /* coordinates, muscles, reserves, unknowns */
    int m;                         /* rows of G: independent coordinates */
    int constrained;               /* nc > 0: G = E^T */
    double *length, *L, *ldot, *E; /* r, r x n, r, n x m */
    double *gain, *passive;        /* F_ii (nx: reserves' optimal forces), r */
    double *tau_p, *demand;        /* n: -L^T f_pass, tau_id - tau_p */
    double *Aeq, *beq, *lb, *ub;   /* m x nx, m, nx, nx */
    double *x, *force;             /* nx */
    tlbf_qp_workspace *qp, *fallback;
    tlbf_qp_solution sol, fsol;
    double *fstorage; /* the fallback problem's arrays */
    so_nlp *nlp;      /* P != 2 */
    fwd_thelen2 *thelen2; /* r, OpenSim 2's rules with physiology; NULL otherwise */
} so_ws;

int so_ws_create(const tlbf_system *sys, const tlbf_so_options *opt, so_ws *ws, tlbf_error *err);
void so_ws_free(so_ws *ws);

/* Solve the frame at st (q, u and time set) for the inverse-dynamics forces
 * tau_id (n); fills fr (pointing into ws). */
int so_ws_solve(so_ws *ws, tlbf_state *st, const double *tau_id, tlbf_so_frame *fr,
                tlbf_error *err);

/* P != 2: minimize sum |x_i|^P s.t. Aeq x = beq, lb <= x <= ub through
 * Ipopt's C interface (so_nlp.c). */
int so_nlp_create(int nx, int m, so_nlp **nlp, tlbf_error *err);
void so_nlp_free(so_nlp *nlp);
int so_nlp_solve(so_nlp *nlp, double exponent, const double *Aeq, const double *beq,
                 const double *lb, const double *ub, double *x, int *iterations,
                 tlbf_qp_status *status, tlbf_error *err);

#endif

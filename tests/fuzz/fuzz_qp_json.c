/* fuzz_qp_json.c - libFuzzer target for the QP JSON reader
 * (tlbf_qp_parse_json): any bytes give a problem or an error that follows
 * the contract of fuzz_common.h. A problem passes tlbf_qp_validate with
 * consistent sizes, and written back (tlbf_qp_write_json) it reads back
 * bit-for-bit (check "roundtrip"). Solving is fuzz_qp_property's job.
 * docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_qp.h"

/* equal values (JSON has one zero: -0 reads back as 0; NaN never validates) */
static int same_matrix(const double *a, int lda, const double *b, int ldb, int rows, int cols)
{
    if ((a == NULL) != (b == NULL)) return 0;
    for (int j = 0; a && j < cols; ++j)
        for (int i = 0; i < rows; ++i)
            if (!(a[i + (size_t)j * lda] == b[i + (size_t)j * ldb])) return 0;
    return 1;
}

static int same_array(const double *a, const double *b, size_t n)
{
    return same_matrix(a, 1, b, 1, 1, (int)n);
}

static void check_round_trip(const tlbf_qp_problem *p)
{
    tlbf_error err;
    const char *path = fuzz_scratch_path(0, "roundtrip_qp.json");
    int rc = tlbf_qp_write_json(path, p, &err);
    fuzz_check_result("tlbf_qp_write_json", rc, &err, path);
    FUZZ_REQUIRE(rc == TLBF_OK, "a validated problem does not write: %s", err.message);
    tlbf_qp_owned back;
    rc = tlbf_qp_read_json(path, &back, &err);
    fuzz_check_result("tlbf_qp_read_json", rc, &err, path);
    FUZZ_REQUIRE(rc == TLBF_OK, "a written problem does not read back: %s", err.message);
    const tlbf_qp_problem *q = &back.p;
    FUZZ_REQUIRE(q->n == p->n && q->m_ineq == p->m_ineq && q->m_eq == p->m_eq,
                 "sizes %d/%d/%d read back as %d/%d/%d", p->n, p->m_ineq, p->m_eq, q->n, q->m_ineq,
                 q->m_eq);
    const size_t n = (size_t)p->n;
    FUZZ_REQUIRE(same_matrix(p->H, p->ldh, q->H, q->ldh, p->n, p->n), "H differs");
    FUZZ_REQUIRE(same_array(p->f, q->f, n), "f differs");
    FUZZ_REQUIRE(same_matrix(p->A, p->lda, q->A, q->lda, p->m_ineq, p->n), "A differs");
    FUZZ_REQUIRE(same_array(p->b, q->b, (size_t)p->m_ineq), "b differs");
    FUZZ_REQUIRE(same_matrix(p->Aeq, p->ldaeq, q->Aeq, q->ldaeq, p->m_eq, p->n), "Aeq differs");
    FUZZ_REQUIRE(same_array(p->beq, q->beq, (size_t)p->m_eq), "beq differs");
    FUZZ_REQUIRE(same_array(p->lb, q->lb, n) && same_array(p->ub, q->ub, n), "bounds differ");
    tlbf_qp_owned_free(&back);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_qp_owned o;
    tlbf_error err;
    char *text = fuzz_text(data, size);
    int rc = tlbf_qp_parse_json(text, "fuzz_qp.json", &o, &err);
    fuzz_check_result("tlbf_qp_parse_json", rc, &err, "fuzz_qp.json");
    if (rc == TLBF_OK) {
        const tlbf_qp_problem *p = &o.p;
        FUZZ_REQUIRE(p->n >= 1 && p->m_ineq >= 0 && p->m_eq >= 0, "sizes %d/%d/%d", p->n, p->m_ineq,
                     p->m_eq);
        FUZZ_REQUIRE((p->m_ineq == 0 || (p->A && p->b && p->lda >= p->m_ineq)) &&
                         (p->m_eq == 0 || (p->Aeq && p->beq && p->ldaeq >= p->m_eq)) &&
                         (!p->H || p->ldh >= p->n),
                     "a block is missing or its leading dimension is short");
        rc = tlbf_qp_validate(p, &err);
        fuzz_check_result("tlbf_qp_validate", rc, &err, NULL);
        FUZZ_REQUIRE(rc == TLBF_OK, "the reader returned a problem that fails validation: %s",
                     err.message);
        if (fuzz_check_enabled("roundtrip")) check_round_trip(p);
        tlbf_qp_owned_free(&o);
    }
    free(text);
    return 0;
}

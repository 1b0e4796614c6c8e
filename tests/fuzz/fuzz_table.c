/* fuzz_table.c - libFuzzer target for the OpenSim storage reader
 * (tlbf_table_read, .sto/.mot; it reads a path, so the bytes go to a
 * scratch file): any bytes give a table or an error that follows the
 * contract of fuzz_common.h. A table has labels, finite strictly increasing
 * times and n_rows x n_cols values; written back (tlbf_table_write) it reads
 * back equal (check "roundtrip"). The reader names the file by its base
 * name, so that is what the message must contain. docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_io.h"

#include <math.h>

static int same_value(double a, double b)
{
    return (isnan(a) && isnan(b)) || (a == b && signbit(a) == signbit(b));
}

static void check_table(const tlbf_table *t)
{
    FUZZ_REQUIRE(t->name != NULL, "table without a name");
    FUZZ_REQUIRE(t->n_rows >= 0 && t->n_cols >= 0 && t->n_rows <= t->capacity,
                 "rows %d, columns %d, capacity %d", t->n_rows, t->n_cols, t->capacity);
    FUZZ_REQUIRE(t->in_degrees == 0 || t->in_degrees == 1, "in_degrees %d", t->in_degrees);
    for (int c = 0; c < t->n_cols; ++c)
        FUZZ_REQUIRE(t->labels[c] && t->labels[c][0], "column %d has no label", c);
    for (int r = 0; r < t->n_rows; ++r) {
        FUZZ_REQUIRE(isfinite(t->time[r]), "time[%d] = %g", r, t->time[r]);
        FUZZ_REQUIRE(r == 0 || t->time[r] > t->time[r - 1], "time[%d] = %.17g after %.17g", r,
                     t->time[r], t->time[r - 1]);
    }
    /* every value is read: touch them all so ASan sees the whole array */
    double sum = 0;
    for (size_t i = 0; i < (size_t)t->n_rows * (size_t)t->n_cols; ++i)
        sum += t->data[i] == t->data[i];
    FUZZ_REQUIRE(sum <= (double)t->n_rows * t->n_cols, "impossible count");
}

static void check_round_trip(const tlbf_table *t)
{
    tlbf_error err;
    const char *path = fuzz_scratch_path(1, "roundtrip.sto");
    int rc = tlbf_table_write(path, t, &err);
    fuzz_check_result("tlbf_table_write", rc, &err, path);
    if (rc != TLBF_OK)
        return; /* a label the writer refuses (a carriage return): its message was checked */
    tlbf_table back;
    rc = tlbf_table_read(path, &back, &err);
    fuzz_check_result("tlbf_table_read (round trip)", rc, &err, "roundtrip.sto");
    FUZZ_REQUIRE(rc == TLBF_OK, "a written table does not read back: %s", err.message);
    FUZZ_REQUIRE(back.n_rows == t->n_rows && back.n_cols == t->n_cols &&
                     back.in_degrees == t->in_degrees,
                 "read back %d x %d (degrees %d), wrote %d x %d (degrees %d)", back.n_rows,
                 back.n_cols, back.in_degrees, t->n_rows, t->n_cols, t->in_degrees);
    /* a name with a carriage return (kept when NUL bytes follow it on its
     * line) is written as is and loses it on reading: docs/fuzzing.md */
    FUZZ_REQUIRE(!t->name[0] || strchr(t->name, '\r') || !strcmp(back.name, t->name),
                 "name '%s' read back as '%s'", t->name, back.name);
    for (int c = 0; c < t->n_cols; ++c)
        FUZZ_REQUIRE(!strcmp(back.labels[c], t->labels[c]), "label '%s' read back as '%s'",
                     t->labels[c], back.labels[c]);
    for (int r = 0; r < t->n_rows; ++r) {
        FUZZ_REQUIRE(back.time[r] == t->time[r], "time %.17g read back as %.17g", t->time[r],
                     back.time[r]);
        for (int c = 0; c < t->n_cols; ++c) {
            size_t i = (size_t)r * (size_t)t->n_cols + (size_t)c;
            FUZZ_REQUIRE(same_value(back.data[i], t->data[i]),
                         "row %d column '%s': %.17g read back as %.17g", r, t->labels[c],
                         t->data[i], back.data[i]);
        }
    }
    tlbf_table_free(&back);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_table t;
    tlbf_error err;
    const char *path = fuzz_scratch_write(0, "fuzz.sto", data, size);
    int rc = tlbf_table_read(path, &t, &err);
    fuzz_check_result("tlbf_table_read", rc, &err, "fuzz.sto");
    if (rc == TLBF_OK) {
        check_table(&t);
        if (fuzz_check_enabled("roundtrip")) check_round_trip(&t);
        for (int c = 0; c < t.n_cols; ++c)
            FUZZ_REQUIRE(tlbf_table_find(&t, t.labels[c]) >= 0, "label '%s' not found",
                         t.labels[c]);
        tlbf_table_free(&t);
    }
    return 0;
}

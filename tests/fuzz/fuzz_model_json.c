/* fuzz_model_json.c - libFuzzer target for the native JSON model reader
 * (tlbf_model_read_json_string, tlbf_model_read_json, tlbf_model_json_variants):
 * any bytes give a validated description or an error that follows the
 * contract of fuzz_common.h; a description writes (tlbf_model_write_json_string)
 * and reads back equal (check "roundtrip"). docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_model.h"

enum { MAX_VARIANTS_READ = 4 }; /* each variant is a full read: keep inputs fast */

static void check_round_trip(const tlbf_model_desc *d, const char *source)
{
    char *text = NULL;
    tlbf_error err;
    int rc = tlbf_model_write_json_string(d, &text, &err);
    fuzz_check_result("tlbf_model_write_json_string", rc, &err, NULL);
    FUZZ_REQUIRE(rc == TLBF_OK, "%s: a model that read and validated does not write: %s", source,
                 err.message);
    tlbf_model_desc back;
    rc = tlbf_model_read_json_string(text, "roundtrip.json", NULL, &back, &err);
    fuzz_check_result("tlbf_model_read_json_string (round trip)", rc, &err, "roundtrip.json");
    FUZZ_REQUIRE(rc == TLBF_OK, "%s: the written model does not read back: %s\n%s", source,
                 err.message, text);
    FUZZ_REQUIRE(tlbf_model_desc_equal(d, &back),
                 "%s: the model read back differs from the one written:\n%s", source, text);
    tlbf_model_desc_free(&back);
    free(text);
}

/* A description a reader returned: it validates (the readers validate
 * before returning) and survives the round trip. Frees d. */
static void check_model(tlbf_model_desc *d, const char *source)
{
    tlbf_error err;
    int rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, &err);
    fuzz_check_result("tlbf_model_desc_validate_ex", rc, &err, NULL);
    FUZZ_REQUIRE(rc == TLBF_OK, "%s: the reader returned a model that fails validation: %s", source,
                 err.message);
    if (fuzz_check_enabled("roundtrip")) check_round_trip(d, source);
    tlbf_model_desc_free(d);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_model_desc d;
    tlbf_error err;
    char *text = fuzz_text(data, size);
    int rc = tlbf_model_read_json_string(text, "fuzz.json", NULL, &d, &err);
    fuzz_check_result("tlbf_model_read_json_string", rc, &err, "fuzz.json");
    if (rc == TLBF_OK) check_model(&d, "fuzz.json");
    free(text);

    /* the file entry points see every byte (embedded NULs included) */
    const char *path = fuzz_scratch_write(0, "fuzz.json", data, size);
    char **names = NULL;
    int n_names = 0;
    rc = tlbf_model_json_variants(path, &names, &n_names, &err);
    fuzz_check_result("tlbf_model_json_variants", rc, &err, path);
    FUZZ_REQUIRE(rc != TLBF_OK || n_names == 0 || names != NULL, "%d variants but no names",
                 n_names);
    for (int i = -1; i < n_names && i < MAX_VARIANTS_READ; ++i) {
        const char *variant = i < 0 ? NULL : names[i];
        rc = tlbf_model_read_json(path, variant, &d, &err);
        fuzz_check_result("tlbf_model_read_json", rc, &err, path);
        if (rc == TLBF_OK) check_model(&d, path);
    }
    for (int i = 0; i < n_names; ++i)
        free(names[i]);
    free(names);
    return 0;
}

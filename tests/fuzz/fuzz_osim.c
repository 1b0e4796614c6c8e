/* fuzz_osim.c - libFuzzer target for the .osim reader
 * (tlbf_model_read_osim_memory), strict and lenient alternately: any bytes
 * give a description or an error that follows the contract of
 * fuzz_common.h, never a crash, a leak or a hang. The reader leaves mass
 * validation to its caller (docs/opensim-import.md), so a description must
 * only satisfy the validator's contract; one that validates must also
 * convert: write as native JSON and read back equal (check "roundtrip", what
 * `tlbf convert` does). The same bytes also go through the setup-file reader
 * (tlbf_setup_read_memory), which shares the XML layer. docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_model.h"

static void check_convert(const tlbf_model_desc *d)
{
    char *text = NULL;
    tlbf_error err;
    int rc = tlbf_model_write_json_string(d, &text, &err);
    fuzz_check_result("tlbf_model_write_json_string", rc, &err, NULL);
    FUZZ_REQUIRE(rc == TLBF_OK, "a validated .osim model does not write as JSON: %s", err.message);
    tlbf_model_desc back;
    rc = tlbf_model_read_json_string(text, "converted.json", NULL, &back, &err);
    fuzz_check_result("tlbf_model_read_json_string (converted)", rc, &err, "converted.json");
    FUZZ_REQUIRE(rc == TLBF_OK, "the converted model does not read back: %s\n%s", err.message,
                 text);
    FUZZ_REQUIRE(tlbf_model_desc_equal(d, &back),
                 "the converted model read back differs from the .osim one:\n%s", text);
    tlbf_model_desc_free(&back);
    free(text);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_model_desc d;
    tlbf_notes notes = {0, NULL};
    tlbf_error err;
    tlbf_osim_options opt = {(int)(size & 1)};
    int rc =
        tlbf_model_read_osim_memory((const char *)data, size, "fuzz.osim", &opt, &d, &notes, &err);
    fuzz_check_result("tlbf_model_read_osim_memory", rc, &err, "fuzz.osim");
    for (int i = 0; i < notes.count; ++i)
        FUZZ_REQUIRE(notes.lines[i] && notes.lines[i][0], "note %d is empty", i);
    if (rc == TLBF_OK) {
        int full = tlbf_model_desc_validate(&d, &err);
        fuzz_check_result("tlbf_model_desc_validate", full, &err, "fuzz.osim");
        int kinematic = tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err);
        fuzz_check_result("tlbf_model_desc_validate_ex", kinematic, &err, "fuzz.osim");
        FUZZ_REQUIRE(full != TLBF_OK || kinematic == TLBF_OK,
                     "a model passes full validation but not the kinematic one: %s", err.message);
        if (kinematic == TLBF_OK && fuzz_check_enabled("roundtrip")) check_convert(&d);
        tlbf_model_desc_free(&d);
    }
    tlbf_notes_free(&notes);
    tlbf_setup setup;
    rc = tlbf_setup_read_memory((const char *)data, size, "fuzz_setup.xml", &setup, &err);
    fuzz_check_result("tlbf_setup_read_memory", rc, &err, "fuzz_setup.xml");
    return 0;
}

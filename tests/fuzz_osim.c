/* fuzz_osim.c - libFuzzer target for the .osim reader: any bytes must give
 * either a description (which is then validated and freed) or an error,
 * never a crash, a leak or a hang. Built with -DTLBF_FUZZ=ON and clang;
 * docs/opensim-import.md gives the command. */
#include "tlbf_model.h"

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_model_desc d;
    tlbf_notes notes;
    tlbf_error err;
    tlbf_osim_options opt = {(int)(size & 1)}; /* both strict and lenient */
    if (tlbf_model_read_osim_memory((const char *)data, size, "fuzz.osim", &opt, &d, &notes,
                                    &err) == TLBF_OK) {
        (void)tlbf_model_desc_validate(&d, &err);
        (void)tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err);
        tlbf_model_desc_free(&d);
    }
    tlbf_notes_free(&notes);
    return 0;
}

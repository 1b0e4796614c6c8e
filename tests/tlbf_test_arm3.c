/* tlbf_test_arm3.c - the planar 3-link arm of tlbf_test_arm3.h. */
#include "tlbf_test_arm3.h"
#include "tlbf_test_util.h"

#include <stdio.h>

void tlbf_test_write_arm3(const char *path, int n_muscles, const char *muscle_fields)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"format\": \"tlbf-model-1\", \"name\": \"arm3\", \"gravity\": [0, %.17g, 0],\n"
            " \"bodies\": [\n",
            -ARM3_G0);
    for (int i = 0; i < 3; ++i)
        fprintf(f,
                "  {\"name\": \"link%d\", \"mass\": %.17g, \"mass_center\": [%.17g, 0, 0], "
                "\"inertia\": [0.001, 0.001, 0.001, 0, 0, 0]}%s\n",
                i + 1, ARM3_MASS[i], ARM3_MC[i], i < 2 ? "," : "");
    fprintf(f,
            " ],\n \"coordinates\": [\n"
            "  {\"name\": \"q1\", \"range\": [-1.5, 1.5]},\n"
            "  {\"name\": \"q2\", \"range\": [-2.5, 2.5]},\n"
            "  {\"name\": \"q3\", \"range\": [-2.5, 2.5]}],\n \"joints\": [\n");
    const char *parent[3] = {"ground", "link1", "link2"};
    const double at[3] = {0, ARM3_LEN[0], ARM3_LEN[1]};
    for (int i = 0; i < 3; ++i)
        fprintf(f,
                "  {\"name\": \"j%d\", \"type\": \"pin\", \"parent\": \"%s\", \"child\": "
                "\"link%d\", \"in_parent\": {\"translation\": [%.17g, 0, 0]}, "
                "\"coordinates\": [\"q%d\"]}%s\n",
                i + 1, parent[i], i + 1, at[i], i + 1, i < 2 ? "," : "");
    fprintf(f, " ],\n \"muscles\": [\n");
    for (int i = 0; i < n_muscles; ++i) {
        const int j = i % 3;
        fprintf(f,
                "  %s{\"name\": \"m%d%s\", \"class\": \"PathActuator\", \"max_isometric_force\": "
                "%.17g%s, \"path_points\": [\n"
                "    {\"name\": \"o\", \"body\": \"%s\", \"location\": [%.17g, %.17g, 0]},\n"
                "    {\"name\": \"i\", \"body\": \"link%d\", \"location\": [%.17g, 0, 0]}]}\n",
                i ? "," : "", j + 1, i < 3 ? "f" : "e", ARM3_F0[j], muscle_fields, parent[j], at[j],
                i < 3 ? ARM3_HGT[j] : -ARM3_HGT[j], j + 1, ARM3_BB[j]);
    }
    fprintf(f, " ]}\n");
    fclose(f);
}

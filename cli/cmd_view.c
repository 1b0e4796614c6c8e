/* cmd_view.c - `tlbf view MODEL [--motion FILE] [--results DIR] --out DIR`:
 * a static page for the browser, openable from disk (docs/views.md). */
#define _POSIX_C_SOURCE 200809L /* opendir, mkdir */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "scene_cli.h"

static void help(void)
{
    printf("usage: tlbf view MODEL [--motion FILE] [--results DIR] --out DIR\n"
           "\n"
           "Write a page to look at the model in a browser: open DIR/index.html from\n"
           "disk (no server). Bones, muscle paths over their wrap surfaces, a time\n"
           "slider and play button over the motion, muscles coloured by a result\n"
           "column, a list to show or hide each muscle, and the plot of the selected\n"
           "muscle (moment arm about a coordinate, path length, or a result column).\n"
           "three.js is copied into DIR from the project's node_modules (npm ci).\n"
           "\n"
           "options:\n"
           "%s"
           "  --results DIR      .sto/.mot files whose columns are named after muscles\n"
           "                     (activations, forces, ...): offered for colour and plot\n"
           "  --out DIR          the page's folder (created if missing)\n"
           "  --help             this text\n"
           "\n"
           "Environment: TLBF_THREE_JS names three.min.js when it is not in the\n"
           "project's node_modules/three/build/.\n"
           "\n"
           "Exit status: 0 written, 1 error (model, motion, output, three.js), 2 usage.\n",
           tlbf_cli_scene_help);
}

static int copy_file(const char *from, const char *dir, const char *name, tlbf_error *err)
{
    char to[4096];
    snprintf(to, sizeof to, "%s/%s", dir, name);
    FILE *in = fopen(from, "rb");
    if (!in) return tlbf_error_set(err, TLBF_EIO, "%s: cannot read: %s", from, strerror(errno));
    FILE *out = fopen(to, "wb");
    if (!out) {
        fclose(in);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", to, strerror(errno));
    }
    char buf[65536];
    size_t n;
    int ok = 1;
    while (ok && (n = fread(buf, 1, sizeof buf, in)) > 0)
        ok = fwrite(buf, 1, n, out) == n;
    fclose(in);
    if (fclose(out)) ok = 0;
    return ok ? 0 : tlbf_error_set(err, TLBF_EIO, "%s: cannot write", to);
}

/* Every .sto/.mot of dir, named by file stem. */
typedef struct results {
    int n;
    tlbf_table t[32];
    char *name[32];
} results;

static int read_results(const char *dir, results *r, tlbf_error *err)
{
    DIR *d = opendir(dir);
    if (!d)
        return tlbf_error_set(err, TLBF_EIO, "--results %s: cannot open: %s", dir, strerror(errno));
    struct dirent *e;
    int rc = 0;
    while (!rc && (e = readdir(d)) && r->n < 32) {
        const char *dot = strrchr(e->d_name, '.');
        if (!dot || (strcmp(dot, ".sto") && strcmp(dot, ".mot"))) continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        memset(&r->t[r->n], 0, sizeof r->t[0]);
        if ((rc = tlbf_table_read(path, &r->t[r->n], err))) break;
        r->name[r->n] = tlbf_strdup(e->d_name);
        if (r->name[r->n]) r->name[r->n][dot - e->d_name] = '\0';
        ++r->n;
    }
    closedir(d);
    return rc;
}

static void free_results(results *r)
{
    for (int k = 0; k < r->n; ++k) {
        tlbf_table_free(&r->t[k]);
        free(r->name[k]);
    }
}

static int write_page(const tlbf_scene *sc, const char *out, const results *res, tlbf_error *err)
{
    if (mkdir(out, 0755) && errno != EEXIST)
        return tlbf_error_set(err, TLBF_EIO, "--out %s: cannot create the folder: %s", out,
                              strerror(errno));
    char src[4096], three[4096], data[4096];
    const char *env = getenv("TLBF_THREE_JS");
    if (env)
        snprintf(three, sizeof three, "%s", env);
    else
        snprintf(three, sizeof three, "%s/node_modules/three/build/three.min.js",
                 tlbf_cli_source_dir());
    FILE *probe = fopen(three, "rb");
    if (!probe)
        return tlbf_error_set(err, TLBF_EIO,
                              "%s: three.js not found (run `npm ci` in %s, as scripts/run.sh does, "
                              "or set TLBF_THREE_JS)",
                              three, tlbf_cli_source_dir());
    fclose(probe);
    snprintf(data, sizeof data, "%s/scene.js", out);
    int rc =
        tlbf_scene_write_page_data(sc, data, res->n, res->t, (const char *const *)res->name, err);
    if (!rc) rc = copy_file(three, out, "three.min.js", err);
    snprintf(src, sizeof src, "%s/viewer/index.html", tlbf_cli_source_dir());
    if (!rc) rc = copy_file(src, out, "index.html", err);
    snprintf(src, sizeof src, "%s/viewer/viewer.js", tlbf_cli_source_dir());
    if (!rc) rc = copy_file(src, out, "viewer.js", err);
    return rc;
}

int tlbf_cmd_view(int argc, char **argv)
{
    enum { O_RESULTS = SCENE_OPT_COUNT, O_OUT, O_COUNT };
    tlbf_cli_option o[O_COUNT];
    tlbf_cli_scene_options(o);
    o[O_RESULTS] = (tlbf_cli_option){"--results", 1, NULL};
    o[O_OUT] = (tlbf_cli_option){"--out", 1, NULL};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, O_COUNT, pos, 1, 1, &npos, help, "view: expected one MODEL",
                       &code))
        return code;
    if (!o[O_OUT].value) return tlbf_cli_error("view: --out DIR is required"), TLBF_EXIT_USAGE;
    tlbf_error err = {0};
    static results res;
    memset(&res, 0, sizeof res);
    if (o[O_RESULTS].value && read_results(o[O_RESULTS].value, &res, &err)) {
        free_results(&res);
        return tlbf_cli_report(&err);
    }
    tlbf_cli_scene s;
    if ((code = tlbf_cli_scene_load(pos[0], o, 30.0, NULL, NULL, &s))) {
        free_results(&res);
        return code;
    }
    int rc = write_page(s.scene, o[O_OUT].value, &res, &err);
    if (!rc)
        printf("view: %s/index.html: %d muscles, %d frame(s), %d result file(s)\n", o[O_OUT].value,
               s.scene->n_muscles, s.scene->n_frames, res.n);
    tlbf_cli_scene_free(&s);
    free_results(&res);
    return rc ? tlbf_cli_report(&err) : TLBF_EXIT_OK;
}

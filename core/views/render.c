/* render.c - a scene frame drawn offscreen by Mesa (OSMesa: software
 * rendering, no display or GPU needed) through OpenGL's fixed pipeline, and
 * PNG through libpng (docs/views.md). */
#include <GL/gl.h>
#include <GL/osmesa.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_views.h"

int tlbf_view_dir_from_name(const char *name)
{
    static const char *const names[] = {"front", "side", "top", "iso"};
    for (int k = 0; name && k < 4; ++k)
        if (!strcmp(name, names[k])) return k;
    return -1;
}

/* The camera's forward, up and right axes for a view (OpenSim's axes: x
 * anterior, y up, z to the right). */
static void camera_axes(tlbf_view_dir v, double fwd[3], double up[3], double right[3])
{
    static const double f[4][3] = {
        {-1, 0, 0}, {0, 0, -1}, {0, -1, 0}, {-0.57735, -0.57735, -0.57735}};
    static const double u[4][3] = {{0, 1, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}};
    memcpy(fwd, f[v], 3 * sizeof *fwd);
    double w[3] = {u[v][0], u[v][1], u[v][2]};
    right[0] = fwd[1] * w[2] - fwd[2] * w[1], right[1] = fwd[2] * w[0] - fwd[0] * w[2];
    right[2] = fwd[0] * w[1] - fwd[1] * w[0];
    const double n = sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
    for (int i = 0; i < 3; ++i)
        right[i] /= n;
    up[0] = right[1] * fwd[2] - right[2] * fwd[1], up[1] = right[2] * fwd[0] - right[0] * fwd[2];
    up[2] = right[0] * fwd[1] - right[1] * fwd[0];
}

/* Orthographic camera framing the box [lo, hi] with a margin. */
static void set_camera(tlbf_view_dir v, const double lo[3], const double hi[3], int w, int h)
{
    double fwd[3], up[3], right[3], c[3];
    camera_axes(v, fwd, up, right);
    for (int i = 0; i < 3; ++i)
        c[i] = 0.5 * (lo[i] + hi[i]);
    /* half extents of the box's corners on the screen axes */
    double ex = 0, ey = 0, ez = 0;
    for (int k = 0; k < 8; ++k) {
        double p[3] = {k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]};
        double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        ex = fmax(ex, fabs(d[0] * right[0] + d[1] * right[1] + d[2] * right[2]));
        ey = fmax(ey, fabs(d[0] * up[0] + d[1] * up[1] + d[2] * up[2]));
        ez = fmax(ez, fabs(d[0] * fwd[0] + d[1] * fwd[1] + d[2] * fwd[2]));
    }
    const double aspect = (double)w / h, margin = 1.08;
    double sx = fmax(ex, ey * aspect) * margin, sy = sx / aspect;
    if (!(sx > 0)) sx = sy = 1;
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(-sx, sx, -sy, sy, -2 * ez - 1e-3, 2 * ez + 1e-3);
    glMatrixMode(GL_MODELVIEW);
    const double M[16] = {right[0], up[0], -fwd[0], 0, right[1], up[1], -fwd[1], 0,
                          right[2], up[2], -fwd[2], 0, 0,        0,     0,       1};
    glLoadMatrixd(M);
    glTranslated(-c[0], -c[1], -c[2]);
}

static void push_pose(const tlbf_sb_transform *X)
{
    const double M[16] = {X->R[0], X->R[1], X->R[2], 0, X->R[3], X->R[4], X->R[5], 0,
                          X->R[6], X->R[7], X->R[8], 0, X->p[0], X->p[1], X->p[2], 1};
    glPushMatrix();
    glMultMatrixd(M);
}

/* Triangles with flat normals (bone meshes are fine enough to look smooth). */
static void draw_mesh(const tlbf_mesh *m)
{
    glBegin(GL_TRIANGLES);
    for (int t = 0; t < m->n_triangles; ++t) {
        const int *tr = m->triangles + 3 * t;
        const double *a = m->vertices + 3 * tr[0], *b = m->vertices + 3 * tr[1],
                     *c = m->vertices + 3 * tr[2];
        const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        glNormal3d(u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]);
        glVertex3dv(a);
        glVertex3dv(b);
        glVertex3dv(c);
    }
    glEnd();
}

static void draw_bones(const tlbf_scene *sc, const tlbf_scene_frame *fr, const char *mask_body)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    for (int k = 0; k < sc->n_bones; ++k) {
        const int b = sc->bones[k].body;
        if (mask_body && strcmp(d->bodies[b].name, mask_body)) continue;
        push_pose(&fr->body_pose[b]);
        draw_mesh(&sc->bones[k].mesh);
        glPopMatrix();
    }
}

static int draw_wraps(const tlbf_scene *sc, const tlbf_scene_frame *fr, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    glColor4f(0.35f, 0.60f, 0.90f, 0.30f);
    for (int w = 0; w < d->n_wrap_objects; ++w) {
        const tlbf_wrap_object_desc *wo = &d->wrap_objects[w];
        if (!wo->active) continue;
        tlbf_mesh m;
        int rc = tlbf_scene_wrap_mesh(wo, &m, err);
        if (rc) return rc;
        tlbf_sb_transform F;
        tlbf_rotation_from_xyz(wo->frame.rotation_xyz, F.R);
        memcpy(F.p, wo->frame.translation, sizeof F.p);
        push_pose(&fr->body_pose[wo->body]);
        push_pose(&F);
        draw_mesh(&m);
        glPopMatrix();
        glPopMatrix();
        tlbf_mesh_free(&m);
    }
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    return TLBF_OK;
}

static void draw_lines(const tlbf_scene *sc, const tlbf_scene_frame *fr, double size, int height)
{
    glDisable(GL_LIGHTING);
    glEnable(GL_LINE_SMOOTH);
    glLineWidth((float)fmax(1.5, height / 300.0));
    for (int i = 0; i < sc->n_muscles; ++i) {
        float rgb[3];
        tlbf_scene_muscle_color(fr->value[i], sc->value_max, rgb);
        glColor3fv(rgb);
        glBegin(GL_LINE_STRIP);
        for (int k = fr->poly_start[i]; k < fr->poly_start[i + 1]; ++k)
            glVertex3dv(fr->poly + 3 * k);
        glEnd();
    }
    glPointSize((float)fmax(2.0, height / 200.0));
    glColor3f(0.10f, 0.10f, 0.70f);
    glBegin(GL_POINTS);
    for (int k = 0; k < sc->n_points; ++k)
        if (isfinite(fr->point[3 * k])) glVertex3dv(fr->point + 3 * k);
    glEnd();
    glLineWidth(1.0f);
    glBegin(GL_LINES); /* body frames: x red, y green, z blue */
    for (int b = 0; b < sc->n_bodies; ++b) {
        const tlbf_sb_transform *X = &fr->body_pose[b];
        for (int a = 0; a < 3; ++a) {
            glColor3f(a == 0, a == 1, a == 2);
            glVertex3dv(X->p);
            glVertex3d(X->p[0] + 0.03 * size * X->R[3 * a], X->p[1] + 0.03 * size * X->R[3 * a + 1],
                       X->p[2] + 0.03 * size * X->R[3 * a + 2]);
        }
    }
    glEnd();
}

static void lights(void)
{
    const GLfloat dir[4] = {0.3f, 0.5f, 1.0f, 0.0f}, diffuse[4] = {0.85f, 0.85f, 0.85f, 1};
    const GLfloat ambient[4] = {0.30f, 0.30f, 0.30f, 1};
    glMatrixMode(GL_MODELVIEW);
    glPushMatrix();
    glLoadIdentity(); /* a light fixed to the camera */
    glLightfv(GL_LIGHT0, GL_POSITION, dir);
    glPopMatrix();
    glLightfv(GL_LIGHT0, GL_DIFFUSE, diffuse);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
    glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
    glEnable(GL_LIGHTING);
    glEnable(GL_LIGHT0);
    glEnable(GL_COLOR_MATERIAL);
    glEnable(GL_NORMALIZE);
}

static int draw(const tlbf_scene *sc, const tlbf_render_options *o, int w, int h, tlbf_error *err)
{
    const tlbf_scene_frame *fr = &sc->frames[o->frame];
    double lo[3], hi[3];
    if (o->fit_box)
        memcpy(lo, o->fit_box, sizeof lo), memcpy(hi, o->fit_box + 3, sizeof hi);
    else
        tlbf_scene_bounds(sc, o->frame, lo, hi);
    const double size = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    glViewport(0, 0, w, h);
    if (o->mask_body)
        glClearColor(0, 0, 0, 1);
    else
        glClearColor(0.97f, 0.97f, 0.96f, 1);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    set_camera(o->view, lo, hi, w, h);
    if (o->mask_body) {
        glColor3f(1, 1, 1);
        draw_bones(sc, fr, o->mask_body);
        return TLBF_OK;
    }
    lights();
    glColor3f(0.89f, 0.85f, 0.76f);
    draw_bones(sc, fr, NULL);
    draw_lines(sc, fr, size, h);
    glEnable(GL_LIGHTING);
    return draw_wraps(sc, fr, err);
}

int tlbf_scene_render(const tlbf_scene *sc, const tlbf_render_options *opt, unsigned char *rgba,
                      tlbf_error *err)
{
    tlbf_render_options o = *opt;
    const int w = o.width > 0 ? o.width : 1280, h = o.height > 0 ? o.height : 960;
    if (w > 16384 || h > 16384)
        return tlbf_error_set(err, TLBF_EINVAL, "image %d x %d: at most 16384 on a side", w, h);
    if (o.frame < 0 || o.frame >= sc->n_frames)
        return tlbf_error_set(err, TLBF_EINVAL, "frame %d: the scene has %d", o.frame,
                              sc->n_frames);
    if ((int)o.view < 0 || o.view > TLBF_VIEW_ISO) o.view = TLBF_VIEW_FRONT;
    OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    if (!ctx) return tlbf_error_set(err, TLBF_EUNSUPPORTED, "OSMesa: cannot create a context");
    if (!OSMesaMakeCurrent(ctx, rgba, GL_UNSIGNED_BYTE, w, h)) {
        OSMesaDestroyContext(ctx);
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "OSMesa: cannot draw into a %d x %d image", w,
                              h);
    }
    OSMesaPixelStore(OSMESA_Y_UP, 0); /* row 0 at the top, as PNG has it */
    int rc = draw(sc, &o, w, h, err);
    glFinish();
    OSMesaDestroyContext(ctx);
    return rc;
}

int tlbf_png_write(const char *path, int w, int h, const unsigned char *rgba, tlbf_error *err)
{
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = (png_uint_32)w;
    img.height = (png_uint_32)h;
    img.format = PNG_FORMAT_RGBA;
    if (!png_image_write_to_file(&img, path, 0, rgba, 0, NULL)) {
        int rc = tlbf_error_set(err, TLBF_EIO, "%s: cannot write the PNG: %s", path, img.message);
        png_image_free(&img);
        return rc;
    }
    return TLBF_OK;
}

/* mujoco_rig.c - the MJCF models of mujoco_rig.h and the mapping between
 * MuJoCo's kinematics and tlbf's path input (docs/paths.md). */
#define _POSIX_C_SOURCE 200809L
#include "mujoco_rig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180)

/* Every moving body gets an explicit inertia (MuJoCo rejects massless ones);
 * wrap geoms collide with nothing. Lengths in metres, angles in radians. */
#define MJ_HEAD                                                                                    \
    "<mujoco model=\"%s\">\n"                                                                      \
    "  <compiler angle=\"radian\"/>\n"                                                             \
    "  <option jacobian=\"dense\"/>\n"                                                             \
    "  <default><geom contype=\"0\" conaffinity=\"0\"/></default>\n"
#define MJ_INERTIA "<inertial pos=\"0 -0.1 0\" mass=\"1\" diaginertia=\"0.01 0.01 0.01\"/>"

typedef struct case_def {
    const char *name;
    const char *body; /* worldbody and tendon, after MJ_HEAD */
    int n_joints, n_points;
    const char *sites[TLBF_MJRIG_MAX_POINTS];
    const char *geom; /* NULL: no wrap */
    tlbf_wrap_type type;
    double radius, half_length;
    int wrap_first; /* the wrap lies between points wrap_first and wrap_first + 1 */
    double q_lo[TLBF_MJRIG_MAX_JOINTS], q_hi[TLBF_MJRIG_MAX_JOINTS];
} case_def;

/* The planar cylinder and sphere cases share one geometry: origin (0, 0.2)
 * on ground, insertion (0, -0.2) on an arm turning about z through the
 * centre, radius 0.03, side site on +x. The straight line crosses the
 * surface for |q| < 2 asin(0.15) = 17.25 deg; above that it lifts off on
 * the side site's side; below -17.25 deg it clears the surface on the far
 * side, and MuJoCo wraps it round the side site. So does OpenSim's
 * WrapCylinder (the cylinder cases go down to -60 deg), not its WrapSphere
 * (the sphere case starts at -15 deg). */
static const case_def cases[TLBF_MJRIG_N_CASES] = {
    {"via",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0.05 0.3 0.02\"/>\n"
     "    <body name=\"upper\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "      <site name=\"p1\" pos=\"0.04 -0.1 0\"/>\n"
     "      <body name=\"lower\" pos=\"0 -0.3 0.01\">\n"
     "        " MJ_INERTIA "\n"
     "        <joint name=\"q1\" type=\"hinge\" axis=\"0.3 0.1 0.95\" pos=\"0.01 0 0\"/>\n"
     "        <site name=\"p2\" pos=\"0.03 -0.15 0.02\"/>\n"
     "      </body>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"via\">\n"
     "    <site site=\"p0\"/><site site=\"p1\"/><site site=\"p2\"/>\n"
     "  </spatial></tendon>\n",
     2,
     3,
     {"p0", "p1", "p2"},
     NULL,
     TLBF_WRAP_SPHERE,
     0,
     0,
     0,
     {-1.5, -1.5},
     {1.5, 1.5}},
    {"cylinder_planar",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0 0.2 0\"/>\n"
     "    <body name=\"drum_frame\">\n"
     "      <geom name=\"drum\" type=\"cylinder\" size=\"0.03 0.1\"/>\n"
     "      <site name=\"drum_side\" pos=\"0.09 0 0\"/>\n"
     "    </body>\n"
     "    <body name=\"arm\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "      <site name=\"p1\" pos=\"0 -0.2 0\"/>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"cylinder_planar\">\n"
     "    <site site=\"p0\"/><geom geom=\"drum\" sidesite=\"drum_side\"/><site site=\"p1\"/>\n"
     "  </spatial></tendon>\n",
     1,
     2,
     {"p0", "p1"},
     "drum",
     TLBF_WRAP_CYLINDER,
     0.03,
     0.1,
     0,
     {-60 * DEG},
     {100 * DEG}},
    {"cylinder_helix",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0 0.2 0.04\"/>\n"
     "    <body name=\"drum_frame\">\n"
     "      <geom name=\"drum\" type=\"cylinder\" size=\"0.03 0.1\"/>\n"
     "      <site name=\"drum_side\" pos=\"0.09 0 0\"/>\n"
     "    </body>\n"
     "    <body name=\"arm\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "      <site name=\"p1\" pos=\"0 -0.2 -0.03\"/>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"cylinder_helix\">\n"
     "    <site site=\"p0\"/><geom geom=\"drum\" sidesite=\"drum_side\"/><site site=\"p1\"/>\n"
     "  </spatial></tendon>\n",
     1,
     2,
     {"p0", "p1"},
     "drum",
     TLBF_WRAP_CYLINDER,
     0.03,
     0.1,
     0,
     {-60 * DEG},
     {100 * DEG}},
    {"cylinder_moving",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0.02 0.22 0.03\"/>\n"
     "    <body name=\"arm\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "      <body name=\"drum_frame\" pos=\"0.005 -0.004 0\" euler=\"0.2 -0.15 0\">\n"
     "        <geom name=\"drum\" type=\"cylinder\" size=\"0.03 0.2\"/>\n"
     "        <site name=\"drum_side\" pos=\"0.09 0 0\"/>\n"
     "      </body>\n"
     "      <body name=\"forearm\" pos=\"0 -0.25 0\">\n"
     "        " MJ_INERTIA "\n"
     "        <joint name=\"q1\" type=\"hinge\" axis=\"1 0 0\"/>\n"
     "        <site name=\"p1\" pos=\"0.01 -0.12 0.01\"/>\n"
     "      </body>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"cylinder_moving\">\n"
     "    <site site=\"p0\"/><geom geom=\"drum\" sidesite=\"drum_side\"/><site site=\"p1\"/>\n"
     "  </spatial></tendon>\n",
     2,
     2,
     {"p0", "p1"},
     "drum",
     TLBF_WRAP_CYLINDER,
     0.03,
     0.2,
     0,
     {-0.25, -0.8},
     {1.6, 0.8}},
    {"sphere_planar",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0 0.2 0\"/>\n"
     "    <body name=\"head_frame\">\n"
     "      <geom name=\"head\" type=\"sphere\" size=\"0.03\"/>\n"
     "      <site name=\"head_side\" pos=\"0.09 0 0\"/>\n"
     "    </body>\n"
     "    <body name=\"arm\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "      <site name=\"p1\" pos=\"0 -0.2 0\"/>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"sphere_planar\">\n"
     "    <site site=\"p0\"/><geom geom=\"head\" sidesite=\"head_side\"/><site site=\"p1\"/>\n"
     "  </spatial></tendon>\n",
     1,
     2,
     {"p0", "p1"},
     "head",
     TLBF_WRAP_SPHERE,
     0.03,
     0,
     0,
     {-15 * DEG},
     {100 * DEG}},
    {"sphere_moving",
     "  <worldbody>\n"
     "    <site name=\"p0\" pos=\"0.01 0.2 0.03\"/>\n"
     "    <body name=\"base\">\n"
     "      " MJ_INERTIA "\n"
     "      <joint name=\"q0\" type=\"hinge\" axis=\"1 0 0\" pos=\"0 0.08 0\"/>\n"
     "      <site name=\"pv\" pos=\"0.02 0.1 0.01\"/>\n"
     "      <body name=\"head_frame\" euler=\"0.3 0 0.4\">\n"
     "        <geom name=\"head\" type=\"sphere\" size=\"0.03\"/>\n"
     "        <site name=\"head_side\" pos=\"0.09 0 0\"/>\n"
     "      </body>\n"
     "      <body name=\"limb\">\n"
     "        " MJ_INERTIA "\n"
     "        <joint name=\"q1\" type=\"hinge\" axis=\"0 0 1\"/>\n"
     "        <joint name=\"q2\" type=\"hinge\" axis=\"1 0 0\"/>\n"
     "        <site name=\"p1\" pos=\"0.015 -0.16 0.005\"/>\n"
     "      </body>\n"
     "    </body>\n"
     "  </worldbody>\n"
     "  <tendon><spatial name=\"sphere_moving\">\n"
     "    <site site=\"p0\"/><site site=\"pv\"/><geom geom=\"head\" sidesite=\"head_side\"/>"
     "<site site=\"p1\"/>\n"
     "  </spatial></tendon>\n",
     3,
     3,
     {"p0", "pv", "p1"},
     "head",
     TLBF_WRAP_SPHERE,
     0.03,
     0,
     1,
     {-0.4, -0.3, -0.6},
     {0.4, 1.4, 0.6}},
};

/* MuJoCo prints its warnings by default; a library of tlbf prints nothing,
 * so the last one is kept for the error message instead. */
static char mj_last_warning[512];
static void keep_warning(const char *msg)
{
    snprintf(mj_last_warning, sizeof mj_last_warning, "%s", msg);
}

/* 1 when joint j moves body b: j's body is b or one of its ancestors. */
static int joint_moves_body(const mjModel *m, int j, int b)
{
    for (; b > 0; b = m->body_parentid[b])
        if (m->jnt_bodyid[j] == b) return 1;
    return 0;
}

static int write_model(const case_def *c, const char *path, tlbf_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write the MJCF model", path);
    int ok =
        fprintf(f, MJ_HEAD, c->name) > 0 && fputs(c->body, f) >= 0 && fputs("</mujoco>\n", f) >= 0;
    if (fclose(f) || !ok)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write the MJCF model", path);
    return 0;
}

static int find_ids(tlbf_mjrig *r, const case_def *c, const char *path, tlbf_error *err)
{
    const mjModel *m = r->m;
    if (m->ntendon != 1 || m->njnt != c->n_joints || m->nv != c->n_joints)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: expected 1 tendon and %d hinges, MuJoCo made %d and %d", path,
                              c->n_joints, m->ntendon, m->njnt);
    for (int i = 0; i < c->n_points; ++i) {
        r->site[i] = mj_name2id(m, mjOBJ_SITE, c->sites[i]);
        if (r->site[i] < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: no site '%s'", path, c->sites[i]);
    }
    r->geom = c->geom ? mj_name2id(m, mjOBJ_GEOM, c->geom) : -1;
    if (c->geom && r->geom < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: no geom '%s'", path, c->geom);
    for (int j = 0; j < c->n_joints; ++j) {
        for (int i = 0; i < c->n_points; ++i)
            r->moved_point[j][i] = joint_moves_body(m, j, m->site_bodyid[r->site[i]]);
        r->moved_surface[j] = c->geom ? joint_moves_body(m, j, m->geom_bodyid[r->geom]) : 0;
        r->q_lo[j] = c->q_lo[j];
        r->q_hi[j] = c->q_hi[j];
    }
    return 0;
}

static void make_twin(tlbf_mjrig *r, const case_def *c)
{
    memset(&r->surface, 0, sizeof r->surface);
    r->surface.name = c->geom;
    r->surface.type = c->type;
    r->surface.radius = c->radius;
    r->surface.length = 2 * c->half_length; /* MJCF gives half the length */
    r->surface.quadrant_axis = 0;           /* the side sites are on +x */
    r->surface.quadrant_sign = 1;
    r->surface.method = TLBF_WRAP_METHOD_HYBRID;
    r->wrap.surface = 0;
    r->wrap.first_point = c->wrap_first;
    r->wrap.last_point = c->wrap_first + 1;
    r->layout.name = c->name;
    r->layout.n_points = c->n_points;
    r->layout.n_wraps = r->n_wraps;
    r->layout.wraps = r->n_wraps ? &r->wrap : NULL;
    for (int i = 0; i < c->n_points; ++i)
        r->active[i] = i;
    r->in.n_active = c->n_points;
    r->in.active = r->active;
    r->in.points = r->points;
    r->in.wrap_pose = r->n_wraps ? &r->pose : NULL;
}

int tlbf_mjrig_open(tlbf_mjrig *r, tlbf_mjrig_case which, const char *dir, tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    if ((int)which < 0 || which >= TLBF_MJRIG_N_CASES)
        return tlbf_error_set(err, TLBF_EINVAL, "no MuJoCo path case %d", (int)which);
    const case_def *c = &cases[which];
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.xml", dir, c->name);
    if (write_model(c, path, err)) return err->code;
    mju_user_warning = keep_warning;
    char msg[1024] = "";
    r->m = mj_loadXML(path, NULL, msg, sizeof msg);
    if (!r->m) return tlbf_error_set(err, TLBF_EPARSE, "%s: MuJoCo cannot load it: %s", path, msg);
    r->d = mj_makeData(r->m);
    if (!r->d) {
        tlbf_mjrig_close(r);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: MuJoCo cannot make its data", path);
    }
    r->name = c->name;
    r->n_joints = c->n_joints;
    r->n_points = c->n_points;
    r->n_wraps = c->geom ? 1 : 0;
    if (find_ids(r, c, path, err)) {
        tlbf_mjrig_close(r);
        return err->code;
    }
    make_twin(r, c);
    return 0;
}

void tlbf_mjrig_close(tlbf_mjrig *r)
{
    if (r->d) mj_deleteData(r->d);
    if (r->m) mj_deleteModel(r->m);
    r->d = NULL;
    r->m = NULL;
}

void tlbf_mjrig_set_q(tlbf_mjrig *r, const double *q)
{
    for (int j = 0; j < r->n_joints; ++j)
        r->d->qpos[r->m->jnt_qposadr[j]] = q[j];
    mj_kinematics(r->m, r->d);
    mj_comPos(r->m, r->d);
    mj_tendon(r->m, r->d);
}

void tlbf_mjrig_tendon(tlbf_mjrig *r)
{
    mj_tendon(r->m, r->d);
}

double tlbf_mjrig_mujoco_length(const tlbf_mjrig *r)
{
    return r->d->ten_length[0];
}

void tlbf_mjrig_mujoco_moment_arms(const tlbf_mjrig *r, double *moment_arm)
{
    for (int j = 0; j < r->n_joints; ++j)
        moment_arm[j] = -r->d->ten_J[r->m->jnt_dofadr[j]];
}

/* MuJoCo's tangent points on the geom (wrap_xpos, in ground), or 0 */
static int mujoco_tangents(const tlbf_mjrig *r, const double **t0, const double **t1)
{
    const int adr = r->d->ten_wrapadr[0], num = r->d->ten_wrapnum[0];
    for (int k = 0; k + 1 < num; ++k)
        if (r->d->wrap_obj[adr + k] == r->geom && r->d->wrap_obj[adr + k + 1] == r->geom) {
            *t0 = r->d->wrap_xpos + 3 * (adr + k);
            *t1 = r->d->wrap_xpos + 3 * (adr + k + 1);
            return 1;
        }
    return 0;
}

int tlbf_mjrig_mujoco_wrapped(const tlbf_mjrig *r)
{
    const double *t0, *t1;
    return r->geom >= 0 && mujoco_tangents(r, &t0, &t1);
}

/* x in the geom's frame */
static void to_geom_frame(const tlbf_mjrig *r, const double *x, double *s)
{
    const double *o = r->d->geom_xpos + 3 * r->geom, *R = r->d->geom_xmat + 9 * r->geom;
    const double v[3] = {x[0] - o[0], x[1] - o[1], x[2] - o[2]};
    for (int i = 0; i < 3; ++i) /* R^T v; MuJoCo's xmat is row-major */
        s[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
}

/* Distance from the surface's centre to the segment between the wrap's
 * points, in MuJoCo's wrap plane: the geom's xy plane for a cylinder, the
 * plane through the centre and both points (so plain 3D) for a sphere. */
static double segment_clearance(const tlbf_mjrig *r)
{
    double a[3], b[3];
    to_geom_frame(r, r->d->site_xpos + 3 * r->site[r->wrap.first_point], a);
    to_geom_frame(r, r->d->site_xpos + 3 * r->site[r->wrap.first_point + 1], b);
    if (r->surface.type == TLBF_WRAP_CYLINDER) a[2] = b[2] = 0;
    double d[3], dd = 0, ad = 0;
    for (int i = 0; i < 3; ++i) {
        d[i] = b[i] - a[i];
        dd += d[i] * d[i];
        ad += a[i] * d[i];
    }
    double t = dd > 0 ? -ad / dd : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double c2 = 0;
    for (int i = 0; i < 3; ++i)
        c2 += (a[i] + t * d[i]) * (a[i] + t * d[i]);
    return sqrt(c2);
}

int tlbf_mjrig_mujoco_on_quadrant(const tlbf_mjrig *r, double tol)
{
    const double *t0, *t1;
    if (r->geom < 0 || !mujoco_tangents(r, &t0, &t1)) return 1;
    /* a sphere wrapped round the side site although the line clears it */
    if (r->surface.type == TLBF_WRAP_SPHERE && segment_clearance(r) > r->surface.radius) return 0;
    double s0[3], s1[3];
    to_geom_frame(r, t0, s0);
    to_geom_frame(r, t1, s1);
    const int ax = r->surface.quadrant_axis;
    const double sg = r->surface.quadrant_sign;
    return sg * s0[ax] >= -tol && sg * s1[ax] >= -tol;
}

void tlbf_mjrig_fill_input(tlbf_mjrig *r)
{
    for (int i = 0; i < r->n_points; ++i)
        memcpy(r->points + 3 * i, r->d->site_xpos + 3 * r->site[i], 3 * sizeof(double));
    if (r->geom < 0) return;
    const double *R = r->d->geom_xmat + 9 * r->geom;
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            r->pose.R[i + 3 * k] = R[3 * i + k]; /* row-major to column-major */
    memcpy(r->pose.p, r->d->geom_xpos + 3 * r->geom, 3 * sizeof(double));
}

/* a . ((x - c) x f) */
static double axis_moment(const double *a, const double *c, const double *x, const double *f)
{
    const double v[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};
    const double m[3] = {v[1] * f[2] - v[2] * f[1], v[2] * f[0] - v[0] * f[2],
                         v[0] * f[1] - v[1] * f[0]};
    return a[0] * m[0] + a[1] * m[1] + a[2] * m[2];
}

void tlbf_mjrig_moment_arms(const tlbf_mjrig *r, const tlbf_path_solution *s, double *moment_arm)
{
    for (int j = 0; j < r->n_joints; ++j) {
        const double *a = r->d->xaxis + 3 * j, *c = r->d->xanchor + 3 * j;
        double sum = 0;
        for (int i = 0; i < r->n_points; ++i)
            if (r->moved_point[j][i])
                sum += axis_moment(a, c, r->points + 3 * i, s->point_force + 3 * i);
        if (r->n_wraps && r->moved_surface[j]) {
            const double *w = s->wrap_force; /* moment about the origin, then force */
            sum += a[0] * w[0] + a[1] * w[1] + a[2] * w[2] + axis_moment(a, c, r->pose.p, w + 3);
        }
        moment_arm[j] = sum;
    }
}

/* muscle_create.c - building a musculotendon model from its description:
 * class names, OpenSim's parameter names and defaults, validation with the
 * file, line and muscle in every message, and the first-order activation
 * dynamics of each model (docs/muscles.md). */
#include "muscle_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const modelled_classes =
    "Thelen2003Muscle, Schutte1993Muscle, Millard2012EquilibriumMuscle, Zajac1989, PathActuator";

/* OpenSim's class names and the aliases that are modelled the same way. */
static int class_kind(const char *name, muscle_kind *kind)
{
    static const struct {
        const char *name;
        muscle_kind kind;
    } table[] = {
        {"Thelen2003Muscle", MUSCLE_THELEN},
        {"Thelen2003Muscle_Deprecated", MUSCLE_THELEN},
        {"Schutte1993Muscle", MUSCLE_SCHUTTE},
        {"Schutte1993Muscle_Deprecated", MUSCLE_SCHUTTE},
        {"Millard2012EquilibriumMuscle", MUSCLE_MILLARD},
        {"Zajac1989", MUSCLE_ZAJAC},
        {"PathActuator", MUSCLE_PATH_ACTUATOR},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (strcmp(name, table[i].name) == 0) {
            *kind = table[i].kind;
            return 1;
        }
    return 0;
}

static int where_string(const tlbf_muscle_input *in, char *buf, size_t size)
{
    const char *name = in->name ? in->name : "";
    const char *file = in->source_file ? in->source_file : "";
    if (file[0] && in->source_line > 0)
        return snprintf(buf, size, "muscle '%s' (%s:%d)", name, file, in->source_line);
    if (file[0]) return snprintf(buf, size, "muscle '%s' (%s)", name, file);
    return snprintf(buf, size, "muscle '%s'", name);
}

/* A named parameter or its default; *found tells which. */
static double param(const tlbf_muscle_input *in, const char *name, double fallback)
{
    for (int i = 0; i < in->n_params; i++)
        if (in->param_names && in->param_names[i] && strcmp(in->param_names[i], name) == 0)
            return in->param_values[i];
    return fallback;
}

typedef struct check_ctx {
    const char *where;
    tlbf_error *err;
    int rc;
} check_ctx;

/* Record the first failed check: "<where>: <name> must be <what>, not <v>". */
static void require(check_ctx *c, int ok, const char *name, const char *what, double v)
{
    if (ok || c->rc != TLBF_OK) return;
    c->rc =
        tlbf_error_set(c->err, TLBF_EINVAL, "%s: %s must be %s, not %g", c->where, name, what, v);
}

static int check_inputs(const tlbf_muscle_input *in, const char *where, muscle_kind kind,
                        tlbf_error *err)
{
    check_ctx c = {where, err, TLBF_OK};
    const double fields[] = {in->max_isometric_force, in->optimal_fiber_length,
                             in->tendon_slack_length, in->pennation_angle,
                             in->max_contraction_velocity};
    const char *const names[] = {"max_isometric_force", "optimal_fiber_length",
                                 "tendon_slack_length", "pennation_angle",
                                 "max_contraction_velocity"};
    for (int i = 0; i < 5; i++)
        require(&c, isfinite(fields[i]), names[i], "a finite number", fields[i]);
    for (int i = 0; i < in->n_params; i++)
        require(&c, isfinite(in->param_values[i]), in->param_names[i], "a finite number",
                in->param_values[i]);
    require(&c, in->max_isometric_force > 0.0, "max_isometric_force", "positive",
            in->max_isometric_force);
    if (kind == MUSCLE_PATH_ACTUATOR) return c.rc;
    require(&c, in->optimal_fiber_length > 0.0, "optimal_fiber_length", "positive",
            in->optimal_fiber_length);
    require(&c, in->tendon_slack_length >= 0.0, "tendon_slack_length", "zero or positive",
            in->tendon_slack_length);
    require(&c, in->pennation_angle >= 0.0 && in->pennation_angle < 1.5707963267948966,
            "pennation_angle", "in [0, pi/2) rad", in->pennation_angle);
    /* Schutte's model normalises velocity by time_scale, not by this */
    if (kind != MUSCLE_SCHUTTE)
        require(&c, in->max_contraction_velocity > 0.0, "max_contraction_velocity", "positive",
                in->max_contraction_velocity);
    return c.rc;
}

static int set_thelen(tlbf_muscle *m, const tlbf_muscle_input *in, check_ctx *c)
{
    int zajac = m->kind == MUSCLE_ZAJAC;
    m->tau_act = param(in, "activation_time_constant", 0.015);
    m->tau_deact = param(in, "deactivation_time_constant", 0.050);
    m->min_activation = param(in, "minimum_activation", 0.01);
    m->tendon_strain_at_f0 = param(in, "FmaxTendonStrain", 0.033);
    m->muscle_strain_at_f0 = param(in, "FmaxMuscleStrain", zajac ? 0.5 : 0.6);
    m->kshape_active = param(in, "KshapeActive", 0.45);
    m->kshape_passive = param(in, "KshapePassive", 5.0);
    m->af = param(in, "Af", 0.25);
    m->flen = param(in, "Flen", 1.8);
    m->fv_threshold = param(in, "fv_linear_extrap_threshold", 0.95);
    m->active_width = param(in, "active_width", 0.5);
    m->activation_scales_velocity = !zajac;
    require(c, m->tau_act > 0.0, "activation_time_constant", "positive", m->tau_act);
    require(c, m->tau_deact > 0.0, "deactivation_time_constant", "positive", m->tau_deact);
    require(c, m->min_activation >= 0.0 && m->min_activation < 1.0, "minimum_activation",
            "in [0, 1)", m->min_activation);
    require(c, m->tendon_strain_at_f0 > 0.0, "FmaxTendonStrain", "positive",
            m->tendon_strain_at_f0);
    require(c, m->muscle_strain_at_f0 > 0.0, "FmaxMuscleStrain", "positive",
            m->muscle_strain_at_f0);
    require(c, m->kshape_active > 0.0, "KshapeActive", "positive", m->kshape_active);
    require(c, m->kshape_passive > 0.0, "KshapePassive", "positive", m->kshape_passive);
    require(c, m->af > 0.0, "Af", "positive", m->af);
    require(c, m->flen > 1.0, "Flen", "greater than 1", m->flen);
    require(c, m->fv_threshold * m->flen > 1.0 && m->fv_threshold < 1.0,
            "fv_linear_extrap_threshold", "in (1/Flen, 1)", m->fv_threshold);
    require(c, m->active_width > 0.0, "active_width", "positive", m->active_width);
    /* OpenSim's exact toe constants (Thelen2003Muscle::calcfse) */
    double e3 = exp(3.0), e0 = m->tendon_strain_at_f0;
    m->tendon_etoe = 99.0 * e0 * e3 / (166.0 * e3 - 67.0);
    m->tendon_klin = 0.67 / (e0 - m->tendon_etoe);
    return c->rc;
}

static int set_schutte(tlbf_muscle *m, const tlbf_muscle_input *in, check_ctx *c)
{
    m->time_scale = param(in, "time_scale", 0.1);
    m->activation1 = param(in, "activation1", 7.667);
    m->activation2 = param(in, "activation2", 1.459854);
    m->damping = param(in, "damping", 0.1);
    require(c, m->time_scale > 0.0, "time_scale", "positive", m->time_scale);
    require(c, m->activation1 >= 0.0, "activation1", "zero or positive", m->activation1);
    require(c, m->activation2 > 0.0, "activation2", "positive", m->activation2);
    require(c, m->damping > 0.0, "damping", "positive", m->damping);
    return c->rc;
}

static int set_millard(tlbf_muscle *m, const tlbf_muscle_input *in, check_ctx *c)
{
    m->damping = param(in, "fiber_damping", 0.1);
    m->tau_act = param(in, "activation_time_constant", 0.010);
    m->tau_deact = param(in, "deactivation_time_constant", 0.040);
    m->min_activation = param(in, "minimum_activation", 0.01);
    require(c, m->damping >= 0.0, "fiber_damping", "zero or positive", m->damping);
    require(c, m->tau_act > 0.0, "activation_time_constant", "positive", m->tau_act);
    require(c, m->tau_deact > 0.0, "deactivation_time_constant", "positive", m->tau_deact);
    require(c, m->min_activation >= 0.0 && m->min_activation < 1.0, "minimum_activation",
            "in [0, 1)", m->min_activation);
    if (c->rc) return c->rc;
    const char *P = "ActiveForceLengthCurve.";
    char key[96];
#define MP(cls, prop, def) (snprintf(key, sizeof key, "%s%s", cls, prop), param(in, key, def))
    double x0 = MP(P, "min_norm_active_fiber_length", 0.4441);
    double x1 = MP(P, "transition_norm_fiber_length", 0.6259);
    double x3 = MP(P, "max_norm_active_fiber_length", 1.8123);
    double slope = MP(P, "shallow_ascending_slope", 0.8616);
    double ymin = MP(P, "minimum_value", 0.1);
    require(c, x0 > 0.0 && x1 > x0 && x3 > 1.0 && x1 < 1.0, "ActiveForceLengthCurve lengths",
            "ordered 0 < min < transition < 1 < max; min is", x0);
    require(c, slope >= 0.0 && slope < 1.0 / (1.0 - x1), "shallow_ascending_slope",
            "in [0, 1/(1 - transition))", slope);
    require(c, ymin >= 0.0 && ymin < 1.0, "minimum_value", "in [0, 1)", ymin);
    const char *F = "FiberForceLengthCurve.";
    double fe0 = MP(F, "strain_at_zero_force", 0.0), fe1 = MP(F, "strain_at_one_norm_force", 0.7);
    require(c, fe1 > fe0, "FiberForceLengthCurve.strain_at_one_norm_force",
            "greater than strain_at_zero_force", fe1);
    double fklow = MP(F, "stiffness_at_low_force", 0.2);
    double fkiso = MP(F, "stiffness_at_one_norm_force", 2.0 / (fe1 - fe0));
    double fcurv = MP(F, "curviness", 0.75);
    const char *T = "TendonForceLengthCurve.";
    double te0 = MP(T, "strain_at_one_norm_force", 0.049);
    require(c, te0 > 0.0, "TendonForceLengthCurve.strain_at_one_norm_force", "positive", te0);
    double tkiso = MP(T, "stiffness_at_one_norm_force", 1.375 / te0);
    double tftoe = MP(T, "norm_force_at_toe_end", 2.0 / 3.0);
    double tcurv = MP(T, "curviness", 0.5);
    require(c, tkiso > 1.0 / te0, "TendonForceLengthCurve.stiffness_at_one_norm_force",
            "greater than 1/strain_at_one_norm_force", tkiso);
    require(c, tftoe > 0.0 && tftoe < 1.0, "norm_force_at_toe_end", "in (0, 1)", tftoe);
    const char *V = "ForceVelocityCurve.";
    double vc = MP(V, "concentric_slope_at_vmax", 0.0),
           vnc = MP(V, "concentric_slope_near_vmax", 0.25);
    double viso = MP(V, "isometric_slope", 5.0), ve = MP(V, "eccentric_slope_at_vmax", 0.0);
    double vne = MP(V, "eccentric_slope_near_vmax", 0.15);
    double vfmax = MP(V, "max_eccentric_velocity_force_multiplier", 1.4);
    double vcc = MP(V, "concentric_curviness", 0.6), vec = MP(V, "eccentric_curviness", 0.9);
#undef MP
    require(c, vfmax > 1.0, "max_eccentric_velocity_force_multiplier", "greater than 1", vfmax);
    require(c, viso > 1.0, "isometric_slope", "greater than 1", viso);
    require(c, vc >= 0.0 && vnc > vc && vnc <= 1.0, "concentric_slope_near_vmax",
            "in (concentric_slope_at_vmax, 1]", vnc);
    require(c, ve >= 0.0 && vne >= ve && vne < vfmax - 1.0, "eccentric_slope_near_vmax",
            "in [eccentric_slope_at_vmax, fmax - 1)", vne);
    const double curv[] = {fcurv, tcurv, vcc, vec};
    for (int i = 0; i < 4; i++)
        require(c, curv[i] >= 0.0 && curv[i] <= 1.0, "curviness", "in [0, 1]", curv[i]);
    if (c->rc) return c->rc;
    m->active_fl.has_bezier = m->passive_fl.has_bezier = 1;
    m->tendon_fl.has_bezier = m->force_velocity.has_bezier = 1;
    muscle_millard_active_fl(&m->active_fl.bezier, x0, x1, x3, ymin, slope);
    muscle_millard_fiber_fl(&m->passive_fl.bezier, fe0, fe1, fklow, fkiso, fcurv);
    muscle_millard_tendon_fl(&m->tendon_fl.bezier, te0, tkiso, tftoe, tcurv);
    muscle_millard_force_velocity(&m->force_velocity.bezier, vfmax, vc, vnc, viso, ve, vne, vcc,
                                  vec);
    return TLBF_OK;
}

/* OpenSim's default Schutte splines (Schutte1993Muscle_Deprecated), used
 * when the input gives none. */
static int schutte_default(muscle_curve *c, int n, const double *x, const double *y,
                           tlbf_error *err)
{
    tlbf_function f = {TLBF_FN_SIMM_SPLINE, 1, n, (double *)x, (double *)y, NULL, 1.0, NULL};
    int rc = tlbf_function_copy(&c->function, &f, err);
    if (rc != TLBF_OK) return rc;
    c->has_function = 1;
    return tlbf_function_prepare(&c->function, err);
}

static int schutte_defaults(tlbf_muscle *m, tlbf_error *err)
{
    static const double ax[] = {-5.307692, -4.307692, -1.923077, -0.884615, -0.269231, 0.230769,
                                0.461538,  0.52725,   0.62875,   0.71875,   0.86125,   1.045,
                                1.2175,    1.43875,   1.5,       1.615385,  2.0,       2.961538,
                                3.692308,  5.461538,  9.901902};
    static const double ay[] = {0.012188, 0.021899, 0.036466, 0.052493, 0.075312, 0.114158,
                                0.157859, 0.226667, 0.636667, 0.856667, 0.95,     0.993333,
                                0.77,     0.246667, 0.193821, 0.133252, 0.072683, 0.044417,
                                0.036341, 0.021899, 0.007332};
    static const double tx[] = {-10.0,   -0.002,  -0.001,  0.0,     0.00131, 0.00281,
                                0.00431, 0.00581, 0.00731, 0.00881, 0.0103,  0.0118,
                                0.0123,  9.2,     9.201,   9.202,   20.0};
    static const double ty[] = {0.0,   0.0,   0.0,   0.0,   0.0108, 0.0257, 0.0435, 0.0652, 0.0915,
                                0.123, 0.161, 0.208, 0.227, 345.0,  345.0,  345.0,  345.0};
    int rc = TLBF_OK;
    if (!m->active_fl.has_function) rc = schutte_default(&m->active_fl, 21, ax, ay, err);
    if (rc == TLBF_OK && !m->tendon_fl.has_function)
        rc = schutte_default(&m->tendon_fl, 17, tx, ty, err);
    return rc;
}

static int copy_curve(muscle_curve *dst, const tlbf_function *src, const char *what,
                      const char *where, tlbf_error *err)
{
    if (!src) return TLBF_OK;
    int rc = tlbf_function_copy(&dst->function, src, err);
    if (rc != TLBF_OK) return tlbf_error_prefix(err, "%s: %s curve: ", where, what);
    dst->has_function = 1; /* owned from here on: tlbf_muscle_free releases it */
    rc = tlbf_function_prepare(&dst->function, err);
    if (rc != TLBF_OK) return tlbf_error_prefix(err, "%s: %s curve: ", where, what);
    if (dst->function.n_args != 1) {
        return tlbf_error_set(err, TLBF_EINVAL, "%s: %s curve must take one argument, not %d",
                              where, what, dst->function.n_args);
    }
    return TLBF_OK;
}

static int build(tlbf_muscle *m, const tlbf_muscle_input *in, tlbf_error *err)
{
    check_ctx c = {m->where, err, TLBF_OK};
    int rc = TLBF_OK;
    switch (m->kind) {
    case MUSCLE_THELEN:
    case MUSCLE_ZAJAC: rc = set_thelen(m, in, &c); break;
    case MUSCLE_SCHUTTE: rc = set_schutte(m, in, &c); break;
    case MUSCLE_MILLARD: rc = set_millard(m, in, &c); break;
    case MUSCLE_PATH_ACTUATOR: return TLBF_OK;
    }
    if (rc) return rc;
    const struct {
        muscle_curve *dst;
        const tlbf_function *src;
        const char *what;
    } curves[] = {{&m->active_fl, in->active_force_length, "active force-length"},
                  {&m->passive_fl, in->passive_force_length, "passive force-length"},
                  {&m->tendon_fl, in->tendon_force_length, "tendon force-length"},
                  {&m->force_velocity, in->force_velocity, "force-velocity"}};
    for (int i = 0; i < 4 && rc == TLBF_OK; i++) {
        if (curves[i].src) curves[i].dst->has_bezier = 0;
        rc = copy_curve(curves[i].dst, curves[i].src, curves[i].what, m->where, err);
    }
    if (rc == TLBF_OK && m->kind == MUSCLE_SCHUTTE) rc = schutte_defaults(m, err);
    if (m->kind == MUSCLE_SCHUTTE)
        m->velocity_scale = m->optimal_fiber_length / m->time_scale;
    else
        m->velocity_scale = m->optimal_fiber_length * in->max_contraction_velocity;
    return rc;
}

int tlbf_muscle_create(const tlbf_muscle_input *in, tlbf_muscle **out, tlbf_error *err)
{
    if (!in || !out) return tlbf_error_set(err, TLBF_EINVAL, "muscle: NULL argument");
    *out = NULL;
    char where[512];
    where_string(in, where, sizeof where);
    muscle_kind kind;
    const char *cls = in->class_name ? in->class_name : "";
    if (!class_kind(cls, &kind))
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "%s: class '%s' is not modelled by tlbf (%s)",
                              where, cls, modelled_classes);
    if (in->n_params > 0 && (!in->param_names || !in->param_values))
        return tlbf_error_set(err, TLBF_EINVAL, "%s: %d parameters but no names or values", where,
                              in->n_params);
    int rc = check_inputs(in, where, kind, err);
    if (rc) return rc;
    tlbf_muscle *m = calloc(1, sizeof *m);
    if (!m) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", where);
    m->kind = kind;
    m->name = tlbf_strdup(in->name ? in->name : "");
    m->class_name = tlbf_strdup(cls);
    m->where = tlbf_strdup(where);
    if (!m->name || !m->class_name || !m->where) {
        tlbf_muscle_free(m);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", where);
    }
    m->max_isometric_force = in->max_isometric_force;
    m->optimal_fiber_length = in->optimal_fiber_length;
    m->tendon_slack_length = in->tendon_slack_length;
    m->pennation_angle = in->pennation_angle;
    m->width = in->optimal_fiber_length * sin(in->pennation_angle);
    rc = build(m, in, err);
    if (rc) {
        tlbf_muscle_free(m);
        return rc;
    }
    *out = m;
    return TLBF_OK;
}

void tlbf_muscle_free(tlbf_muscle *m)
{
    if (!m) return;
    muscle_curve *curves[] = {&m->active_fl, &m->passive_fl, &m->tendon_fl, &m->force_velocity};
    for (int i = 0; i < 4; i++)
        if (curves[i]->has_function) tlbf_function_free(&curves[i]->function);
    free(m->name);
    free(m->class_name);
    free(m->where);
    free(m);
}

const char *tlbf_muscle_name(const tlbf_muscle *m)
{
    return m ? m->name : "";
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

double tlbf_muscle_activation_rate(const tlbf_muscle *m, double u, double a)
{
    switch (m->kind) {
    case MUSCLE_SCHUTTE: { /* Schutte1993Muscle_Deprecated::computeActuation */
        double rate =
            u >= a ? (u - a) * (m->activation1 * u + m->activation2) : (u - a) * m->activation2;
        return rate / m->time_scale;
    }
    case MUSCLE_PATH_ACTUATOR: return 0.0; /* no activation state: a = u */
    case MUSCLE_ZAJAC: {                   /* Zajac 1989 eq. (1) with beta = tau_act / tau_deact */
        double beta = m->tau_act / m->tau_deact;
        return (u - (beta + (1.0 - beta) * u) * a) / m->tau_act;
    }
    default: { /* Thelen's first-order model (MuscleFirstOrderActivationDynamicModel) */
        double ac = clamp(a, m->min_activation, 1.0);
        double uc = m->kind == MUSCLE_THELEN ? clamp(u, m->min_activation, 1.0) : u;
        double tau = uc > ac ? m->tau_act * (0.5 + 1.5 * ac) : m->tau_deact / (0.5 + 1.5 * ac);
        return (uc - ac) / tau;
    }
    }
}

int tlbf_muscle_class_supported(const char *class_name)
{
    muscle_kind kind;
    return class_name && class_kind(class_name, &kind);
}

/* snprintf that appends and never overruns; returns the new length needed. */
static int append(char *buf, size_t size, int len, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int append(char *buf, size_t size, int len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    size_t at = (size_t)len < size ? (size_t)len : size;
    int n = vsnprintf(buf ? buf + at : NULL, buf ? size - at : 0, fmt, ap);
    va_end(ap);
    return n < 0 ? len : len + n;
}

int tlbf_muscle_describe(const tlbf_muscle *m, char *buf, size_t size)
{
    if (buf && size) buf[0] = '\0';
    if (!m) return 0;
    int n =
        append(buf, size, 0, "%s: max_isometric_force %g N", m->class_name, m->max_isometric_force);
    if (m->kind == MUSCLE_PATH_ACTUATOR) return n;
    n = append(buf, size, n,
               ", optimal_fiber_length %g m, tendon_slack_length %g m, "
               "pennation_angle %g rad",
               m->optimal_fiber_length, m->tendon_slack_length, m->pennation_angle);
    switch (m->kind) {
    case MUSCLE_SCHUTTE:
        n = append(buf, size, n, ", time_scale %g s, activation1 %g, activation2 %g, damping %g",
                   m->time_scale, m->activation1, m->activation2, m->damping);
        break;
    case MUSCLE_MILLARD:
        n = append(buf, size, n,
                   ", max_contraction_velocity %g l_opt/s, fiber_damping %g, "
                   "activation_time_constant %g s, deactivation_time_constant %g s, "
                   "minimum_activation %g",
                   m->velocity_scale / m->optimal_fiber_length, m->damping, m->tau_act,
                   m->tau_deact, m->min_activation);
        break;
    default:
        n = append(buf, size, n,
                   ", max_contraction_velocity %g l_opt/s, activation_time_constant %g s, "
                   "deactivation_time_constant %g s, FmaxTendonStrain %g, FmaxMuscleStrain %g, "
                   "KshapePassive %g, Af %g, Flen %g",
                   m->velocity_scale / m->optimal_fiber_length, m->tau_act, m->tau_deact,
                   m->tendon_strain_at_f0, m->muscle_strain_at_f0, m->kshape_passive, m->af,
                   m->flen);
        if (m->kind == MUSCLE_ZAJAC)
            n = append(buf, size, n, ", active_width %g", m->active_width);
        else
            n = append(buf, size, n,
                       ", KshapeActive %g, fv_linear_extrap_threshold %g, "
                       "minimum_activation %g",
                       m->kshape_active, m->fv_threshold, m->min_activation);
        break;
    }
    const struct {
        const muscle_curve *c;
        const char *what;
    } curves[] = {{&m->active_fl, "active force-length"},
                  {&m->passive_fl, "passive force-length"},
                  {&m->tendon_fl, "tendon force-length"},
                  {&m->force_velocity, "force-velocity"}};
    for (int i = 0; i < 4; i++)
        if (curves[i].c->has_function)
            n = append(buf, size, n, "; %s: a %d-knot spline", curves[i].what,
                       curves[i].c->function.n);
    return n;
}

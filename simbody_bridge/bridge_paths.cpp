/* bridge_paths.cpp - Simbody's CablePath as the second path engine
 * (tlbf_sb_paths_*; docs/paths.md, "The Simbody engine").
 *
 * CablePath lifts off and touches down only inside Simbody's TimeStepper,
 * warm-starts from whatever it solved last, and never reports a failed
 * solve. So the bridge decides contact itself, per evaluation: it splits
 * the path at its active points, finds which wraps touch which straight
 * piece (bridge_paths_geometry.cpp), and solves each wrapped piece with a
 * CablePath built for exactly that ordered list of surfaces, in a small
 * System of its own (one Translation body per end point, one Free body per
 * surface). Every solve restarts CablePath from the bridge's own contact
 * hints, so the result depends only on the input, and the converged path is
 * checked (tangency, side, no negative wrap; for spheres and cylinders the
 * exact length) before it is reported. */
#include "bridge_paths.hpp"

#include <algorithm>
#include <cmath>
#include <map>

using namespace tlbf_bridge;

namespace
{

/* The most surfaces one straight piece may touch at once. */
constexpr int max_surfaces_per_piece = 3;

/* How far CablePath's length may stray from the exact wrap of a sphere or
 * a cylinder: its geodesics are integrated numerically (measured errors up
 * to about 1e-7 m on 0.1 m paths, docs/paths.md); a solve on the wrong
 * side or unconverged is off by millimetres. */
constexpr double exact_tolerance = 1e-6;

/* CablePath's geodesic between two contact points takes the shorter way
 * round, so it cannot hold a wrap near half a turn or beyond (measured: a
 * 174 degree wrap over a cylinder converged to a path through it). */
constexpr double max_turn = 0.9 * 3.14159265358979323846;

/* A longer wrap over a lone sphere or cylinder is walked there from one of
 * walk_start, at most walk_step more per solve (rad), up to max_walk_turn. */
constexpr double walk_start = 2.0;
constexpr double walk_step = 0.35;
constexpr double max_walk_turn = 1.8 * 3.14159265358979323846;

/* The least clearance of a tangent line the check of a converged path
 * allows (m): CablePath's own noise on small wraps of real muscles. */
constexpr double tangency_floor = 1e-9;

/* Restarts of CablePath from its own answer over surfaces whose hints are
 * only approximate (ellipsoid, torus). */
constexpr int polish_rounds = 4;

/* A CablePath from body a to body b over an ordered list of surfaces. */
struct CableRig {
    std::vector<int> surfaces;
    MultibodySystem sys;
    SimbodyMatterSubsystem matter;
    CableTrackerSubsystem cables;
    MobilizedBody::Translation a, b;
    std::vector<MobilizedBody::Free> bodies;
    std::vector<CableObstacle::Surface> obstacles;
    std::unique_ptr<CablePath> path;
    State state;
    State fresh; /* the default state: no solve accepted into it */
    Vector_<SpatialVec> F;

    CableRig(const std::vector<PathSurface> &all, const std::vector<int> &list)
        : surfaces(list), matter(sys), cables(sys)
    {
        const Body::Rigid body(MassProperties(1, Vec3(0), UnitInertia(1)));
        a = MobilizedBody::Translation(matter.Ground(), Transform(), body, Transform());
        b = MobilizedBody::Translation(matter.Ground(), Transform(), body, Transform());
        path.reset(new CablePath(cables, a, Vec3(0), b, Vec3(0)));
        for (int s : list) {
            bodies.push_back(MobilizedBody::Free(matter.Ground(), Transform(), body, Transform()));
            obstacles.push_back(CableObstacle::Surface(*path, bodies.back(), Transform(),
                                                       geometry(all[(size_t)s])));
        }
        sys.realizeTopology();
        state = sys.getDefaultState();
        fresh = state;
        F.resize(matter.getNumBodies());
    }

    static ContactGeometry geometry(const PathSurface &g)
    {
        switch (g.type) {
        case TLBF_WRAP_SPHERE: return ContactGeometry::Sphere(g.radius);
        case TLBF_WRAP_CYLINDER: return ContactGeometry::Cylinder(g.radius);
        case TLBF_WRAP_ELLIPSOID: return ContactGeometry::Ellipsoid(g.radii);
        case TLBF_WRAP_TORUS: break;
        }
        return ContactGeometry::Torus(g.torus_radius, g.tube_radius);
    }
};

/* One surface touching a straight piece: which layout wrap, and the hints
 * (ground) CablePath starts from. */
struct Contact {
    int wrap;
    Vec3 P, Q;
    double turn; /* rad round the surface */
};

/* A straight piece between consecutive active points (ground) and the
 * surfaces it touches, in path order. */
struct Piece {
    int first;  /* active index of its start point */
    int listed; /* listed index of its start point */
    int listed_end;
    std::vector<Contact> contacts;
};

} // namespace

struct tlbf_sb_paths {
    std::vector<PathSurface> surfaces;
    struct Layout {
        std::string name;
        int n_points;
        std::vector<tlbf_path_wrap> wraps;
    };
    std::vector<Layout> layouts;
    std::map<std::vector<int>, std::unique_ptr<CableRig>> rigs;
    /* per-solve scratch, sized at creation */
    std::vector<Piece> pieces;
    std::vector<Transform> pose; /* per wrap of the path being solved */
    std::vector<int> key;        /* the surfaces of the piece being solved */
};

namespace
{

const char *const create_where = "tlbf_sb_paths_create";
const char *const solve_where = "tlbf_sb_paths_solve";

std::string surface_label(const tlbf_wrap_surface &s, int i)
{
    return s.name && *s.name ? "surface '" + std::string(s.name) + "'"
                             : "surface " + std::to_string(i);
}

bool positive(double v)
{
    return std::isfinite(v) && v > 0;
}

int check_surface(const tlbf_wrap_surface &s, int i, PathSurface &g, tlbf_error *err)
{
    const std::string who = surface_label(s, i);
    g.name = s.name && *s.name ? s.name : "surface " + std::to_string(i);
    g.type = s.type;
    g.quadrant_axis = s.quadrant_axis;
    g.quadrant_sign = s.quadrant_sign;
    if (s.quadrant_axis < -1 || s.quadrant_axis > 2 ||
        (s.quadrant_axis >= 0 && s.quadrant_sign != 1 && s.quadrant_sign != -1))
        return fail(err, TLBF_EINVAL,
                    "%s: %s: quadrant axis %d sign %d (want -1, or 0..2 with +-1)", create_where,
                    who.c_str(), s.quadrant_axis, s.quadrant_sign);
    switch (s.type) {
    case TLBF_WRAP_SPHERE:
    case TLBF_WRAP_CYLINDER:
        if (!positive(s.radius))
            return fail(err, TLBF_EINVAL, "%s: %s: radius %g must be positive", create_where,
                        who.c_str(), s.radius);
        if (s.type == TLBF_WRAP_CYLINDER && !(std::isfinite(s.length) && s.length >= 0))
            return fail(err, TLBF_EINVAL, "%s: %s: cylinder length %g must be >= 0", create_where,
                        who.c_str(), s.length);
        g.radius = s.radius;
        g.length = s.type == TLBF_WRAP_CYLINDER ? s.length : 0;
        return 0;
    case TLBF_WRAP_ELLIPSOID:
        for (int k = 0; k < 3; ++k)
            if (!positive(s.radii[k]))
                return fail(err, TLBF_EINVAL, "%s: %s: ellipsoid radius %d is %g, must be positive",
                            create_where, who.c_str(), k, s.radii[k]);
        g.radii = Vec3(s.radii[0], s.radii[1], s.radii[2]);
        return 0;
    case TLBF_WRAP_TORUS:
        if (!positive(s.inner_radius) || !positive(s.outer_radius) ||
            s.outer_radius <= s.inner_radius)
            return fail(err, TLBF_EINVAL,
                        "%s: %s: torus radii inner %g outer %g (want 0 < inner < outer)",
                        create_where, who.c_str(), s.inner_radius, s.outer_radius);
        /* OpenSim's WrapTorus: outer = radius of the centre circle, inner =
         * radius of the tube (Simbody's torusRadius and tubeRadius) */
        g.torus_radius = s.outer_radius;
        g.tube_radius = s.inner_radius;
        return 0;
    }
    return fail(err, TLBF_EINVAL, "%s: %s: unknown wrap type %d", create_where, who.c_str(),
                (int)s.type);
}

int check_layout(const tlbf_path_layout &l, int p, int n_surfaces, tlbf_error *err)
{
    const std::string who =
        l.name && *l.name ? "path '" + std::string(l.name) + "'" : "path " + std::to_string(p);
    if (l.n_points < 2)
        return fail(err, TLBF_EINVAL, "%s: %s: %d points (a path needs at least 2)", create_where,
                    who.c_str(), l.n_points);
    if (l.n_wraps < 0 || (l.n_wraps > 0 && !l.wraps))
        return fail(err, TLBF_EINVAL, "%s: %s: %d wraps but no wrap array", create_where,
                    who.c_str(), l.n_wraps);
    for (int w = 0; w < l.n_wraps; ++w) {
        const tlbf_path_wrap &pw = l.wraps[w];
        if (pw.surface < 0 || pw.surface >= n_surfaces)
            return fail(err, TLBF_EINVAL, "%s: %s: wrap %d names surface %d (there are %d)",
                        create_where, who.c_str(), w, pw.surface, n_surfaces);
        const bool whole = pw.first_point == -1 && pw.last_point == -1;
        if (!whole &&
            (pw.first_point < 0 || pw.last_point >= l.n_points || pw.first_point >= pw.last_point))
            return fail(err, TLBF_EINVAL,
                        "%s: %s: wrap %d point range %d..%d is not within 0..%d (or -1 -1)",
                        create_where, who.c_str(), w, pw.first_point, pw.last_point,
                        l.n_points - 1);
    }
    return 0;
}

CableRig &rig_for(tlbf_sb_paths *ps, const std::vector<int> &list)
{
    auto it = ps->rigs.find(list);
    if (it != ps->rigs.end()) return *it->second;
    std::unique_ptr<CableRig> rig(new CableRig(ps->surfaces, list));
    CableRig &r = *rig;
    ps->rigs.emplace(list, std::move(rig));
    return r;
}

Vec3 to_vec(const double *v)
{
    return Vec3(v[0], v[1], v[2]);
}

} // namespace

extern "C" int tlbf_sb_paths_create(int n_surfaces, const tlbf_wrap_surface *surfaces, int n_paths,
                                    const tlbf_path_layout *layouts, tlbf_sb_paths **paths,
                                    tlbf_error *err)
{
    if (!paths) return fail(err, TLBF_EINVAL, "%s: no output handle", create_where);
    *paths = nullptr;
    if (n_surfaces < 0 || (n_surfaces > 0 && !surfaces) || n_paths < 0 || (n_paths > 0 && !layouts))
        return fail(err, TLBF_EINVAL, "%s: %d surfaces and %d paths, arrays missing", create_where,
                    n_surfaces, n_paths);
    TLBF_SB_TRY_QUIET
    std::unique_ptr<tlbf_sb_paths> ps(new tlbf_sb_paths);
    ps->surfaces.resize((size_t)n_surfaces);
    for (int i = 0; i < n_surfaces; ++i) {
        const int rc = check_surface(surfaces[i], i, ps->surfaces[(size_t)i], err);
        if (rc) return rc;
    }
    size_t max_points = 2, max_wraps = 0;
    for (int p = 0; p < n_paths; ++p) {
        const int rc = check_layout(layouts[p], p, n_surfaces, err);
        if (rc) return rc;
        tlbf_sb_paths::Layout l;
        l.name =
            layouts[p].name && *layouts[p].name ? layouts[p].name : "path " + std::to_string(p);
        l.n_points = layouts[p].n_points;
        l.wraps.assign(layouts[p].wraps, layouts[p].wraps + layouts[p].n_wraps);
        max_points = std::max(max_points, (size_t)l.n_points);
        max_wraps = std::max(max_wraps, l.wraps.size());
        /* every single-surface rig now: most wrapped pieces touch one */
        for (const tlbf_path_wrap &w : l.wraps)
            rig_for(ps.get(), std::vector<int>(1, w.surface));
        ps->layouts.push_back(std::move(l));
    }
    ps->pieces.resize(max_points);
    for (Piece &pc : ps->pieces)
        pc.contacts.reserve(max_wraps);
    ps->pose.resize(max_wraps);
    ps->key.reserve(max_surfaces_per_piece);
    *paths = ps.release();
    return 0;
    TLBF_SB_CATCH(create_where, "building the CablePath systems")
}

extern "C" void tlbf_sb_paths_free(tlbf_sb_paths *paths)
{
    try {
        const QuietConsole quiet;
        delete paths;
    } catch (...) { /* nothing can be reported from here */
    }
}

namespace
{

int check_solve_input(const tlbf_sb_paths *ps, int path, const tlbf_path_input *in,
                      const tlbf_path_solution *out, tlbf_error *err)
{
    if (!ps || !in || !out) return fail(err, TLBF_EINVAL, "%s: missing argument", solve_where);
    if (path < 0 || path >= (int)ps->layouts.size())
        return fail(err, TLBF_EINVAL, "%s: path %d out of range (there are %d)", solve_where, path,
                    (int)ps->layouts.size());
    const tlbf_sb_paths::Layout &l = ps->layouts[(size_t)path];
    const char *who = l.name.c_str();
    if (in->n_active < 2 || in->n_active > l.n_points || !in->active || !in->points)
        return fail(err, TLBF_EINVAL, "%s: path '%s': %d active points (want 2..%d, with arrays)",
                    solve_where, who, in->n_active, l.n_points);
    for (int k = 0; k < in->n_active; ++k) {
        const int i = in->active[k];
        if (i < 0 || i >= l.n_points || (k > 0 && i <= in->active[k - 1]))
            return fail(err, TLBF_EINVAL,
                        "%s: path '%s': active point %d is listed point %d (want increasing, "
                        "0..%d)",
                        solve_where, who, k, i, l.n_points - 1);
        if (!finite3(in->points + 3 * k))
            return fail(err, TLBF_EINVAL, "%s: path '%s': point %d is not finite", solve_where, who,
                        i);
    }
    if (!l.wraps.empty() && !in->wrap_pose)
        return fail(err, TLBF_EINVAL, "%s: path '%s': no wrap poses", solve_where, who);
    for (size_t w = 0; w < l.wraps.size(); ++w) {
        const tlbf_pose &X = in->wrap_pose[w];
        double worst = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double d = (i == j) ? -1.0 : 0.0;
                for (int k = 0; k < 3; ++k)
                    d += X.R[k + 3 * i] * X.R[k + 3 * j];
                worst = std::isfinite(d) ? std::max(worst, std::fabs(d)) : INFINITY;
            }
        if (!(worst < 1e-6) || !finite3(X.p))
            return fail(err, TLBF_EINVAL,
                        "%s: path '%s': pose of wrap %d (%s) is not a finite rotation and "
                        "translation",
                        solve_where, who, (int)w,
                        ps->surfaces[(size_t)l.wraps[w].surface].name.c_str());
    }
    if (!out->point_force || (!l.wraps.empty() && (!out->wrap_force || !out->wrap_contact)))
        return fail(err, TLBF_EINVAL, "%s: path '%s': output arrays missing", solve_where, who);
    return 0;
}

/* The ground position of the start (k) and end (k + 1) of piece k's
 * sub-piece j: the path between contacts j - 1 and j. */
void sub_piece(const Piece &pc, const double *pts, int j, Vec3 &from, Vec3 &to)
{
    from = j == 0 ? to_vec(pts + 3 * pc.first) : pc.contacts[(size_t)j - 1].Q;
    to = j == (int)pc.contacts.size() ? to_vec(pts + 3 * (pc.first + 1)) : pc.contacts[(size_t)j].P;
}

/* Decide which wraps touch which straight piece, as the analytic engine
 * (docs/paths.md): each wrap in the order of the layout, on the pieces
 * within its point range as the earlier wraps left them, the first piece it
 * pierces, else the forced (quadrant) wrap that lengthens the path least. */
void find_contacts(tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, const tlbf_path_input *in,
                   int n_pieces)
{
    for (int k = 0; k < n_pieces; ++k) {
        Piece &pc = ps->pieces[(size_t)k];
        pc.first = k;
        pc.listed = in->active[k];
        pc.listed_end = in->active[k + 1];
        pc.contacts.clear();
    }
    for (size_t w = 0; w < l.wraps.size(); ++w) {
        const tlbf_path_wrap &pw = l.wraps[w];
        const PathSurface &g = ps->surfaces[(size_t)pw.surface];
        const Transform &X = ps->pose[w];
        const int first = pw.first_point < 0 ? 0 : pw.first_point;
        const int last = pw.last_point < 0 ? l.n_points - 1 : pw.last_point;
        int best_piece = -1, best_slot = 0;
        double best_gain = INFINITY, best_turn = 0;
        Vec3 bestP, bestQ;
        bool found_pierce = false;
        for (int k = 0; k < n_pieces && !found_pierce; ++k) {
            Piece &pc = ps->pieces[(size_t)k];
            if (pc.listed < first || pc.listed_end > last) continue;
            if ((int)pc.contacts.size() >= max_surfaces_per_piece) continue;
            for (int j = 0; j <= (int)pc.contacts.size() && !found_pierce; ++j) {
                Vec3 from, to, P, Q;
                sub_piece(pc, in->points, j, from, to);
                double wrapped, turn;
                bool pierces;
                if (!path_surface_contact(g, ~X * from, ~X * to, P, Q, wrapped, turn, pierces))
                    continue;
                const double gain = wrapped - (to - from).norm();
                if (pierces || gain < best_gain) {
                    found_pierce = pierces;
                    best_gain = gain, best_piece = k, best_slot = j, best_turn = turn;
                    bestP = X * P, bestQ = X * Q;
                }
            }
        }
        if (best_piece < 0) continue;
        std::vector<Contact> &cs = ps->pieces[(size_t)best_piece].contacts;
        cs.insert(cs.begin() + best_slot, Contact{(int)w, bestP, bestQ, best_turn});
    }
}

/* Hints for a piece with several surfaces: each surface's wrap between the
 * previous contact and the next one's hint (ground), twice over. */
void refine_hints(tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, Piece &pc, const double *pts)
{
    if (pc.contacts.size() < 2) return;
    for (int sweep = 0; sweep < 2; ++sweep)
        for (size_t j = 0; j < pc.contacts.size(); ++j) {
            Contact &c = pc.contacts[j];
            const Transform &X = ps->pose[(size_t)c.wrap];
            const PathSurface &g = ps->surfaces[(size_t)l.wraps[(size_t)c.wrap].surface];
            const Vec3 from = j == 0 ? to_vec(pts + 3 * pc.first) : pc.contacts[j - 1].Q;
            const Vec3 to = j + 1 == pc.contacts.size() ? to_vec(pts + 3 * (pc.first + 1))
                                                        : pc.contacts[j + 1].P;
            Vec3 P, Q;
            double wrapped, turn;
            bool pierces;
            if (path_surface_contact(g, ~X * from, ~X * to, P, Q, wrapped, turn, pierces))
                c.P = X * P, c.Q = X * Q, c.turn = turn;
        }
}

void add_point(tlbf_path_solution *out, const Vec3 &v)
{
    if (!out->polyline || out->n_polyline >= out->max_polyline) return;
    for (int i = 0; i < 3; ++i)
        out->polyline[3 * out->n_polyline + i] = v[i];
    ++out->n_polyline;
}

struct PieceResult {
    double length;
    Vec3 f_start, f_end; /* unit-tension forces on the two end points */
};

/* Where CablePath put a wrapped piece, recovered from its unit forces: the
 * first straight line leaves A along f_start; each surface's moment about
 * its origin fixes the line it sends on (r x e = M + (P - o) x e_in). The
 * contact points are the lines' points nearest each surface, `gap` their
 * clearance (zero for a tangent line). */
struct Recovered {
    Vec3 P[max_surfaces_per_piece], Q[max_surfaces_per_piece];
    Vec3 e_in[max_surfaces_per_piece]; /* the direction the path arrives at each surface */
    double gapP[max_surfaces_per_piece], gapQ[max_surfaces_per_piece];
    double straight;   /* the straight parts' length */
    double worst_unit; /* | |e| - 1 | of the lines' directions */
};

const PathSurface &surface_of(const tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l,
                              const Contact &c)
{
    return ps->surfaces[(size_t)l.wraps[(size_t)c.wrap].surface];
}

void recover(const tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, const Piece &pc,
             const CableRig &rig, const Vec3 &A, const Vec3 &B, const Vec3 *nearP,
             const Vec3 *nearQ, const Vec3 &f_start, Recovered &rc)
{
    Vec3 x0 = A, e = f_start;
    rc.straight = 0;
    rc.worst_unit = std::fabs(e.norm() - 1);
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        const Transform &X = ps->pose[(size_t)pc.contacts[j].wrap];
        const PathSurface &g = surface_of(ps, l, pc.contacts[j]);
        const SpatialVec &Fs = rig.F[rig.bodies[j].getMobilizedBodyIndex()];
        const Vec3 e_out = e + Fs[1];
        rc.worst_unit = std::max(rc.worst_unit, std::fabs(e_out.norm() - 1));
        const Vec3 e_unit = e_out / e_out.norm();
        Vec3 P_S, Q_S;
        rc.gapP[j] = path_surface_tangent(g, ~X * x0, ~X.R() * e, ~X * nearP[j], P_S);
        rc.P[j] = X * P_S;
        rc.e_in[j] = e;
        const Vec3 line_moment = Fs[0] + cross(rc.P[j] - X.p(), e);
        const Vec3 x1 = X.p() + cross(e_unit, line_moment);
        rc.gapQ[j] = path_surface_tangent(g, ~X * x1, ~X.R() * e_unit, ~X * nearQ[j], Q_S);
        rc.Q[j] = X * Q_S;
        rc.straight += (rc.P[j] - x0).norm();
        x0 = rc.Q[j];
        e = e_unit;
    }
    rc.straight += (B - x0).norm();
}

/* One CablePath solve of the piece, restarted from hints P, Q (ground). */
void run_rig(const tlbf_sb_paths *ps, const Piece &pc, CableRig &rig, const Vec3 &A, const Vec3 &B,
             const Vec3 *P, const Vec3 *Q, PieceResult &res)
{
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        const Transform &X = ps->pose[(size_t)pc.contacts[j].wrap];
        rig.obstacles[j].setContactPointHints(~X * P[j], ~X * Q[j]);
    }
    /* CablePath reads the hints when it realizes Instance: that restart is
     * what makes the answer independent of earlier solves */
    rig.state.invalidateAllCacheAtOrAbove(Stage::Instance);
    rig.a.setQToFitTranslation(rig.state, A);
    rig.b.setQToFitTranslation(rig.state, B);
    for (size_t j = 0; j < pc.contacts.size(); ++j)
        rig.bodies[j].setQToFitTransform(rig.state, ps->pose[(size_t)pc.contacts[j].wrap]);
    rig.sys.realize(rig.state, Stage::Position);
    res.length = rig.path->getCableLength(rig.state);
    rig.F.setToZero();
    rig.path->applyBodyForces(rig.state, 1.0, rig.F);
    res.f_start = rig.F[rig.a.getMobilizedBodyIndex()][1];
    res.f_end = rig.F[rig.b.getMobilizedBodyIndex()][1];
}

double surface_scale(const PathSurface &g)
{
    switch (g.type) {
    case TLBF_WRAP_SPHERE:
    case TLBF_WRAP_CYLINDER: return g.radius;
    case TLBF_WRAP_ELLIPSOID: return std::max(g.radii[0], std::max(g.radii[1], g.radii[2]));
    case TLBF_WRAP_TORUS: break;
    }
    return g.tube_radius;
}

/* Is what CablePath converged to a wrap? Tangent lines (a line off
 * tangency by an angle a clears the surface by -scale a^2/2; CablePath
 * leaves its contact points off the surface by up to about 1e-11 m, so
 * the bound is 1e-9 m, which catches a = 3e-4 on a 2 cm surface),
 * contacts on the side of the hints, no negative wrap; for one sphere or
 * cylinder, the exact length. */
int check_wrapped(const tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, const Piece &pc,
                  const Vec3 &A, const Vec3 &B, const PieceResult &res, const Recovered &rc,
                  tlbf_error *err)
{
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        const Contact &c = pc.contacts[j];
        const Transform &X = ps->pose[(size_t)c.wrap];
        const PathSurface &g = surface_of(ps, l, c);
        const double tol = std::max(1e-10 * surface_scale(g), tangency_floor);
        const bool side_ok =
            dot(path_surface_normal(g, ~X * rc.P[j]), path_surface_normal(g, ~X * c.P)) > 0 &&
            dot(path_surface_normal(g, ~X * rc.Q[j]), path_surface_normal(g, ~X * c.Q)) > 0;
        if (!std::isfinite(res.length) || rc.worst_unit > 1e-6 || std::fabs(rc.gapP[j]) > tol ||
            std::fabs(rc.gapQ[j]) > tol || !side_ok)
            return fail(err, TLBF_ENUMERIC,
                        "%s: path '%s': CablePath found no valid wrap over %s (a %.0f degree "
                        "wrap; tangency gaps %.3g and %.3g m, %s side)",
                        solve_where, l.name.c_str(), g.name.c_str(), c.turn * 180 / Pi, rc.gapP[j],
                        rc.gapQ[j], side_ok ? "right" : "wrong");
        if (pc.contacts.size() == 1 &&
            (g.type == TLBF_WRAP_SPHERE || g.type == TLBF_WRAP_CYLINDER)) {
            Vec3 Ph, Qh;
            double exact, turn;
            bool pierces;
            if (path_surface_contact(g, ~X * A, ~X * B, Ph, Qh, exact, turn, pierces) &&
                std::fabs(exact - res.length) > exact_tolerance)
                return fail(err, TLBF_ENUMERIC,
                            "%s: path '%s': CablePath did not converge over %s (length %.12g m, "
                            "exact %.12g m)",
                            solve_where, l.name.c_str(), g.name.c_str(), res.length, exact);
        }
    }
    if (res.length - rc.straight < -1e-9 * (1 + res.length))
        return fail(err, TLBF_ENUMERIC,
                    "%s: path '%s': CablePath returned a negative wrap (%.3g m) over %s",
                    solve_where, l.name.c_str(), res.length - rc.straight,
                    surface_of(ps, l, pc.contacts[0]).name.c_str());
    return 0;
}

/* The length of the geodesic from P to Q (ground) that a path arriving
 * along e_in follows over a sphere (the great circle) or a cylinder (the
 * helix round its z axis); false for other surfaces. CablePath integrates
 * its geodesics numerically, with an error of up to about 1e-7 m that does
 * not vary smoothly with the end points, so central differences of its own
 * length are noisy; the closed form between its contact points is smooth,
 * and off by only the square of their error (they are where the length is
 * stationary). */
bool closed_form_arc(const PathSurface &g, const Transform &X, const Vec3 &P, const Vec3 &Q,
                     const Vec3 &e_in, double &length)
{
    const Vec3 p = ~X * P, q = ~X * Q, e = ~X.R() * e_in;
    if (g.type == TLBF_WRAP_SPHERE) { /* the great circle the path enters along e */
        const Vec3 n = cross(p, e);
        double turn = std::atan2(dot(cross(p, q), n) / n.norm(), dot(p, q));
        if (turn < 0) turn += 2 * Pi;
        length = g.radius * turn;
        return true;
    }
    if (g.type != TLBF_WRAP_CYLINDER) return false;
    double turn = std::atan2(p[0] * q[1] - p[1] * q[0], p[0] * q[0] + p[1] * q[1]);
    const double travel = p[0] * e[1] - p[1] * e[0]; /* + when the path turns positively */
    if (travel * turn < 0) turn += travel > 0 ? 2 * Pi : -2 * Pi;
    length = std::sqrt(g.radius * turn * g.radius * turn + (q[2] - p[2]) * (q[2] - p[2]));
    return true;
}

/* The piece's length from the recovered contact points where every surface
 * on it has a closed-form geodesic; else CablePath's own. */
double piece_length(const tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, const Piece &pc,
                    const Recovered &rc, double cable_length)
{
    double length = rc.straight;
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        const Contact &c = pc.contacts[j];
        double arc;
        if (!closed_form_arc(surface_of(ps, l, c), ps->pose[(size_t)c.wrap], rc.P[j], rc.Q[j],
                             rc.e_in[j], arc))
            return cable_length;
        length += arc;
    }
    return length;
}

/* A wrap beyond max_turn over a lone sphere or cylinder, which CablePath
 * started afresh would take the short way between its contact points: the
 * piece's end B is turned back about the wrap's axis (through the surface
 * origin) until the wrap turns walk_start, solved, then turned forward by at
 * most walk_step per solve, each answer accepted into the State
 * (autoUpdateDiscreteVariables) so that the next continues its geodesic the
 * same way round. The contact point of A does not move; Q turns with B.
 * Every walk starts from the default State and the State is reset after it,
 * so the answer depends only on the input. */
void walk_long_wrap(const tlbf_sb_paths *ps, const Piece &pc, CableRig &rig, const Vec3 &A,
                    const Vec3 &B, PieceResult &res)
{
    const Contact &c = pc.contacts[0];
    const Transform &X = ps->pose[(size_t)c.wrap];
    const Vec3 o = X.p(), z = X.R().z().asVec3();
    Vec3 axis = cross(c.P - o, c.P - A); /* the way the path turns at P */
    axis = ps->surfaces[(size_t)rig.surfaces[0]].type == TLBF_WRAP_CYLINDER
        ? (dot(axis, z) >= 0 ? z : Vec3(-z))
        : axis / axis.norm();
    const double back = c.turn - walk_start;
    const int steps = (int)std::ceil(back / walk_step);
    rig.state = rig.fresh;
    for (int k = 0; k <= steps; ++k) {
        const Rotation R(-back * (1.0 - (double)k / steps), UnitVec3(axis, true));
        const Vec3 Bk = o + R * (B - o), Qk = o + R * (c.Q - o);
        run_rig(ps, pc, rig, A, Bk, &c.P, &Qk, res);
        rig.state.autoUpdateDiscreteVariables();
    }
}

/* Solve one wrapped piece with its CablePath, restarted from the hints;
 * over ellipsoids and tori (approximate hints), restarted again from where
 * it stopped until the length settles; then checked. */
int solve_wrapped(tlbf_sb_paths *ps, const tlbf_sb_paths::Layout &l, const Piece &pc,
                  const double *pts, tlbf_path_solution *out, PieceResult &res, tlbf_error *err)
{
    int list_buf[max_surfaces_per_piece];
    bool approximate = false, walk = false;
    Vec3 hintP[max_surfaces_per_piece], hintQ[max_surfaces_per_piece];
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        const Contact &c = pc.contacts[j];
        const PathSurface &g = surface_of(ps, l, c);
        const bool walkable = pc.contacts.size() == 1 && c.turn <= max_walk_turn &&
            (g.type == TLBF_WRAP_SPHERE || g.type == TLBF_WRAP_CYLINDER);
        if (c.turn > max_turn && !walkable)
            return fail(err, TLBF_ENUMERIC,
                        "%s: path '%s': the wrap over %s turns %.0f degrees; CablePath cannot "
                        "solve wraps beyond %.0f degrees (its geodesic between the contact points "
                        "may take the other way round; a lone sphere or cylinder is walked there, "
                        "up to %.0f degrees)",
                        solve_where, l.name.c_str(), g.name.c_str(), c.turn * 180 / Pi,
                        max_turn * 180 / Pi, max_walk_turn * 180 / Pi);
        walk = c.turn > max_turn;
        list_buf[j] = l.wraps[(size_t)c.wrap].surface;
        approximate |= g.type == TLBF_WRAP_ELLIPSOID || g.type == TLBF_WRAP_TORUS;
        hintP[j] = c.P, hintQ[j] = c.Q;
    }
    ps->key.assign(list_buf, list_buf + pc.contacts.size());
    CableRig &rig = rig_for(ps, ps->key);
    const Vec3 A = to_vec(pts + 3 * pc.first), B = to_vec(pts + 3 * (pc.first + 1));
    Recovered rc;
    if (walk)
        walk_long_wrap(ps, pc, rig, A, B, res);
    else
        run_rig(ps, pc, rig, A, B, hintP, hintQ, res);
    recover(ps, l, pc, rig, A, B, hintP, hintQ, res.f_start, rc);
    if (walk) rig.state = rig.fresh; /* no answer carries over to the next solve */
    for (int round = 0; approximate && round < polish_rounds; ++round) {
        const double before = res.length;
        run_rig(ps, pc, rig, A, B, rc.P, rc.Q, res);
        recover(ps, l, pc, rig, A, B, hintP, hintQ, res.f_start, rc);
        if (std::fabs(res.length - before) < 1e-13) break;
    }
    const int code = check_wrapped(ps, l, pc, A, B, res, rc, err);
    if (code) return code;
    res.length = piece_length(ps, l, pc, rc, res.length);
    for (size_t j = 0; j < pc.contacts.size(); ++j) {
        add_point(out, rc.P[j]);
        add_point(out, rc.Q[j]);
        const SpatialVec &Fs = rig.F[rig.bodies[j].getMobilizedBodyIndex()];
        double *wf = out->wrap_force + 6 * pc.contacts[j].wrap;
        for (int i = 0; i < 3; ++i)
            wf[i] = Fs[0][i], wf[3 + i] = Fs[1][i];
        out->wrap_contact[pc.contacts[j].wrap] = 1;
    }
    return 0;
}

int solve_path(tlbf_sb_paths *ps, int path, const tlbf_path_input *in, tlbf_path_solution *out,
               tlbf_error *err)
{
    const tlbf_sb_paths::Layout &l = ps->layouts[(size_t)path];
    for (size_t w = 0; w < l.wraps.size(); ++w) {
        const tlbf_pose &X = in->wrap_pose[w];
        Mat33 R;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                R(i, j) = X.R[i + 3 * j];
        ps->pose[w] = Transform(Rotation(R, true), to_vec(X.p));
        out->wrap_contact[w] = 0;
        for (int i = 0; i < 6; ++i)
            out->wrap_force[6 * w + i] = 0;
    }
    for (int k = 0; k < 3 * l.n_points; ++k)
        out->point_force[k] = 0;
    out->length = 0;
    out->n_polyline = 0;
    const int n_pieces = in->n_active - 1;
    for (int k = 0; k < n_pieces; ++k) {
        const Vec3 a = to_vec(in->points + 3 * k), b = to_vec(in->points + 3 * (k + 1));
        if (!((b - a).norm() > 1e-12))
            return fail(err, TLBF_ENUMERIC,
                        "%s: path '%s': points %d and %d coincide (no direction for the tension)",
                        solve_where, l.name.c_str(), in->active[k], in->active[k + 1]);
    }
    find_contacts(ps, l, in, n_pieces);
    for (int k = 0; k < n_pieces; ++k) {
        Piece &pc = ps->pieces[(size_t)k];
        const Vec3 a = to_vec(in->points + 3 * k), b = to_vec(in->points + 3 * (k + 1));
        add_point(out, a);
        PieceResult r{0, Vec3(0), Vec3(0)};
        if (pc.contacts.empty()) { /* a straight piece: CablePath would give the same line */
            r.length = (b - a).norm();
            r.f_start = (b - a) / r.length;
            r.f_end = -r.f_start;
        } else {
            refine_hints(ps, l, pc, in->points);
            const int rc = solve_wrapped(ps, l, pc, in->points, out, r, err);
            if (rc) return rc;
        }
        out->length += r.length;
        for (int i = 0; i < 3; ++i) {
            out->point_force[3 * k + i] += r.f_start[i];
            out->point_force[3 * (k + 1) + i] += r.f_end[i];
        }
    }
    add_point(out, to_vec(in->points + 3 * n_pieces));
    return 0;
}

} // namespace

extern "C" int tlbf_sb_paths_solve(tlbf_sb_paths *paths, int path, const tlbf_path_input *in,
                                   tlbf_path_solution *out, tlbf_error *err)
{
    const int rc = check_solve_input(paths, path, in, out, err);
    if (rc) return rc;
    TLBF_SB_TRY_QUIET
    return solve_path(paths, path, in, out, err);
    TLBF_SB_CATCH(solve_where, "solving path '" + paths->layouts[(size_t)path].name + "'")
}

/* bridge_paths.hpp - what the CablePath engine's two files share (private to
 * simbody_bridge/bridge_paths*.cpp): the checked wrap surface and the
 * geometry bridge_paths_geometry.cpp provides to bridge_paths.cpp. */
#ifndef TLBF_BRIDGE_PATHS_HPP
#define TLBF_BRIDGE_PATHS_HPP

#include "bridge_internal.hpp"

namespace tlbf_bridge
{

/* ==================== wrap geometry of the CablePath engine (bridge_paths*.cpp) */

/* A wrap surface in its frame S, checked and in Simbody's terms (torus:
 * torus_radius = OpenSim's outer_radius, tube_radius = its inner_radius). */
struct PathSurface {
    std::string name;
    tlbf_wrap_type type;
    double radius = 0, length = 0;
    Vec3 radii = Vec3(0);
    double torus_radius = 0, tube_radius = 0;
    int quadrant_axis = -1, quadrant_sign = 1;
};

/* Does the straight piece p1 -> p2 (in S) touch the surface, and where? On
 * contact: the contact-point hints P, Q (exact for sphere and cylinder) and
 * the length p1 -> P -> surface -> Q -> p2 (exact for sphere and cylinder,
 * an estimate otherwise) and the angle the wrap turns through round the
 * surface (rad; the torus: round its tube), and whether the straight piece
 * pierces the surface (else the contact is a quadrant's forced wrap). Lift-off and quadrant rules: docs/paths.md. */
bool path_surface_contact(const PathSurface &g, const Vec3 &p1, const Vec3 &p2, Vec3 &P, Vec3 &Q,
                          double &wrapped_length, double &turn, bool &pierces);
/* The point P of the line x0 + t e (in S, e a unit vector) nearest the
 * surface (torus: searched around `near`), and its signed clearance (zero
 * for a tangent line, negative when the line enters the surface). */
double path_surface_tangent(const PathSurface &g, const Vec3 &x0, const Vec3 &e, const Vec3 &near,
                            Vec3 &P);
/* The outward unit normal at (or, off the surface, for) a point x in S. */
Vec3 path_surface_normal(const PathSurface &g, const Vec3 &x);

} // namespace tlbf_bridge

#endif

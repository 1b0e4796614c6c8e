/* tlbf_simbody_cxx.hpp - C++ access to the Simbody objects behind the C API,
 * for C++ benchmarks and reference tests only (the framework uses the C
 * header). Lets a benchmark call the same Simbody functions on the same
 * System and State directly, to measure the bridge's overhead.
 *
 * Include this before any other header that includes Simbody: Debian's
 * Simbody 3.7 is built without NDEBUG and the inline State classes change
 * layout with it, so NDEBUG must be undefined for every Simbody include. */
#ifndef TLBF_SIMBODY_CXX_HPP
#define TLBF_SIMBODY_CXX_HPP

#undef NDEBUG
/* Simbody's headers are not warning-clean (and GCC 12 reports false
 * -Warray-bounds positives in its inlined Vec/Mat loops). */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wdeprecated-copy"
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <Simbody.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include "tlbf_simbody.h"

namespace tlbf_sb_cxx
{

const SimTK::MultibodySystem &system(const tlbf_sb_model *m);
const SimTK::SimbodyMatterSubsystem &matter(const tlbf_sb_model *m);
/* The State a tlbf_sb_state owns (not valid for a callback view). */
SimTK::State &state(tlbf_sb_state *s);
/* Bridge q index -> Simbody QIndex (they differ after a ball/free joint). */
int q_index(const tlbf_sb_model *m, int q);
/* Gravity as spatial forces at the body origins, in Ground (Position stage). */
void gravity_forces(const tlbf_sb_model *m, const SimTK::State &s,
                    SimTK::Vector_<SimTK::SpatialVec> &F);

} // namespace tlbf_sb_cxx

#endif

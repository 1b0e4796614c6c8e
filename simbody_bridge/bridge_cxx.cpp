/* bridge_cxx.cpp - the C++ access of tlbf_simbody_cxx.hpp (benchmarks and
 * reference tests only). */
#include "bridge_internal.hpp"
#include "tlbf_simbody_cxx.hpp"

using namespace tlbf_bridge;

namespace tlbf_sb_cxx
{
const MultibodySystem &system(const tlbf_sb_model *m)
{
    return m->sys;
}
const SimbodyMatterSubsystem &matter(const tlbf_sb_model *m)
{
    return m->matter;
}
State &state(tlbf_sb_state *s)
{
    return s->own;
}
int q_index(const tlbf_sb_model *m, int q)
{
    return m->qmap[(size_t)q];
}
void gravity_forces(const tlbf_sb_model *m, const State &s, Vector_<SpatialVec> &F)
{
    m->fg->gravityForces(s, F);
}
} // namespace tlbf_sb_cxx

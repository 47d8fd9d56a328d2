// Boost.Odeint's classical RK4 as an Integrator (odeint-rk4), the peer a C++ user would pick
// instead of a hand-written rk4. Compiled only when Boost is found (ODESTUDY_HAVE_ODEINT).
#pragma once

#ifdef ODESTUDY_HAVE_ODEINT

#include "odestudy/integrators/registry.hpp"

namespace odestudy {

const IntegratorEntry& odeint_rk4_entry();

}  // namespace odestudy

#endif  // ODESTUDY_HAVE_ODEINT

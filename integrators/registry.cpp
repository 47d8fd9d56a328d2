#include "odestudy/integrators/registry.hpp"

#include <fmt/format.h>

namespace odestudy {

// One line per method: the entry function lives in the method's own file.
const IntegratorEntry& explicit_euler_entry();
const IntegratorEntry& midpoint_entry();
const IntegratorEntry& heun_entry();
const IntegratorEntry& rk4_entry();
const IntegratorEntry& symplectic_euler_entry();
const IntegratorEntry& verlet_entry();
const IntegratorEntry& velocity_verlet_entry();
const IntegratorEntry& implicit_euler_entry();
const IntegratorEntry& implicit_midpoint_entry();
const IntegratorEntry& implicit_euler_cg_entry();
const IntegratorEntry& baraff_witkin_entry();
const IntegratorEntry& verlet_constrained_entry();
const IntegratorEntry& cvode_bdf_entry();
const IntegratorEntry& cvode_adams_entry();
const IntegratorEntry& arkode_rk4_entry();
const IntegratorEntry& arkode_erk_entry();
#ifdef ODESTUDY_HAVE_ODEINT
const IntegratorEntry& odeint_rk4_entry();
#endif

const std::vector<IntegratorEntry>& integrator_registry() {
  static const std::vector<IntegratorEntry> entries = {
      explicit_euler_entry(),
      midpoint_entry(),
      heun_entry(),
      rk4_entry(),
      symplectic_euler_entry(),
      verlet_entry(),
      velocity_verlet_entry(),
      implicit_euler_entry(),
      implicit_midpoint_entry(),
      implicit_euler_cg_entry(),
      baraff_witkin_entry(),
      verlet_constrained_entry(),
      cvode_bdf_entry(),
      cvode_adams_entry(),
      arkode_rk4_entry(),
      arkode_erk_entry(),
#ifdef ODESTUDY_HAVE_ODEINT
      odeint_rk4_entry(),
#endif
  };
  return entries;
}

const IntegratorEntry* find_integrator(std::string_view name) {
  for (const auto& e : integrator_registry())
    if (e.info.name == name) return &e;
  return nullptr;
}

std::vector<std::string> integrator_names() {
  std::vector<std::string> names;
  for (const auto& e : integrator_registry()) names.push_back(e.info.name);
  return names;
}

std::unique_ptr<Integrator> make_integrator(std::string_view name) {
  const IntegratorEntry* e = find_integrator(name);
  if (e == nullptr) return make_integrator(name, Parameters{});  // throws the full message
  return e->make(Parameters(e->options));
}

std::unique_ptr<Integrator> make_integrator(std::string_view name, const Parameters& options) {
  const IntegratorEntry* e = find_integrator(name);
  if (e == nullptr) {
    std::string names;
    for (const auto& n : integrator_names()) names += (names.empty() ? "" : ", ") + n;
    throw InvalidParameter(fmt::format("unknown integrator '{}'; accepted: {}", name, names));
  }
  return e->make(options);
}

}  // namespace odestudy

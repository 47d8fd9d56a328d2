#include "odestudy/problems/parameters.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <limits>

namespace odestudy {

ParameterSpec ParameterSpec::real(std::string name, double def, double lower, double upper,
                                  bool lower_open, std::string help) {
  ParameterSpec s;
  s.name = std::move(name);
  s.kind = ParameterKind::real;
  s.default_value = def;
  s.lower = lower;
  s.upper = upper;
  s.lower_open = lower_open;
  s.help = std::move(help);
  return s;
}

ParameterSpec ParameterSpec::positive(std::string name, double def, std::string help) {
  return real(std::move(name), def, 0.0, 1e300, true, std::move(help));
}

ParameterSpec ParameterSpec::non_negative(std::string name, double def, std::string help) {
  return real(std::move(name), def, 0.0, 1e300, false, std::move(help));
}

ParameterSpec ParameterSpec::integer(std::string name, long def, long lower, long upper,
                                     std::string help) {
  ParameterSpec s = real(std::move(name), static_cast<double>(def), static_cast<double>(lower),
                         static_cast<double>(upper), false, std::move(help));
  s.kind = ParameterKind::integer;
  return s;
}

ParameterSpec ParameterSpec::flag(std::string name, bool def, std::string help) {
  ParameterSpec s;
  s.name = std::move(name);
  s.kind = ParameterKind::boolean;
  s.default_value = def ? 1.0 : 0.0;
  s.help = std::move(help);
  return s;
}

ParameterSpec ParameterSpec::choice(std::string name, std::vector<std::string> choices,
                                    std::size_t def, std::string help) {
  ParameterSpec s;
  s.name = std::move(name);
  s.kind = ParameterKind::choice;
  s.default_value = static_cast<double>(def);
  s.choices = std::move(choices);
  s.help = std::move(help);
  return s;
}

ParameterSpec ParameterSpec::text(std::string name, std::string def, std::string accepted,
                                  std::string help) {
  ParameterSpec s;
  s.name = std::move(name);
  s.kind = ParameterKind::text;
  s.default_string = std::move(def);
  s.text_accepted = std::move(accepted);
  s.help = std::move(help);
  return s;
}

namespace {

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

std::string range_text(const ParameterSpec& s) {
  const bool has_lower = s.lower > -1e299;
  const bool has_upper = s.upper < 1e299;
  const char* what = s.kind == ParameterKind::integer ? "an integer" : "a finite real number";
  if (has_lower && has_upper)
    return fmt::format("{} in {}{:g}, {:g}]", what, s.lower_open ? "(" : "[", s.lower, s.upper);
  if (has_lower) return fmt::format("{} {} {:g}", what, s.lower_open ? ">" : ">=", s.lower);
  if (has_upper) return fmt::format("{} <= {:g}", what, s.upper);
  return what;
}

bool in_range(const ParameterSpec& s, double v) {
  if (!std::isfinite(v)) return false;
  if (s.lower_open ? !(v > s.lower) : !(v >= s.lower)) return false;
  return v <= s.upper;
}

}  // namespace

std::string ParameterSpec::accepted() const {
  switch (kind) {
    case ParameterKind::boolean:
      return "true or false";
    case ParameterKind::choice:
      return "one of " + join(choices);
    case ParameterKind::text:
      return text_accepted;
    default:
      return range_text(*this);
  }
}

std::string ParameterSpec::default_text() const {
  switch (kind) {
    case ParameterKind::boolean:
      return default_value != 0.0 ? "true" : "false";
    case ParameterKind::choice:
      return choices.at(static_cast<std::size_t>(default_value));
    case ParameterKind::integer:
      return fmt::format("{}", static_cast<long>(default_value));
    case ParameterKind::text:
      return default_string;
    default:
      return fmt::format("{:g}", default_value);
  }
}

Parameters::Parameters(std::vector<ParameterSpec> specs) : specs_(std::move(specs)) {
  for (const auto& s : specs_) {
    values_[s.name] = s.default_value;
    if (s.kind == ParameterKind::text) strings_[s.name] = s.default_string;
  }
}

const ParameterSpec& Parameters::spec(const std::string& name) const {
  for (const auto& s : specs_)
    if (s.name == name) return s;
  std::vector<std::string> names;
  for (const auto& s : specs_) names.push_back(s.name);
  throw InvalidParameter(fmt::format("unknown parameter '{}'; accepted: {}", name,
                                     names.empty() ? "none" : join(names)));
}

void Parameters::set(const std::string& name, const std::string& text) {
  const ParameterSpec& s = spec(name);
  auto reject = [&]() {
    return InvalidParameter(
        fmt::format("parameter {}: invalid value '{}'; accepted: {}", name, text, s.accepted()));
  };
  switch (s.kind) {
    case ParameterKind::boolean:
      if (text == "true" || text == "1" || text == "yes" || text == "on") {
        values_[name] = 1.0;
      } else if (text == "false" || text == "0" || text == "no" || text == "off") {
        values_[name] = 0.0;
      } else {
        throw reject();
      }
      return;
    case ParameterKind::choice:
      for (std::size_t i = 0; i < s.choices.size(); ++i) {
        if (s.choices[i] == text) {
          values_[name] = static_cast<double>(i);
          return;
        }
      }
      throw reject();
    case ParameterKind::text:
      strings_[name] = text;
      return;
    case ParameterKind::integer: {
      long v = 0;
      const char* end = text.data() + text.size();
      auto [ptr, ec] = std::from_chars(text.data(), end, v);
      if (ec != std::errc() || ptr != end || !in_range(s, static_cast<double>(v))) throw reject();
      values_[name] = static_cast<double>(v);
      return;
    }
    case ParameterKind::real: {
      double v = 0.0;
      const char* end = text.data() + text.size();
      auto [ptr, ec] = std::from_chars(text.data(), end, v);
      if (ec != std::errc() || ptr != end || !in_range(s, v)) throw reject();
      values_[name] = v;
      return;
    }
  }
}

void Parameters::set_value(const std::string& name, double value) {
  const ParameterSpec& s = spec(name);
  const bool ok = s.kind == ParameterKind::text ? false
                  : s.kind == ParameterKind::choice
                      ? value >= 0 && value < static_cast<double>(s.choices.size())
                  : s.kind == ParameterKind::boolean ? (value == 0.0 || value == 1.0)
                                                     : in_range(s, value);
  if (!ok || (s.kind == ParameterKind::integer && value != std::floor(value)))
    throw InvalidParameter(
        fmt::format("parameter {}: invalid value {:g}; accepted: {}", name, value, s.accepted()));
  values_[name] = value;
}

double Parameters::real(const std::string& name) const {
  spec(name);
  return values_.at(name);
}

long Parameters::integer(const std::string& name) const {
  return static_cast<long>(real(name));
}

bool Parameters::flag(const std::string& name) const {
  return real(name) != 0.0;
}

const std::string& Parameters::choice(const std::string& name) const {
  return spec(name).choices.at(static_cast<std::size_t>(real(name)));
}

const std::string& Parameters::string(const std::string& name) const {
  spec(name);
  return strings_.at(name);
}

std::string Parameters::text(const std::string& name) const {
  const ParameterSpec& s = spec(name);
  const double v = values_.at(name);
  switch (s.kind) {
    case ParameterKind::boolean:
      return v != 0.0 ? "true" : "false";
    case ParameterKind::choice:
      return s.choices.at(static_cast<std::size_t>(v));
    case ParameterKind::integer:
      return fmt::format("{}", static_cast<long>(v));
    case ParameterKind::text:
      return strings_.at(name);
    default:
      return fmt::format("{}", v);
  }
}

std::pair<std::string, std::string> split_assignment(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw InvalidParameter(fmt::format("invalid assignment '{}'; accepted: name=value", text));
  return {text.substr(0, eq), text.substr(eq + 1)};
}

}  // namespace odestudy

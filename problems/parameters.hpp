// Named, validated parameters for problems and integrator options.
//
// Every problem and every integrator declares its parameters as a list of ParameterSpec
// (name, kind, default, accepted range, help). Values arrive as text ("--set ks=100") and are
// validated against the spec; a rejection names the value and what would be accepted.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace odestudy {

enum class ParameterKind { real, integer, boolean, choice, text };

struct ParameterSpec {
  std::string name;
  ParameterKind kind = ParameterKind::real;
  double default_value = 0.0;  // for choice: index into choices; boolean: 0 or 1
  double lower = -1e300;       // accepted range (real and integer)
  double upper = 1e300;
  bool lower_open = false;  // true: the value must be strictly greater than lower
  std::vector<std::string> choices;
  std::string default_string;  // for text: the default, and what the text must be
  std::string text_accepted;
  std::string help;

  static ParameterSpec real(std::string name, double def, double lower, double upper,
                            bool lower_open, std::string help);
  static ParameterSpec positive(std::string name, double def, std::string help);
  static ParameterSpec non_negative(std::string name, double def, std::string help);
  static ParameterSpec integer(std::string name, long def, long lower, long upper,
                               std::string help);
  static ParameterSpec flag(std::string name, bool def, std::string help);
  static ParameterSpec choice(std::string name, std::vector<std::string> choices, std::size_t def,
                              std::string help);
  // Free text such as a file name; `accepted` says what the text must be.
  static ParameterSpec text(std::string name, std::string def, std::string accepted,
                            std::string help);

  // What the spec accepts, in words: "a real number > 0", "one of absolute, strain".
  std::string accepted() const;
  // The default as text, as it would be typed on the command line.
  std::string default_text() const;
};

// Thrown at setup for a value the spec rejects; what() is one line for the user.
class InvalidParameter : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A complete, validated set of values: every spec has a value (its default unless set).
class Parameters {
 public:
  Parameters() = default;
  explicit Parameters(std::vector<ParameterSpec> specs);

  // Parses and validates text for the named parameter; throws InvalidParameter.
  void set(const std::string& name, const std::string& text);
  void set_value(const std::string& name, double value);  // validated too

  double real(const std::string& name) const;
  long integer(const std::string& name) const;
  bool flag(const std::string& name) const;
  const std::string& choice(const std::string& name) const;
  const std::string& string(const std::string& name) const;  // a text parameter's value
  std::string text(const std::string& name) const;           // the value as typed

  bool has(const std::string& name) const { return values_.count(name) != 0; }
  const std::vector<ParameterSpec>& specs() const { return specs_; }

 private:
  const ParameterSpec& spec(const std::string& name) const;
  std::vector<ParameterSpec> specs_;
  std::map<std::string, double> values_;
  std::map<std::string, std::string> strings_;  // the values of text parameters
};

// Parses "name=value" into its two halves; throws InvalidParameter on a malformed pair.
std::pair<std::string, std::string> split_assignment(const std::string& text);

}  // namespace odestudy

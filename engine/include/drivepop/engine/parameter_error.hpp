#pragma once
// A parameter of the engine's structs that its validation refuses: which field of which struct,
// the value and the rule, in the engine's own words (no configuration key). A caller that knows
// where the field came from (analysis's configuration) names it in its own terms from these.

#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace drivepop::engine {

// The validated fields of Environment (GustSpec, MakeWorkSpec, DriftSpec) and SimulationOptions.
enum class Field {
  kGustMs,
  kGustCornerRadPerS,
  kGustDamping,
  kGustStepDeg,
  kGustStepTimeS,
  kGustSineAmplitudeDeg,
  kGustSineFreqRadPerS,
  kGustEntry,
  kMakeWorkLowRadPerS,
  kMakeWorkHighRadPerS,
  kDriftCornerRadPerS,
  kAnticipationGain,
  kAnticipationPreviewS,
  kDtS,
  kWarmupS,
  kDurationS,
  kDivergenceBoundFt,
  kLaneMarginFt,
  kLaneWidthFt,
  kVehicleWidthFt,
  kReversalGapDeg,
  kReversalLowpassHz,
};
inline constexpr Field kFields[] = {Field::kGustMs,
                                    Field::kGustCornerRadPerS,
                                    Field::kGustDamping,
                                    Field::kGustStepDeg,
                                    Field::kGustStepTimeS,
                                    Field::kGustSineAmplitudeDeg,
                                    Field::kGustSineFreqRadPerS,
                                    Field::kGustEntry,
                                    Field::kMakeWorkLowRadPerS,
                                    Field::kMakeWorkHighRadPerS,
                                    Field::kDriftCornerRadPerS,
                                    Field::kAnticipationGain,
                                    Field::kAnticipationPreviewS,
                                    Field::kDtS,
                                    Field::kWarmupS,
                                    Field::kDurationS,
                                    Field::kDivergenceBoundFt,
                                    Field::kLaneMarginFt,
                                    Field::kLaneWidthFt,
                                    Field::kVehicleWidthFt,
                                    Field::kReversalGapDeg,
                                    Field::kReversalLowpassHz};

const char* struct_name(Field f);  // "GustSpec", "MakeWorkSpec", "DriftSpec", "SimulationOptions"
const char* member_name(Field f);  // "ms", "corner_rad_per_s", "lane_width_ft", ...

class ParameterError : public std::invalid_argument {
 public:
  using Value = std::variant<double, std::string>;  // a number, or a setting's name ("side_slip")
  enum class RuleKind {
    kCondition,    // a formula on the fields: "<field> = <value> violates ms >= 0"
    kRequirement,  // a sentence: "<field> = <value> violates: the gust filter's ..."
  };
  // `rule` is text in which "{0}", "{1}", ... stand for operands[0], operands[1], ...: fields that
  // a reader names in its own terms (rule(name)). what() is "<struct>::<member> = <value>
  // violates <rule>", the fields named by member_name.
  ParameterError(Field field, Value value, RuleKind kind, std::string rule,
                 std::vector<Field> operands = {});

  Field field() const { return field_; }
  const Value& value() const { return value_; }
  RuleKind kind() const { return kind_; }
  const std::vector<Field>& operands() const { return operands_; }
  // The value as the message writes it: a number as std::ostream does (6 significant digits), a
  // setting's name in double quotes.
  std::string value_text() const;
  // The rule with each operand named by `name` (default: member_name).
  std::string rule() const;
  std::string rule(const std::function<std::string(Field)>& name) const;

 private:
  Field field_;
  Value value_;
  RuleKind kind_;
  std::string rule_;
  std::vector<Field> operands_;
};

}  // namespace drivepop::engine

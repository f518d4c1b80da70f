// Configuration: defaults, round trip through to_toml, key access, refusals by key name.
#include "drivepop/analysis/config/config.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace drivepop::analysis;
namespace engine = drivepop::engine;

namespace {

// The one-line refusal parse_config gives for `text` (read as from file `source`), or
// "accepted".
std::string refusal(const std::string& text, const char* source) {
  try {
    parse_config(text, source);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

TEST(Config, DefaultsAreTheDesignDefaults) {
  const Config c = parse_config("", "empty.toml");
  EXPECT_EQ(c.seed, 1u);
  EXPECT_DOUBLE_EQ(c.simulation.dt_s, 0.01);
  EXPECT_DOUBLE_EQ(c.simulation.warmup_s, 50.0);
  EXPECT_DOUBLE_EQ(c.simulation.duration_s, 250.0);
  EXPECT_DOUBLE_EQ(c.vehicle.speed_ft_per_s, 80.67);
  EXPECT_DOUBLE_EQ(c.environment.make_work.low_rad_per_s, 1.0);
  EXPECT_DOUBLE_EQ(c.environment.make_work.high_rad_per_s, 2.5);
  EXPECT_DOUBLE_EQ(c.environment.drift.corner_rad_per_s, 0.1);
  EXPECT_DOUBLE_EQ(c.simulation.lane_margin_ft, 3.0);
  EXPECT_EQ(c.simulation.precision, drivepop::engine::Precision::kFloat);  // studies: float
  EXPECT_EQ(drivepop::engine::SimulationOptions{}.precision,
            drivepop::engine::Precision::kDouble);  // the engine's own default stays double
  EXPECT_EQ(c.population.n, 1000);
}

// simulation.precision reaches engine::SimulationOptions, is written by to_toml (so a resumed or
// re-run study keeps it) and refuses anything but its two values.
TEST(Config, PrecisionIsAChoiceThatRoundTrips) {
  const Config a = parse_config("[simulation]\nprecision = \"double\"\n", "a.toml");
  EXPECT_EQ(a.simulation.precision, drivepop::engine::Precision::kDouble);
  EXPECT_NE(to_toml(a).find("precision = \"double\""), std::string::npos);
  const Config b = parse_config(to_toml(a), "b.toml");
  EXPECT_EQ(b.simulation.precision, drivepop::engine::Precision::kDouble);
  EXPECT_EQ(to_toml(a), to_toml(b));
  const Config d = parse_config(to_toml(Config{}), "d.toml");
  EXPECT_EQ(d.simulation.precision, drivepop::engine::Precision::kFloat);
  try {
    parse_config("[simulation]\nprecision = \"half\"\n", "x.toml");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "x.toml:2: simulation.precision = \"half\" violates one of \"double\" \"float\"");
  }
  EXPECT_THROW(parse_config("[simulation]\nprecision = 32\n", "x.toml"), std::invalid_argument);
}

TEST(Config, RoundTripsThroughToml) {
  const Config a = parse_config(R"(seed = 77
[simulation]
dt_s = 0.02
replicates = 3
[vehicle]
model = "bicycle"
cornering_rear_n_per_rad = 123456.5
[gust]
kind = "sine"
sine_amplitude_deg = 0.25
[[sweep.axis]]
parameter = "vehicle.speed_ft_per_s"
start = 60.0
stop = 100.0
count = 5
)",
                                "a.toml");
  ASSERT_EQ(a.sweep_axes.size(), 1u);
  EXPECT_EQ(a.sweep_axes[0].values, (std::vector<double>{60, 70, 80, 90, 100}));
  const Config b = parse_config(to_toml(a), "b.toml");
  EXPECT_EQ(to_toml(a), to_toml(b));
  EXPECT_EQ(b.seed, 77u);
  EXPECT_EQ(b.replicates, 3);
  EXPECT_EQ(b.vehicle.model, VehicleModel::kBicycle);
  EXPECT_DOUBLE_EQ(b.vehicle.bicycle.cornering_rear_n_per_rad, 123456.5);
  EXPECT_EQ(b.environment.gust.kind, drivepop::engine::GustKind::kSine);
  for (const Param p : params()) EXPECT_EQ(p.get(a), p.get(b)) << p.key();
}

// The configuration fuzzer's round-trip finding: to_toml wrote strings between quotes without
// escaping, so a file name with a backslash, a quote or a control character read back as another
// name (or not at all). Every string must come back as it went in.
TEST(Config, StringsWithEscapesRoundTrip) {
  const std::string names[] = {R"(a\b)",    "a\"b",     "tab\there",
                               "new\nline", "bell\x07", "caf\xc3\xa9 \xe2\x82\xac",
                               "del\x7f",   "'single'"};
  for (const std::string& name : names) {
    Config a;
    a.population.source = PopulationSource::kFile;
    a.population.file = name;
    const Config b = parse_config(to_toml(a), "b.toml");
    EXPECT_EQ(b.population.file, name);
    EXPECT_EQ(to_toml(a), to_toml(b));
  }
}

// A negative zero is a legal value (warmup_s >= 0 holds for it) and must come back with its
// sign: written as "-0" it read back as the integer 0 (a configuration fuzzer finding).
TEST(Config, NegativeZeroRoundTrips) {
  const Config a = parse_config("[simulation]\nwarmup_s = -0.0\n", "a.toml");
  ASSERT_TRUE(std::signbit(a.simulation.warmup_s));
  const Config b = parse_config(to_toml(a), "b.toml");
  EXPECT_TRUE(std::signbit(b.simulation.warmup_s));
  EXPECT_EQ(to_toml(a), to_toml(b));
}

TEST(Config, NumericKeysAreSettableByName) {
  Config c;
  resolve_param("vehicle.speed_ft_per_s").set(c, 100.0);
  resolve_param("gust.ms_deg2").set(c, 0.5);
  EXPECT_DOUBLE_EQ(c.vehicle.speed_ft_per_s, 100.0);
  EXPECT_DOUBLE_EQ(c.environment.gust.ms, 0.5);
  EXPECT_EQ(numeric_key_units("vehicle.speed_ft_per_s"), "ft/s");
  EXPECT_THROW((void)resolve_param("vehicle.speed"), std::invalid_argument);
}

TEST(Config, AHandleIsItsKeysPlaceInTheRegistry) {
  const Param p = resolve_param("vehicle.gain_scale");
  EXPECT_EQ(p.key(), "vehicle.gain_scale");
  EXPECT_EQ(p.section(), "vehicle");
  EXPECT_EQ(p.name(), "gain_scale");
  EXPECT_EQ(p.units(), "1");
  EXPECT_EQ(p, *find_param("vehicle.gain_scale"));
  EXPECT_NE(p, resolve_param("vehicle.k1"));
  const std::vector<std::string> keys = numeric_keys();
  const std::vector<Param> all = params();
  ASSERT_EQ(all.size(), keys.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].index(), i);
    EXPECT_EQ(all[i].key(), keys[i]);
  }
  EXPECT_FALSE(find_param("gust.kind"));  // a setting, not a number
  try {
    (void)resolve_param("vehicle.speed");
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown numeric key 'vehicle.speed'");
  }
  EXPECT_FALSE(Param());
  EXPECT_THROW((void)Param().key(), std::logic_error);
}

TEST(Config, RefusesByKeyName) {
  const auto msg = [](const std::string& text) { return refusal(text, "x.toml"); };
  // An unknown key names the keys its table allows (the top level: its key and sections).
  EXPECT_EQ(
      msg("[lane]\nmargin = 3\n"),
      "x.toml:2: lane.margin: unknown key (allowed here: margin_ft, width_ft, vehicle_width_ft)");
  EXPECT_EQ(msg("[weather]\nrain = 1\n"),
            "x.toml:1: weather: unknown key (allowed here: seed, simulation, vehicle, gust, "
            "make_work, reference_drift, anticipation, lane, measures, course, population, sweep, "
            "sensitivity)");
  EXPECT_EQ(msg("colour = 1\n"),
            "x.toml:1: colour: unknown key (allowed here: seed, simulation, vehicle, gust, "
            "make_work, reference_drift, anticipation, lane, measures, course, population, sweep, "
            "sensitivity)");
  EXPECT_EQ(
      msg("[lane.sub]\nx = 1\n"),
      "x.toml:1: lane.sub: unknown key (allowed here: margin_ft, width_ft, vehicle_width_ft)");
  EXPECT_EQ(msg("[[sweep.axis]]\nparameter = \"vehicle.a\"\nvalues = [1]\nstep = 1\n"),
            "x.toml:4: sweep.axis.step: unknown key (allowed here: parameter, values, start, "
            "stop, count)");
  EXPECT_EQ(msg("seed = -1\n"), "x.toml:1: seed = -1 violates seed >= 0");
  EXPECT_EQ(msg("[simulation]\nreplicates = 1.5\n"),
            "x.toml:2: simulation.replicates = 1.5 violates type integer");
  EXPECT_EQ(msg("[[sweep.axis]]\nparameter = \"vehicle.colour\"\nvalues = [1]\n"),
            "x.toml:2: sweep.axis.parameter = \"vehicle.colour\" violates: a numeric "
            "configuration key or course.kind");
  EXPECT_EQ(msg("[simulation]\ntau = 0.5\n"),
            "x.toml:2: simulation.tau: unknown key (allowed here: dt_s, warmup_s, duration_s, "
            "divergence_bound_ft, replicates, allow_coarse_dt, precision)");
}

// Every engine field maps to the key that sets it: a NaN set through that key's handle is
// refused by the engine as that field (so the registry's tag and the key's member agree), the
// mean square's key follows gust.entry, and the refusal reads in the keys' own names.
TEST(Config, EngineFieldsMapToTheirKeys) {
  const double nan = std::nan("");
  for (const engine::Field f : engine::kFields) {
    if (f == engine::Field::kGustEntry) continue;
    Config c;
    const std::string key(field_key(c, f));
    resolve_param(key).set(c, nan);
    try {
      engine::validate(c.simulation);
      engine::validate(c.environment);
      ADD_FAILURE() << key << " = nan accepted";
    } catch (const engine::ParameterError& e) {
      EXPECT_EQ(e.field(), f) << key;
      EXPECT_EQ(parameter_message(c, e), key + " = nan violates finite value");
    }
  }
  Config c;
  EXPECT_EQ(field_key(c, engine::Field::kGustEntry), "gust.entry");
  EXPECT_EQ(field_key(c, engine::Field::kGustMs), "gust.ms_deg2");
  c.environment.gust.entry = engine::GustEntry::kLateralForce;
  EXPECT_EQ(field_key(c, engine::Field::kGustMs), "gust.ms_ft2_per_s4");
  c.environment.gust.entry = engine::GustEntry::kSideSlip;
  EXPECT_EQ(field_key(c, engine::Field::kGustMs), "gust.ms_ft2_per_s2");
  EXPECT_EQ(gust_ms_key(engine::GustEntry::kSteering), "gust.ms_deg2");
  const auto msg = [](const std::string& text) { return refusal(text, "x.toml"); };
  EXPECT_EQ(msg("[gust]\nentry = \"side_slip\"\nms_ft2_per_s2 = -1\n"),
            "x.toml:3: gust.ms_ft2_per_s2 = -1 violates ms_ft2_per_s2 >= 0");
  EXPECT_EQ(msg("[simulation]\nduration_s = 1e9\n"),
            "x.toml:2: simulation.duration_s = 1e+09 violates (warmup_s + duration_s) / dt_s < "
            "1e10 steps");
  EXPECT_EQ(msg("[reference_drift]\ncorner_rad_per_s = 0\n"),
            "x.toml:2: reference_drift.corner_rad_per_s = 0 violates corner_rad_per_s > 0");
  EXPECT_EQ(msg("[lane]\nwidth_ft = inf\n"), "x.toml:2: lane.width_ft = inf violates finite value");
}

// Every vehicle key of every model: a NaN set through its handle is refused by make_vehicle as
// a KeyViolation carrying that key (the model struct's member and the key agree), and
// validate() names the key's origin from it, an option as well as a file's line, with no
// reading of the message.
TEST(Config, VehicleRefusalsCarryTheirKey) {
  const double nan = std::nan("");
  for (const VehicleModel m :
       {VehicleModel::kCarson, VehicleModel::kBicycle, VehicleModel::kDoubleIntegrator})
    for (const Param p : vehicle_params(m)) {
      Config c;
      c.vehicle.model = m;
      p.set(c, nan);
      try {
        (void)make_vehicle(c.vehicle);
        ADD_FAILURE() << p.key() << " = nan accepted";
      } catch (const KeyViolation& e) {
        EXPECT_EQ(e.key(), p.key());
        EXPECT_EQ(std::string(e.what()), std::string(p.key()) + " = nan violates finite value");
      }
    }
  // Every checked field of the models' structs is set by one key, the member's name in
  // [vehicle].
  for (const engine::VehicleField f : engine::kVehicleFields)
    EXPECT_EQ(vehicle_field_key(f), std::string("vehicle.") + engine::member_name(f));
  Config c;
  c.vehicle.carson.gain_scale = -0.1;
  c.origin["vehicle.gain_scale"] = "--gain-scale";
  c.source = "c.toml";
  EXPECT_THROW(
      {
        try {
          validate(c);
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(), "--gain-scale: vehicle.gain_scale = -0.1 violates gain_scale > 0");
          throw;
        }
      },
      std::invalid_argument);
  // The overflowing product is told by the parameter farthest from its default.
  c.vehicle.carson.gain_scale = 1e308;
  c.origin.clear();
  try {
    validate(c);
    ADD_FAILURE() << "gain_scale = 1e308 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("c.toml: vehicle.gain_scale = 1e+308 violates: the "
                                          "carson model's matrices finite",
                                          0),
              0u)
        << e.what();
  }
}

// A refusal about no line of the file but a key (population.file, a zipped axis) is located by
// its key.
TEST(Config, KeyRefusalsAreLocatedByTheirKey) {
  const auto msg = [](const std::string& text) { return refusal(text, "x.toml"); };
  EXPECT_EQ(msg("[population]\nsource = \"file\"\nfile = \"\"\n"),
            "x.toml:3: population.file = \"\" violates: required when source = \"file\"");
  EXPECT_EQ(msg("[sweep]\ncombine = \"zip\"\n[[sweep.axis]]\nparameter = \"vehicle.c\"\n"
                "values = [4.0, 5.0]\n[[sweep.axis]]\nparameter = \"vehicle.b\"\nvalues = [1.0]\n"),
            "x.toml:6: sweep.axis 'vehicle.b' violates: zipped axes need equal lengths (1 values, "
            "the first axis has 2)");
  Config c;
  const KeyViolation e("vehicle.c", "sweep.axis 'vehicle.c' violates: no values");
  c.origin["vehicle.c"] = "s.toml:9";
  EXPECT_EQ(located(c, e), "s.toml:9: sweep.axis 'vehicle.c' violates: no values");
}

// The lane and car of TLC and departures, and the reversal pre-filter: US lane and car by
// default (free play (12 - 6) / 2 = 3 ft, today's lane.margin_ft), round trip, refusals.
TEST(Config, LaneWidthsAndReversalFilterKeys) {
  const Config d = parse_config("", "empty.toml");
  EXPECT_DOUBLE_EQ(d.simulation.lane_width_ft, 12.0);
  EXPECT_DOUBLE_EQ(d.simulation.vehicle_width_ft, 6.0);
  EXPECT_DOUBLE_EQ(d.simulation.reversal_lowpass_hz, 0.6);
  EXPECT_DOUBLE_EQ(0.5 * (d.simulation.lane_width_ft - d.simulation.vehicle_width_ft),
                   d.simulation.lane_margin_ft);
  const Config a = parse_config(
      "[lane]\nwidth_ft = 11\nvehicle_width_ft = 6.5\n[measures]\nreversal_lowpass_hz = 2\n",
      "a.toml");
  EXPECT_DOUBLE_EQ(a.simulation.lane_width_ft, 11.0);
  EXPECT_DOUBLE_EQ(a.simulation.vehicle_width_ft, 6.5);
  EXPECT_DOUBLE_EQ(a.simulation.reversal_lowpass_hz, 2.0);
  EXPECT_EQ(to_toml(parse_config(to_toml(a), "b.toml")), to_toml(a));
  const auto msg = [](const std::string& text) { return refusal(text, "x.toml"); };
  EXPECT_NE(msg("[lane]\nvehicle_width_ft = 12\n")
                .find("lane.vehicle_width_ft = 12 violates 0 < vehicle_width_ft < width_ft"),
            std::string::npos)
      << msg("[lane]\nvehicle_width_ft = 12\n");
  EXPECT_NE(msg("[measures]\nreversal_lowpass_hz = 50\n")
                .find("measures.reversal_lowpass_hz = 50 violates"),
            std::string::npos)
      << msg("[measures]\nreversal_lowpass_hz = 50\n");
  EXPECT_EQ(
      msg("[lane]\nwidth = 12\n"),
      "x.toml:2: lane.width: unknown key (allowed here: margin_ft, width_ft, vehicle_width_ft)");
}

// [sensitivity]: parsed, written back only when given, round trip exact; each refusal is one
// line naming file:line, the key, the value and the rule.
TEST(Config, SensitivitySectionRoundTripsAndIsWrittenOnlyWhenGiven) {
  EXPECT_EQ(to_toml(Config{}).find("sensitivity"), std::string::npos);
  const Config a = parse_config(
      "[sensitivity]\noutputs = [\"sdlp\", \"lin_max_real\"]\ndrivers = [\"k_y\", \"y0\"]\n"
      "permutations = 7\nreplicates = 3\ntarget_width = 0.1\nmax_runs = 5000\n"
      "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 60\nhigh = 100.5\n",
      "s.toml");
  EXPECT_TRUE(a.sensitivity.given);
  EXPECT_EQ(a.sensitivity.outputs, (std::vector<std::string>{"sdlp", "lin_max_real"}));
  EXPECT_EQ(a.sensitivity.drivers, (std::vector<std::string>{"k_y", "y0"}));
  EXPECT_EQ(a.sensitivity.permutations, 7);
  EXPECT_EQ(a.sensitivity.replicates, 3);
  EXPECT_DOUBLE_EQ(a.sensitivity.target_width, 0.1);
  ASSERT_EQ(a.sensitivity.inputs.size(), 1u);
  EXPECT_EQ(a.sensitivity.inputs[0].parameter.key(), "vehicle.speed_ft_per_s");
  EXPECT_DOUBLE_EQ(a.sensitivity.inputs[0].high, 100.5);
  EXPECT_EQ(a.sensitivity.inputs[0].origin, "s.toml:8");
  const Config b = parse_config(to_toml(a), "b.toml");
  EXPECT_EQ(to_toml(a), to_toml(b));
  EXPECT_EQ(b.sensitivity.inputs.size(), 1u);
  EXPECT_EQ(b.sensitivity.max_runs, 5000);
  // An empty section is given: all its defaults are written and read back.
  const Config e = parse_config("[sensitivity]\n", "e.toml");
  EXPECT_TRUE(e.sensitivity.given);
  EXPECT_EQ(to_toml(parse_config(to_toml(e), "e2.toml")), to_toml(e));
}

TEST(Config, SensitivityRefusalsNameLineKeyValueAndRule) {
  const auto message = [](const std::string& text) { return refusal(text, "bad.toml"); };
  EXPECT_EQ(message("[sensitivity]\noutputs = [\"sdlp\", \"sdlp_ft\"]\n"),
            "bad.toml:2: sensitivity.outputs = \"sdlp_ft\" violates one of \"sdlp\" "
            "\"lane_exceed_frac\" \"ms_steer\" \"ms_lat\" \"ms_yaw\" \"ms_delta_l\" "
            "\"max_abs_lat\" \"srr\" \"srr_unfiltered\" \"tlc_p50\" \"tlc_p05\" "
            "\"tlc_below_1s_frac\" \"lane_departures\" \"lane_departure_mean_s\" "
            "\"lin_max_real\" \"phase_margin_deg\" \"gain_margin_db\" \"delay_margin_s\"");
  EXPECT_EQ(message("[sensitivity]\ndrivers = [\"k_y\", \"k_y\"]\n"),
            "bad.toml:2: sensitivity.drivers = \"k_y\" violates: each name at most once");
  EXPECT_EQ(message("[sensitivity]\npermutations = 1\n"),
            "bad.toml:2: sensitivity.permutations = 1 violates sensitivity.permutations >= 2");
  EXPECT_EQ(message("[sensitivity]\ntarget_width = -0.5\n"),
            "bad.toml:2: sensitivity.target_width = -0.5 violates > 0");
  EXPECT_EQ(message("[sensitivity]\nwidth = 1\n"),
            "bad.toml:2: sensitivity.width: unknown key (allowed here: outputs, drivers, "
            "permutations, outer, inner, variance_samples, sobol_samples, replicates, "
            "target_width, max_runs, bootstrap, input)");
  EXPECT_EQ(message("[[sensitivity.input]]\nparameter = \"simulation.dt_s\"\nlow = 0\nhigh = 1\n"),
            "bad.toml:2: sensitivity.input.parameter = \"simulation.dt_s\" violates: a numeric "
            "vehicle.* or gust.* configuration key");
  EXPECT_EQ(message("[[sensitivity.input]]\nparameter = \"vehicle.a\"\nlow = 2\nhigh = 1\n"),
            "bad.toml:1: sensitivity.input 'vehicle.a' low = 2, high = 1 violates low < high");
  EXPECT_EQ(message("[[sensitivity.input]]\nparameter = \"vehicle.mass_kg\"\nlow = 1\nhigh = 2\n"),
            "bad.toml:1: sensitivity.input 'vehicle.mass_kg' violates: not a parameter of "
            "vehicle.model = \"carson\"");
  const std::string range = message(
      "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = -10\n"
      "high = 100\n");
  EXPECT_EQ(range.rfind("bad.toml:1: sensitivity.input 'vehicle.speed_ft_per_s' range [-10, 100] "
                        "violates: at -10: ",
                        0),
            0u)
      << range;
  EXPECT_EQ(range.find('\n'), std::string::npos);
}

// The gust's spectrum and entry: the mean square is read from the key of the entry's unit and
// written back under it, with the damping only where the spectrum has one.
TEST(Config, GustSpectrumAndEntryRoundTripUnderTheEntrysKey) {
  const Config a = parse_config(
      "[gust]\nspectrum = \"band_pass\"\nentry = \"side_slip\"\nms_ft2_per_s2 = 0.04\n"
      "corner_rad_per_s = 1.2\ndamping = 0.3\n",
      "a.toml");
  EXPECT_EQ(a.environment.gust.spectrum, drivepop::engine::GustSpectrum::kBandPass);
  EXPECT_EQ(a.environment.gust.entry, drivepop::engine::GustEntry::kSideSlip);
  EXPECT_DOUBLE_EQ(a.environment.gust.ms, 0.04);
  EXPECT_DOUBLE_EQ(a.environment.gust.damping, 0.3);
  const std::string t = to_toml(a);
  EXPECT_NE(t.find("ms_ft2_per_s2 = 0.04"), std::string::npos) << t;
  EXPECT_EQ(t.find("ms_deg2"), std::string::npos) << t;
  EXPECT_NE(t.find("entry = \"side_slip\""), std::string::npos) << t;
  const Config b = parse_config(t, "b.toml");
  EXPECT_EQ(to_toml(b), t);
  // The default gust (band-pass at the steering) writes its damping and the steering's mean
  // square, not another entry's; a first-order gust writes no damping.
  const std::string d = to_toml(Config{});
  EXPECT_NE(d.find("damping = "), std::string::npos) << d;
  EXPECT_NE(d.find("spectrum = \"band_pass\""), std::string::npos) << d;
  EXPECT_NE(d.find("ms_deg2 = "), std::string::npos) << d;
  EXPECT_EQ(d.find("ms_ft2"), std::string::npos) << d;
  Config f;
  f.environment.gust.spectrum = drivepop::engine::GustSpectrum::kFirstOrder;
  EXPECT_EQ(to_toml(f).find("damping"), std::string::npos) << to_toml(f);
}

// Warnings (one line each, the run goes on): keys left in place from another population source,
// and a gust sized without its spectrum (whose default changed from first_order to band_pass).
TEST(Config, WarningsNameTheKeyAndTheReason) {
  const Config a = parse_config("[gust]\ncorner_rad_per_s = 30.0\nms_deg2 = 2.59\n", "a.toml");
  const auto wa = config_warnings(a);
  ASSERT_EQ(wa.size(), 1u);
  EXPECT_EQ(wa[0].rfind("a.toml:2: warning: gust.corner_rad_per_s is set without gust.spectrum", 0),
            0u)
      << wa[0];
  EXPECT_NE(wa[0].find("\"band_pass\""), std::string::npos) << wa[0];
  const Config b = parse_config(
      "[gust]\nspectrum = \"first_order\"\ncorner_rad_per_s = 30.0\nms_deg2 = 2.59\n", "b.toml");
  EXPECT_TRUE(config_warnings(b).empty());
  EXPECT_TRUE(config_warnings(parse_config("[gust]\nkind = \"none\"\n", "c.toml")).empty());
  EXPECT_TRUE(config_warnings(Config{}).empty());
  // The configuration a results file stores names the spectrum: it parses back without warning.
  EXPECT_TRUE(config_warnings(parse_config(to_toml(a), "d.toml")).empty());
}

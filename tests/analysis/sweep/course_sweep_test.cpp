// A sweep on a course (ISO 3888-1): /runs holds the measures per segment along the scale of the
// segments' names and the gates; every cell's are those of a plain simulation of that driver on
// that variant; the file does not depend on the thread count or the block size, and a sweep
// interrupted and resumed writes the same bits as one that was not (datasets compared whole).
#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <unistd.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/sweep/simulate.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

namespace fs = std::filesystem;
using namespace drivepop;

namespace {

std::string course_sweep_path(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_course_sweep_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p.string();
}

// ISO 3888-1 (about 410 ft) at two speeds, 10 drivers, 2 replicates, 8 s after 2 s.
analysis::Config course_study() {
  analysis::Config c;
  c.seed = 9;
  c.simulation.warmup_s = 2.0;
  c.simulation.duration_s = 8.0;
  c.replicates = 2;
  c.population.n = 10;
  c.course.kind = analysis::CourseKind::kIso3888_1;
  c.course.iso_offset_ft = 4.0;
  c.sweep_axes = {{analysis::resolve_param("vehicle.speed_ft_per_s"), {60.0, 80.67}}};
  return c;
}

// Every per-segment and gate dataset of /runs and /summary, whole, as bits.
std::vector<std::vector<std::uint64_t>> course_datasets(const std::string& path) {
  const analysis::h5::File f = analysis::h5::File::open(path);
  const analysis::h5::Group root = f.root();
  std::vector<std::vector<std::uint64_t>> out;
  const auto add = [&](const analysis::h5::Group& g, const std::string& name) {
    std::vector<std::uint64_t> bits;
    for (double x : g.read<double>(name).data) bits.push_back(std::bit_cast<std::uint64_t>(x));
    out.push_back(std::move(bits));
  };
  const analysis::h5::Group runs = root.open_group("runs"), summary = root.open_group("summary");
  for (const auto& m : engine::kSegmentMeasureFields) add(runs, std::string(m.name));
  for (const auto& m : engine::kGateMeasureFields) add(runs, std::string(m.name));
  for (const auto& m : engine::kSegmentMeasureFields) add(summary, std::string(m.name) + "_p50");
  add(summary, "segment_sdlp_p95");
  add(summary, "all_gates_passed_frac");
  return out;
}

}  // namespace

TEST(CourseSweep, SegmentsAndGatesAreWrittenAsASimulationGivesThem) {
  const analysis::Config cfg = course_study();
  const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
  const std::string p = course_sweep_path("course.h5");
  const analysis::SweepReport rep = analysis::run_sweep(cfg, drivers, p);
  ASSERT_TRUE(rep.complete);
  const analysis::h5::File f = analysis::h5::File::open(p);
  const analysis::h5::Group runs = f.root().open_group("runs");
  const std::vector<std::string> names = runs.read_strings("segment");
  const std::vector<std::string> course =
      f.root().open_group("course").read_strings("segment_name");
  EXPECT_EQ(names, course);
  const std::size_t G = names.size(), R = 2, N = drivers.size();
  ASSERT_EQ(runs.open_dataset("segment_sdlp").dims(), (std::vector<hsize_t>{2, N, R, G}));
  std::size_t hit = 0;
  for (std::size_t v = 0; v < 2; ++v) {
    const analysis::SimulationOutput s = analysis::simulate_drivers(
        analysis::study::apply(cfg, rep.variant_list[v]), drivers, false, v);
    ASSERT_EQ(s.segments.size(), N * R * G);
    for (const auto& m : engine::kSegmentMeasureFields) {
      const std::vector<double> x = runs.read<double>(m.name).data;
      for (std::size_t i = 0; i < N * R * G; ++i)
        EXPECT_EQ(std::bit_cast<std::uint64_t>(x[v * N * R * G + i]),
                  std::bit_cast<std::uint64_t>(s.segments[i].*m.member))
            << m.name << " variant " << v << " cell " << i / G << " segment " << i % G;
    }
    const std::vector<double> cones = runs.read<double>("cones_hit").data;
    for (std::size_t i = 0; i < N * R; ++i) {
      EXPECT_EQ(cones[v * N * R + i], s.gates[i].cones_hit);
      hit += cones[v * N * R + i] > 0;
    }
  }
  EXPECT_GT(hit, 0u);
  fs::remove_all(fs::path(p).parent_path());
}

TEST(CourseSweep, ThreadsBlocksAndResumeWriteTheSameBits) {
  const analysis::Config cfg = course_study();
  const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
  const std::string ref_path = course_sweep_path("reference.h5");
  analysis::SweepOptions o;
  o.block_drivers = 3;
  {
    const tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    ASSERT_TRUE(analysis::run_sweep(cfg, drivers, ref_path, o).complete);
  }
  const auto ref = course_datasets(ref_path);
  const std::string p = course_sweep_path("other.h5");
  o.block_drivers = 4;
  ASSERT_TRUE(analysis::run_sweep(cfg, drivers, p, o).complete);
  EXPECT_TRUE(course_datasets(p) == ref) << "blocks of 4 on every thread";
  fs::remove(p);
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 2; };
  ASSERT_FALSE(analysis::run_sweep(cfg, drivers, p, o).complete);
  o.cancelled = nullptr;
  o.resume = true;
  ASSERT_TRUE(analysis::run_sweep(cfg, drivers, p, o).complete);
  EXPECT_TRUE(course_datasets(p) == ref) << "interrupted and resumed";
  fs::remove_all(fs::path(p).parent_path());
}

// The per-segment and gate datasets are the catalogue's (units, description, the segment scale on
// the fourth axis) and docs/guide/results-format.md lists them in the catalogue's order.
TEST(CourseSweep, SegmentColumnsAreTheCatalogueAndTheDocumentedOnes) {
  const analysis::Config cfg = course_study();
  const std::string p = course_sweep_path("columns.h5");
  ASSERT_TRUE(analysis::run_sweep(cfg, analysis::study::make_drivers(cfg), p).complete);
  const analysis::h5::File f = analysis::h5::File::open(p);
  const analysis::h5::Group runs = f.root().open_group("runs");
  std::vector<std::string> catalogue;
  const auto check = [&](const auto& table, std::size_t rank) {
    for (const auto& field : table) {
      catalogue.emplace_back(field.name);
      const analysis::h5::Dataset d = runs.open_dataset(field.name);
      EXPECT_EQ(d.units(), field.units) << field.name;
      EXPECT_EQ(d.string_attribute("description"), field.description) << field.name;
      ASSERT_EQ(d.dims().size(), rank) << field.name;
      EXPECT_EQ(d.dimension_names().back(), rank == 4 ? "segment" : "replicate") << field.name;
    }
  };
  check(engine::kSegmentMeasureFields, 4);
  check(engine::kGateMeasureFields, 3);
  std::ifstream doc(std::string(DRIVEPOP_SOURCE_DIR) + "/docs/guide/results-format.md");
  ASSERT_TRUE(doc);
  std::vector<std::string> documented;
  bool in_runs = false;  // the section "## `/runs` ..."
  for (std::string line; std::getline(doc, line);) {
    if (line.rfind("## ", 0) == 0) in_runs = line.find("`/runs`") != std::string::npos;
    for (const char* start : {"| `segment_", "| `cones_hit`", "| `all_gates_passed`"})
      if (in_runs && line.rfind(start, 0) == 0)
        documented.push_back(line.substr(3, line.find('`', 3) - 3));
  }
  EXPECT_EQ(documented, catalogue);
  fs::remove_all(fs::path(p).parent_path());
}

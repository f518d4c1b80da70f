// Progress reporting: the rate and ETA are done/elapsed and remaining/rate; a terminal gets one
// line redrawn in place (at most 10 times a second), a log gets a plain line every 10 % or 10 s.
#include "drivepop/analysis/sweep/progress.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <sstream>
#include <string>

using drivepop::analysis::format_duration;
using drivepop::analysis::ProgressReporter;

TEST(Progress, DurationsAreMinutesSecondsOrHours) {
  EXPECT_EQ(format_duration(0.0), "0:00");
  EXPECT_EQ(format_duration(59.4), "0:59");
  EXPECT_EQ(format_duration(61.0), "1:01");
  EXPECT_EQ(format_duration(3725.0), "1:02:05");
  EXPECT_EQ(format_duration(-1.0), "-:--");
  EXPECT_EQ(format_duration(std::numeric_limits<double>::infinity()), "-:--");
}

TEST(Progress, PlainLineHasCountPercentRateAndEta) {
  std::ostringstream os;
  const ProgressReporter p(os, false, 25000);
  // 11250 runs in 13.85 s: 812 runs/s; 13750 remaining at that rate: 16.9 s -> 0:17.
  EXPECT_EQ(p.line(11250, 13.85), "drivepop: 11250/25000 runs (45%), 812 runs/s, ETA 0:17");
  EXPECT_EQ(p.line(0, 0.0), "drivepop: 0/25000 runs (0%), 0 runs/s, ETA -:--");
}

TEST(Progress, TerminalBarIsRedrawnInPlace) {
  std::ostringstream os;
  ProgressReporter p(os, true, 100);
  EXPECT_EQ(p.line(50, 10.0).substr(0, 26), "[############............]");
  p.update(10, 1.0);
  p.update(20, 1.05);  // within 0.1 s of the last redraw: skipped
  p.update(30, 1.2);
  p.finish(100, 2.0);
  const std::string s = os.str();
  EXPECT_EQ(std::count(s.begin(), s.end(), '\r'), 3);
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 1);  // only the final line ends the bar
  EXPECT_NE(s.find("30/100"), std::string::npos);
  EXPECT_EQ(s.find("20/100"), std::string::npos);
  EXPECT_NE(s.find("100%"), std::string::npos);
}

TEST(Progress, LogGetsALineEveryTenPercentOrTenSeconds) {
  std::ostringstream os;
  ProgressReporter p(os, false, 1000);
  for (std::size_t done = 0; done <= 1000; done += 25)
    p.update(done, 0.01 * static_cast<double>(done));
  // 25 runs per 0.25 s: the 10 % steps come first (every 100 runs, 1 s); 10 lines.
  std::string s = os.str();
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 10) << s;
  EXPECT_EQ(s.find('\r'), std::string::npos);
  p.finish(1000, 10.0);  // the last state was printed already
  EXPECT_EQ(os.str(), s);

  std::ostringstream slow;
  ProgressReporter q(slow, false, 1000000);
  q.update(1, 1.0);
  q.update(2, 5.0);
  q.update(3, 12.0);  // 11 s after the first line
  s = slow.str();
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 2) << s;
}

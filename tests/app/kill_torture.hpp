#pragma once
// The kill torture of a sweep (docs/guide/distributed.md, "Crash consistency"): sessions of one
// sweep are started and SIGKILLed after delays chosen by the caller from what the kills so far
// left, each resuming the previous one, until the caller stops; a last session runs to the end.
// After every kill the files are checked: a ".part" opens and its HDF5 metadata are byte for byte
// those it had when first seen (apart from the superblock's open-for-writing flag); a file under
// the output name is complete. The caller compares the final file with an uninterrupted run.
//
// The sweep runs in the test-only drivepop (testing_seams.cpp) with the library's test seams set:
// a checkpoint after every block (DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK=1) and a sleep inside
// every write and flush (DRIVEPOP_TEST_IO_DELAY_US), so most kills land inside the write path.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/writer.hpp"

namespace drivepop::test {

struct TortureOutcome {
  int kills = 0;
  int before_any_file = 0;  // kills that left no file at all (a fresh start follows)
  int while_creating = 0;   // kills that left a .part.new
  int while_running = 0;    // a .part with blocks not done
  int while_finishing = 0;  // a .part with every block done, or its finishing copy
  int blocks_done_min = -1, blocks_done_max = -1;  // over the kills that left a .part
  int blocks = -1;                                 // of the plan, once a .part was seen
  int blocks_done_last = 0;                        // what the last kill left done
  bool all_done = false;  // the last kill left every block done (the finish was under way)
  int last_status = -1;   // exit status of the last session
};

// When to kill the next session: `after_s` seconds after its start, or after `file` appears
// (when not empty), or after `more_blocks` more blocks are marked done in the .part than at
// its start (when > 0 and a .part was seen: the flags are read as raw bytes, without HDF5);
// after_s < 0: no more kills, the next session runs to the end.
// all_blocks: after every block is marked done (at once if they are at the start).
struct KillAt {
  double after_s = -1;
  std::string file;
  int more_blocks = 0;
  bool all_blocks = false;
};
using NextKill = std::function<KillAt(const TortureOutcome&)>;

// Launches a session (resume: with --resume) in its own process group (setpgid in the child
// and in the parent, so that a kill right after the fork reaches it); returns its pid.
using Launch = std::function<pid_t(bool resume)>;

namespace torture_detail {

namespace fs = std::filesystem;
namespace h5 = drivepop::analysis::h5;
using Extent = std::pair<std::uint64_t, std::uint64_t>;

inline std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The raw-data extents of the datasets a sweep writes while it runs.
inline std::vector<Extent> written_extents(const h5::File& f) {
  const h5::Group root = f.root();
  std::vector<std::string> names = {"checkpoint/block_done", "checkpoint/block_counts",
                                    "checkpoint/block_fnv1a64"};
  if (root.is_group("adaptation"))
    names.insert(names.end(), {"adaptation/gain_factor", "adaptation/adapted"});
  for (const auto& n : root.open_group("runs").children())
    if (root.open_dataset("runs/" + n).dims().size() == 3) names.push_back("runs/" + n);
  std::vector<Extent> out;
  for (const auto& n : names) {
    const auto [offset, size] = root.open_dataset(n).raw_extent();
    out.emplace_back(offset, offset + size);
  }
  return out;
}

// Bytes outside the extents, with the two superblock fields HDF5 itself rewrites zeroed: the
// consistency flags (bytes 20-23 of a version 0 superblock: set while a writer has the file
// open) and, in the root group's symbol-table entry, the cache type (byte 72) with its scratch
// pad (80-95: the root group's B-tree and heap addresses, which never move), which HDF5 writes
// with or without the cached addresses depending on how the file was opened (parallel HDF5
// caches them; 1.10's serial close clears them). *bad is set if these bytes are neither "no
// cache, zeros" nor "cached, the addresses seen before" (kept in *cached).
inline std::string metadata_of(const std::string& path, const std::vector<Extent>& raw,
                               std::string* cached = nullptr, bool* bad = nullptr) {
  std::string b = bytes_of(path);
  for (const auto& [begin, end] : raw)
    for (std::uint64_t i = begin; i < end && i < b.size(); ++i) b[i] = '\0';
  if (b.size() < 96) return b;
  for (std::size_t i = 20; i < 24; ++i) b[i] = '\0';
  const std::string pad = b.substr(80, 16);
  if (b[72] == 1 && cached) {
    if (cached->empty()) *cached = pad;
    if (bad && pad != *cached) *bad = true;
  } else if (bad && (b[72] != 0 || pad != std::string(16, '\0'))) {
    *bad = true;
  }
  for (std::size_t i = 72; i < 96; ++i) b[i] = '\0';
  return b;
}

// The number of block_done flags set, read from the raw bytes [begin, end) of the file.
inline int flags_set(const std::string& path, const Extent& flags) {
  std::ifstream in(path, std::ios::binary);
  std::string b(flags.second - flags.first, '\0');
  in.seekg(static_cast<std::streamoff>(flags.first));
  in.read(b.data(), static_cast<std::streamsize>(b.size()));
  return static_cast<int>(std::count(b.begin(), b.end(), '\1'));
}

// Waits for pid until the kill moment (at.after_s from now, or from when at.file appears, or
// from when at.more_blocks more flags are set in `part`; at most two minutes); true (and
// *status) if it ended first.
inline bool wait_for(pid_t pid, const KillAt& at, int* status, const std::string& part,
                     const std::optional<Extent>& flags) {
  using clock = std::chrono::steady_clock;
  auto t0 = clock::now();
  const auto give_up = t0 + std::chrono::seconds(120);
  const bool by_blocks = (at.more_blocks > 0 || at.all_blocks) && flags;
  const int start = by_blocks ? flags_set(part, *flags) : 0;
  const int target =
      at.all_blocks ? static_cast<int>(flags->second - flags->first) : start + at.more_blocks;
  bool armed = at.file.empty() && !by_blocks;
  for (;;) {
    if (::waitpid(pid, status, WNOHANG) == pid) return true;
    const auto now = clock::now();
    if (!armed && !at.file.empty() && fs::exists(at.file)) armed = true, t0 = now;
    if (!armed && by_blocks && flags_set(part, *flags) >= target) armed = true, t0 = now;
    if (now >= give_up) return false;
    if (armed && now - t0 >= std::chrono::duration<double>(at.after_s)) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

}  // namespace torture_detail

// Runs the torture; `gone` waits until no process of a killed session is left (MPI ranks).
// `kill_session` kills a session (default: SIGKILL to its process group; mpirun's ranks are in
// groups of their own and must be killed by the caller's function too, or they run on after
// mpirun is gone).
inline TortureOutcome kill_torture(
    const Launch& launch, const std::string& out, const NextKill& next_kill,
    const std::function<void()>& gone = [] {},
    const std::function<void(pid_t)>& kill_session = {}) {
  using namespace torture_detail;
  const std::string part = analysis::part_path(out);
  TortureOutcome r;
  std::string snapshot;  // the metadata of the .part when first seen
  std::vector<Extent> raw;
  std::optional<Extent> flags;  // where /checkpoint/block_done's bytes are
  std::string cached;           // the root group's cached addresses in the superblock
  bool resume = false, finished = false;
  for (KillAt at = next_kill(r); at.after_s >= 0; at = next_kill(r)) {
    const double d = at.after_s;
    const pid_t pid = launch(resume);
    int st = 0;
    if (wait_for(pid, at, &st, part, flags)) {  // ended before the kill
      r.last_status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      EXPECT_EQ(r.last_status, 0) << "a session ended on its own, but not cleanly";
      return r;
    }
    if (kill_session)
      kill_session(pid);
    else
      ::kill(-pid, SIGKILL);
    ::waitpid(pid, &st, 0);
    gone();
    ++r.kills;
    r.all_done = false;
    // Killed before it created anything: nothing to resume (--resume would refuse), start again.
    resume = fs::exists(part) || fs::exists(analysis::creating_path(out));
    if (fs::exists(analysis::creating_path(out))) ++r.while_creating;
    if (fs::exists(out)) {
      const analysis::ResultsReader done(out);
      EXPECT_TRUE(done.info().complete) << "an incomplete file under the output name";
      if (!fs::exists(part)) {  // killed after the finish: nothing left to do
        ++r.while_finishing;
        finished = true;
        break;
      }
    }
    if (!resume) ++r.before_any_file;
    if (!fs::exists(part)) continue;
    try {  // the .part must always open and say which blocks are done
      const h5::File f = h5::File::open(part);
      const auto cp = analysis::Checkpoint::open(f);
      const auto marks = cp.read_done();
      const int done = static_cast<int>(std::count(marks.begin(), marks.end(), std::uint8_t{1}));
      if (r.blocks_done_min < 0) r.blocks_done_min = done;
      r.blocks_done_min = std::min(r.blocks_done_min, done);
      r.blocks_done_max = std::max(r.blocks_done_max, done);
      r.blocks = static_cast<int>(marks.size());
      r.blocks_done_last = done;
      r.all_done = done == r.blocks;
      if (r.all_done || fs::exists(analysis::finishing_path(out)))
        ++r.while_finishing;
      else
        ++r.while_running;
      if (snapshot.empty()) {
        raw = written_extents(f);
        flags = raw.front();  // written_extents lists block_done first
        snapshot = metadata_of(part, raw, &cached);
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << "kill " << r.kills << " (after " << d << " s) left '" << part
                    << "' unreadable: " << e.what();
      return r;
    }
    bool bad = false;
    EXPECT_TRUE(metadata_of(part, raw, &cached, &bad) == snapshot && !bad)
        << "kill " << r.kills << " (after " << d << " s): the HDF5 metadata of the .part changed";
  }
  if (finished) {
    r.last_status = 0;
    return r;
  }
  const pid_t pid = launch(resume);
  int st = 0;
  ::waitpid(pid, &st, 0);
  r.last_status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  return r;
}

}  // namespace drivepop::test

// kill -9 during store, repeated: the store hammer (a forked child) writes generation
// after generation into one file, reporting through a shared page which step of store() it is in,
// and is killed with SIGKILL at a pseudo-random instant. After each kill the store must load as
// exactly the generation the hammer's last reported step implies (the one before the store under
// way until the rename of FILE.tmp over FILE, the new one from then on), with that generation's
// values (never a mix), no fallback and no fault; FILE.prev holds the generation before it, or
// the same one only when killed between the two renames. The test counts the kills per step and
// asserts that kills landed inside the write (FILE.tmp partly written, being fsynced, FILE.prev
// being copied and renamed), not only between stores.
//
// Half the kills come after a uniformly random delay from "ready" (the share of each step follows
// its duration: mostly the fsyncs); the other half wait until the marker shows a randomly chosen
// step reached (or passed) in the round's first store, then kill after a random 0..20 us, so
// short steps (a partly written FILE.tmp, the renames) are hit too.
// The generations start just below 2^64 - 1, so the stores cross the wrap to 1.
//
// This covers process death at any instant; a power cut also relies on the fsyncs, which a kill
// cannot test. Rounds: INCLINO_STORE_KILLS (default 1000).
// Sources: kill(2), fork(2), mmap(2) (MAP_SHARED | MAP_ANONYMOUS) man pages; RFC 1982 for the wrap.
#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "device/store/param_store.hpp"
#include "tests/device/store/hammer_config.hpp"
#include "tests/device/store/hammer_loop.hpp"
#include "tests/device/store/store_test_util.hpp"

namespace inclino::device {
namespace {

constexpr std::uint64_t kMax = ~std::uint64_t{0};

// The generation k stores after `g`: +1 each, 2^64-1 followed by 1 (the documented rule,
// written out here independently of the store's code).
std::uint64_t advance(std::uint64_t g, std::uint64_t k) {
  for (; k > 0; --k) g = g == kMax ? 1 : g + 1;
  return g;
}
std::uint64_t before(std::uint64_t g) {
  return g == 1 ? kMax : g - 1;
}

// A forked child running the store hammer's loop (tests/device/store/hammer_loop.hpp; a fork without
// an exec: process creation dominated the round time), its "ready" line on a pipe.
class Hammer {
 public:
  Hammer(const std::string& store_file, std::atomic<std::uint64_t>* marker) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    std::fflush(nullptr);  // nothing buffered is written twice
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::close(fds[0]);
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the test
      _exit(testing::run_store_hammer(store_file, marker, fds[1]));
    }
    ::close(fds[1]);
    fd_ = fds[0];
  }
  ~Hammer() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) ::close(fd_);
  }

  // The next line of output (blocking); "" at end of file.
  std::string line() {
    for (;;) {
      if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
        std::string l = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return l;
      }
      char chunk[4096];
      const ssize_t n = ::read(fd_, chunk, sizeof chunk);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return "";
      buf_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  // It has exited by itself (an error in the hammer).
  bool exited() {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return false;
    pid_ = -1;
    return true;
  }

  // SIGKILLs it and reaps it; the wait status.
  int kill_and_reap() {
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string buf_;
};

// The hammer's phase marker: a shared anonymous page, inherited by the fork.
class MarkerPage {
 public:
  MarkerPage() {
    void* p = ::mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::runtime_error("mmap failed");
    word_ = static_cast<std::atomic<std::uint64_t>*>(p);
  }
  ~MarkerPage() { ::munmap(word_, 4096); }
  std::atomic<std::uint64_t>* word() const { return word_; }
  std::uint64_t load() const { return word_->load(); }
  void reset() { word_->store(kMax); }

 private:
  std::atomic<std::uint64_t>* word_ = nullptr;
};

std::uint64_t number_after(const std::string& line, const std::string& prefix) {
  if (line.rfind(prefix, 0) != 0) throw std::runtime_error("unexpected hammer line: " + line);
  return std::stoull(line.substr(prefix.size()));
}

int rounds_from_env() {
  const char* v = std::getenv("INCLINO_STORE_KILLS");
  return v != nullptr && std::atoi(v) > 0 ? std::atoi(v) : 1000;
}

TEST(StoreKill, KilledAtRandomInstantsInsideTheWriteLeavesExactlyTheImpliedGeneration) {
  const auto dir = testing::fresh_dir();
  const std::string file = (dir / "params.store").string();
  const std::string prev = file + ".prev";
  const std::uint64_t first = kMax - 5;  // the stores cross the wrap within ~50 rounds
  testing::write_bytes(file, encode_store_file(testing::hammer_config(first), first));

  const int rounds = rounds_from_env();
  std::mt19937 rng(20240601);  // fixed: a failure is reproducible
  std::uniform_int_distribution<int> delay_us(0, 20000);
  std::uniform_int_distribution<int> offset_us(0, 20);
  std::uniform_int_distribution<int> target_phase(0, static_cast<int>(kStorePhaseCount) - 1);
  MarkerPage marker;
  // Kills per step; index kStorePhaseCount: before the first store of a round began.
  std::array<int, kStorePhaseCount + 1> kills{};
  std::uint64_t expect_start = first;
  std::optional<std::uint64_t> last_prev;  // FILE.prev's generation, nullopt while missing
  std::uint64_t stores_started = 0;
  bool wrapped = false;
  double startup_s = 0, to_kill_s = 0, check_s = 0;  // where the time goes, for the printout
  const auto t0 = std::chrono::steady_clock::now();

  for (int round = 0; round < rounds; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    marker.reset();
    const auto t_spawn = std::chrono::steady_clock::now();
    Hammer hammer(file, marker.word());
    const std::uint64_t start = number_after(hammer.line(), "ready ");
    const auto t_ready = std::chrono::steady_clock::now();
    startup_s += std::chrono::duration<double>(t_ready - t_spawn).count();
    ASSERT_EQ(start, expect_start);  // the hammer loaded what the last check found
    // The instant of the kill is the thing under test.
    if (round % 2 == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    } else {
      const auto target = static_cast<std::uint64_t>(target_phase(rng));
      for (std::uint64_t spins = 1;; ++spins) {
        const std::uint64_t m = marker.load();
        if (((m >> 8) == 1 && (m & 0xff) >= target) || (m >> 8) > 1) break;  // reached or passed
        if (spins % 4096 == 0 && hammer.exited()) FAIL() << "the hammer stopped by itself";
      }
      const auto until =
          std::chrono::steady_clock::now() + std::chrono::microseconds(offset_us(rng));
      while (std::chrono::steady_clock::now() < until) {
      }
    }
    const int status = hammer.kill_and_reap();
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the hammer stopped by itself, status " << status;

    const auto t_killed = std::chrono::steady_clock::now();
    to_kill_s += std::chrono::duration<double>(t_killed - t_ready).count();
    const std::uint64_t m = marker.load();
    ASSERT_NE(m, kMax) << "no marker written";
    const std::uint64_t k = m >> 8;
    const auto phase = static_cast<StorePhase>(m & 0xff);
    ASSERT_LT(m & 0xff, kStorePhaseCount);
    SCOPED_TRACE("killed in store " + std::to_string(k) + " at " + to_string(phase));
    stores_started += k;
    ++kills[k == 0 ? kStorePhaseCount : static_cast<std::size_t>(phase)];

    // The generations the files may hold, from the step alone.
    const std::uint64_t writing = advance(start, k);  // the store under way (k >= 1)
    std::set<std::uint64_t> expected;
    if (k == 0 || phase > StorePhase::kRename) {
      expected = {writing};
    } else if (phase == StorePhase::kRename) {
      expected = {before(writing), writing};  // rename(2) may or may not have happened
    } else {
      expected = {before(writing)};
    }
    const auto r = ParamStore(file).load();
    ASSERT_FALSE(r.store_fault) << r.summary();
    ASSERT_EQ(r.fallback, StoreFallback::kNone) << r.summary();
    ASSERT_EQ(r.used_path, file) << r.summary();
    ASSERT_TRUE(expected.count(r.generation)) << r.summary();
    ASSERT_EQ(r.config, testing::hammer_config(r.generation)) << "a mix in " << r.used_path;
    // FILE.prev: store j copies FILE (generation advance(start, j - 1)) over it; before the
    // first store of the round it is what the last round left (missing before any store).
    std::set<std::optional<std::uint64_t>> expected_prev;
    if (k == 0) {
      expected_prev = {last_prev};
    } else {
      const std::optional<std::uint64_t> old_prev =
          k == 1 ? last_prev : std::optional(advance(start, k - 2));
      const std::uint64_t copied = before(writing);
      if (phase < StorePhase::kPrevRename) {
        expected_prev = {old_prev};
      } else if (phase == StorePhase::kPrevRename) {
        expected_prev = {old_prev, copied};
      } else {
        expected_prev = {copied};
      }
    }
    const auto p = check_store_file(prev);
    ASSERT_TRUE(p.valid() || p.status == FileStatus::kMissing) << p.error;
    ASSERT_TRUE(expected_prev.count(p.generation)) << "FILE.prev " << to_string(p.status);
    if (p.valid()) {
      ASSERT_EQ(p.config, testing::hammer_config(*p.generation)) << "a mix in " << prev;
    }
    wrapped = wrapped || r.generation < start;
    expect_start = r.generation;
    last_prev = p.generation;
    check_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_killed).count();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("kill -9 distribution over %d kills (%llu stores started, %.1f s):\n", rounds,
              static_cast<unsigned long long>(stores_started), seconds);
  std::printf("  time: hammer start to ready %.1f s, ready to kill %.1f s, checks %.1f s\n",
              startup_s, to_kill_s, check_s);
  std::printf("  %-12s %5d\n", "before_first", kills[kStorePhaseCount]);
  for (std::size_t i = 0; i < kStorePhaseCount; ++i) {
    std::printf("  %-12s %5d\n", to_string(static_cast<StorePhase>(i)), kills[i]);
    RecordProperty(std::string("kills_") + to_string(static_cast<StorePhase>(i)), kills[i]);
  }
  const auto at = [&](StorePhase p) { return kills[static_cast<std::size_t>(p)]; };
  const int inside = at(StorePhase::kTmpPartial) + at(StorePhase::kTmpFsync) +
                     at(StorePhase::kPrevCopy) + at(StorePhase::kPrevRename);
  std::printf("  inside the write (tmp_partial..prev_rename): %d of %d\n", inside, rounds);
  RecordProperty("kills_inside_write", inside);
  EXPECT_TRUE(wrapped) << "the generations did not cross 2^64-1";
  // Kills inside each step of the write: FILE.tmp partly written, all written and being
  // fsynced, FILE.tmp durable and FILE.prev being copied or renamed.
  EXPECT_GT(at(StorePhase::kTmpPartial), 0);
  EXPECT_GT(at(StorePhase::kTmpFsync), 0);
  EXPECT_GT(at(StorePhase::kPrevCopy) + at(StorePhase::kPrevRename), 0);
  EXPECT_GT(at(StorePhase::kRename) + at(StorePhase::kDirFsync), 0);
  EXPECT_GE(inside * 4, rounds);  // at least a quarter of the kills inside the write
}

}  // namespace
}  // namespace inclino::device

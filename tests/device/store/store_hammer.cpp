// The store hammer as a program, for trying the store by hand (the kill test forks the same loop,
// tests/device/store/hammer_loop.hpp, without an exec): stores generation after generation of
// hammer_config(g) into the store file argv[1] until it is killed. Prints "ready G" once loaded.
// With argv[2] = the number of an inherited file descriptor (e.g. a memfd of at least 8 bytes) it
// keeps the phase marker in its first 8 bytes. Exits 2..5 on error.
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>

#include "tests/device/store/hammer_loop.hpp"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: store_hammer STORE_FILE [MARKER_FD]\n");
    return 2;
  }
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the parent
  std::atomic<std::uint64_t>* marker = nullptr;
  if (argc == 3) {
    void* page = ::mmap(nullptr, sizeof(std::uint64_t), PROT_READ | PROT_WRITE, MAP_SHARED,
                        std::atoi(argv[2]), 0);
    if (page == MAP_FAILED) {
      std::perror("store_hammer: mmap");
      return 2;
    }
    marker = static_cast<std::atomic<std::uint64_t>*>(page);
  }
  return inclino::device::testing::run_store_hammer(argv[1], marker, STDOUT_FILENO);
}

// Fault injection into the store's I/O, for scripts/store-faults.sh: loaded with libfiu's POSIX
// wrappers (LD_PRELOAD=libbinpick_fault_shim.so:/usr/lib/fiu/fiu_posix_preload.so, the shim
// first, so that its constructor runs once the wrappers have found what they wrap), it makes
// write, pwrite, writev, fsync, fdatasync and open fail with EIO, and connect with ECONNREFUSED,
// at random with probability $BINPICK_FAULT_PROBABILITY, but only when SQLite or libpq made the
// call (a frame of the call's stack lies in libsqlite3 or libpq), so that the faults hit the
// store and not the terminal. send and recv it wraps itself: a failing one drops the
// connection as a network or a server would (the socket is shut down, the call fails with
// ECONNRESET); an error alone on a socket that stays up leaves libpq waiting for the server's
// answer to a query it never sent. The draws come from SplitMix64($BINPICK_FAULT_SEED + k) for the
// k-th such call: a seed gives the same faults for the same sequence of calls (one writer
// thread; the order of calls from several threads may vary). With $BINPICK_FAULT_AT=k instead,
// exactly the k-th such call fails (0-based), and none with probability 0 counts them. Each fault
// appends "fault CALL" to $BINPICK_FAULT_LOG as it is made, and a process that ends appends
// "injected N of M" (faults of the store's calls drawn for).
#include <dlfcn.h>
#include <execinfo.h>
#include <fcntl.h>
#include <fiu-control.h>
#include <fiu.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

std::atomic<uint64_t> g_calls{0}, g_injected{0};
uint64_t g_seed = 0;
double g_probability = 0;
int64_t g_at = -1;  // $BINPICK_FAULT_AT: fail that call (0-based) and no other
std::atomic<bool> g_active{false};
thread_local bool t_inside = false;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Whether SQLite or libpq is on the calling thread's stack.
bool StoreOnStack() {
  void* frames[48];
  const int n = backtrace(frames, 48);
  for (int i = 0; i < n; ++i) {
    Dl_info info;
    if (dladdr(frames[i], &info) == 0 || info.dli_fname == nullptr) continue;
    if (std::strstr(info.dli_fname, "libsqlite3") != nullptr ||
        std::strstr(info.dli_fname, "libpq") != nullptr)
      return true;
  }
  return false;
}

// Appends "fault NAME" to the log for a call that was made to fail.
void Note(const char* name) {
  // a line at once, through the kernel's own calls (past the wrappers), so that a process that
  // never ends still tells what failed
  if (const char* log = std::getenv("BINPICK_FAULT_LOG")) {
    const int fd = static_cast<int>(syscall(SYS_open, log, O_WRONLY | O_APPEND | O_CREAT, 0644));
    if (fd >= 0) {
      char line[96];
      const int n = std::snprintf(line, sizeof line, "fault %s\n", name);
      if (n > 0) (void)syscall(SYS_write, fd, line, static_cast<size_t>(n));
      (void)syscall(SYS_close, fd);
    }
  }
}

bool Draw(const char* name) {
  if (!g_active || t_inside) return false;
  t_inside = true;  // backtrace and dladdr may open and read files themselves
  const bool store = StoreOnStack();
  t_inside = false;
  if (!store) return false;
  const uint64_t k = g_calls.fetch_add(1);
  if (g_at >= 0) {
    if (static_cast<int64_t>(k) != g_at) return false;
  } else {
    const double u = static_cast<double>(SplitMix64(g_seed + k) >> 11) * 0x1.0p-53;
    if (u >= g_probability) return false;
  }
  ++g_injected;
  Note(name);
  return true;
}

int Decide(const char* name, int*, void**, unsigned int*) { return Draw(name) ? 1 : 0; }

__attribute__((constructor)) void Start() {
  const char* seed = std::getenv("BINPICK_FAULT_SEED");
  const char* probability = std::getenv("BINPICK_FAULT_PROBABILITY");
  const char* at = std::getenv("BINPICK_FAULT_AT");
  if (at != nullptr) {
    g_at = std::strtoll(at, nullptr, 10);
  } else if (seed != nullptr && probability != nullptr) {
    g_seed = std::strtoull(seed, nullptr, 10);
    g_probability = std::strtod(probability, nullptr);
  } else {
    return;
  }
  fiu_init(0);
  for (const char* name : {"posix/io/rw/write", "posix/io/rw/pwrite", "posix/io/rw/writev",
                           "posix/io/sync/fsync", "posix/io/sync/fdatasync", "posix/io/oc/open"}) {
    fiu_enable_external(name, 1, reinterpret_cast<void*>(static_cast<intptr_t>(EIO)), 0, Decide);
  }
  fiu_enable_external("posix/io/net/connect", 1,
                      reinterpret_cast<void*>(static_cast<intptr_t>(ECONNREFUSED)), 0, Decide);
  g_active = true;
}

__attribute__((destructor)) void Stop() {
  g_active = false;
  if (const char* log = std::getenv("BINPICK_FAULT_LOG")) {
    if (FILE* f = std::fopen(log, "a")) {
      std::fprintf(f, "injected %llu of %llu\n", static_cast<unsigned long long>(g_injected.load()),
                   static_cast<unsigned long long>(g_calls.load()));
      std::fclose(f);
    }
  }
}

}  // namespace

// The socket calls, ahead of libfiu's wrappers: a drawn fault drops the connection.
extern "C" ssize_t send(int fd, const void* buf, size_t n, int flags) {
  static const auto next =
      reinterpret_cast<ssize_t (*)(int, const void*, size_t, int)>(dlsym(RTLD_NEXT, "send"));
  if (Draw("send")) {
    ::shutdown(fd, SHUT_RDWR);
    errno = ECONNRESET;
    return -1;
  }
  return next(fd, buf, n, flags);
}

extern "C" ssize_t recv(int fd, void* buf, size_t n, int flags) {
  static const auto next =
      reinterpret_cast<ssize_t (*)(int, void*, size_t, int)>(dlsym(RTLD_NEXT, "recv"));
  if (Draw("recv")) {
    ::shutdown(fd, SHUT_RDWR);
    errno = ECONNRESET;
    return -1;
  }
  return next(fd, buf, n, flags);
}

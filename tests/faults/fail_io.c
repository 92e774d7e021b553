// An LD_PRELOAD shim that fails the k-th I/O call of one kind, the way SQLite's test VFS
// fails the n-th I/O call: tests/faults/durability.py runs each command once to count its
// calls, then once per k with the k-th call failing (or the process killed there), and
// checks what the command left.
//
// Only calls on files under ENCLOSE_FAULT_UNDER count (the command's output folder):
// reading inputs, the terminal and the render processes' sockets never do.
//
//   ENCLOSE_FAULT_UNDER   folder prefix (required; without it the shim does nothing)
//   ENCLOSE_FAULT_CALL    write | fsync | rename | close   (the kind to fail)
//   ENCLOSE_FAULT_AT      k, 1-based (0 or unset: fail nothing, only count)
//   ENCLOSE_FAULT_ACTION  error (the call returns -1 with errno EIO; a write ENOSPC) or
//                         kill (SIGKILL at that call, a crash point)
//   ENCLOSE_FAULT_COUNTS  file to which, at exit, "write N fsync N rename N close N" is
//                         appended
//   ENCLOSE_FAULT_NO_TMPFILE 1: O_TMPFILE opens under the folder fail (EOPNOTSUPP), as
//                         on a file system without unnamed files
//   ENCLOSE_FAULT_CHILDREN 1: the processes the command starts count and fail too (each
//                         its own k-th call); by default only the command's own process
//
// The kinds: write (write, writev, pwrite, fwrite: ofstream and FILE* both), fsync (fsync,
// fdatasync), rename (rename, renameat, linkat: how a file gets its name), close (close,
// fclose).
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

enum { kWrite, kFsync, kRename, kClose, kKinds };
static const char* const kNames[kKinds] = {"write", "fsync", "rename", "close"};

static atomic_long counts[kKinds];
static const char* under;
static size_t under_len;
static int fail_kind = -1;
static long fail_at;
static int kill_there;
static const char* counts_file;
static pid_t owner;  ///< the process whose calls count (0: every process)

__attribute__((constructor)) static void init(void) {
  under = getenv("ENCLOSE_FAULT_UNDER");
  if (!under || !*under) {
    under = NULL;
    return;
  }
  under_len = strlen(under);
  // The command's own process only: the processes it starts (a sweep's forked workers,
  // or programs it runs) neither count nor fail, unless ENCLOSE_FAULT_CHILDREN=1 asks for
  // a fault in each of them too.
  const char* children = getenv("ENCLOSE_FAULT_CHILDREN");
  owner = getpid();
  if (!children || strcmp(children, "1") != 0) {
    unsetenv("ENCLOSE_FAULT_UNDER");  // programs it executes load the shim idle
  } else {
    owner = 0;  // every process
  }
  const char* call = getenv("ENCLOSE_FAULT_CALL");
  for (int k = 0; call && k < kKinds; ++k)
    if (strcmp(call, kNames[k]) == 0) fail_kind = k;
  const char* at = getenv("ENCLOSE_FAULT_AT");
  fail_at = at ? atol(at) : 0;
  const char* action = getenv("ENCLOSE_FAULT_ACTION");
  kill_there = action && strcmp(action, "kill") == 0;
  counts_file = getenv("ENCLOSE_FAULT_COUNTS");
}

__attribute__((destructor)) static void report(void) {
  if (!under || !counts_file || (owner != 0 && getpid() != owner)) return;
  FILE* f = fopen(counts_file, "a");
  if (!f) return;
  fprintf(f, "write %ld fsync %ld rename %ld close %ld\n", atomic_load(&counts[kWrite]), atomic_load(&counts[kFsync]),
          atomic_load(&counts[kRename]), atomic_load(&counts[kClose]));
  fclose(f);
}

static int path_counts(const char* path) {
  return under && path && (owner == 0 || getpid() == owner) && strncmp(path, under, under_len) == 0;
}

static int fd_counts(int fd) {
  if (!under || fd < 0) return 0;
  char link[64], target[4096];
  snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = readlink(link, target, sizeof target - 1);
  if (n <= 0) return 0;
  target[n] = 0;  // an O_TMPFILE reads "DIR/#123 (deleted)": under DIR all the same
  return path_counts(target);
}

/// Counts the call; nonzero when this one is to fail (after a kill, nothing returns).
static int should_fail(int kind) {
  const long n = atomic_fetch_add(&counts[kind], 1) + 1;
  if (kind != fail_kind || n != fail_at) return 0;
  if (kill_there) raise(SIGKILL);
  return 1;
}

#define REAL(name, ret, args)  \
  static ret(*real) args = NULL; \
  if (!real) real = (ret(*) args)dlsym(RTLD_NEXT, name)

ssize_t write(int fd, const void* buf, size_t n) {
  REAL("write", ssize_t, (int, const void*, size_t));
  if (fd_counts(fd) && should_fail(kWrite)) return errno = ENOSPC, -1;
  return real(fd, buf, n);
}

ssize_t writev(int fd, const struct iovec* iov, int count) {
  REAL("writev", ssize_t, (int, const struct iovec*, int));
  if (fd_counts(fd) && should_fail(kWrite)) return errno = ENOSPC, -1;
  return real(fd, iov, count);
}

ssize_t pwrite64(int fd, const void* buf, size_t n, off_t at) {
  REAL("pwrite64", ssize_t, (int, const void*, size_t, off_t));
  if (fd_counts(fd) && should_fail(kWrite)) return errno = ENOSPC, -1;
  return real(fd, buf, n, at);
}

size_t fwrite(const void* p, size_t size, size_t n, FILE* f) {
  REAL("fwrite", size_t, (const void*, size_t, size_t, FILE*));
  if (fd_counts(fileno(f)) && should_fail(kWrite)) {
    errno = ENOSPC;
    return 0;
  }
  return real(p, size, n, f);
}

int fsync(int fd) {
  REAL("fsync", int, (int));
  if (fd_counts(fd) && should_fail(kFsync)) return errno = EIO, -1;
  return real(fd);
}

int fdatasync(int fd) {
  REAL("fdatasync", int, (int));
  if (fd_counts(fd) && should_fail(kFsync)) return errno = EIO, -1;
  return real(fd);
}

int rename(const char* from, const char* to) {
  REAL("rename", int, (const char*, const char*));
  if ((path_counts(from) || path_counts(to)) && should_fail(kRename)) return errno = EIO, -1;
  return real(from, to);
}

int renameat(int from_dir, const char* from, int to_dir, const char* to) {
  REAL("renameat", int, (int, const char*, int, const char*));
  if ((path_counts(from) || path_counts(to)) && should_fail(kRename)) return errno = EIO, -1;
  return real(from_dir, from, to_dir, to);
}

int linkat(int from_dir, const char* from, int to_dir, const char* to, int flags) {
  REAL("linkat", int, (int, const char*, int, const char*, int));
  if (path_counts(to) && should_fail(kRename)) return errno = EIO, -1;
  return real(from_dir, from, to_dir, to, flags);
}

// ENCLOSE_FAULT_NO_TMPFILE=1: open(..., O_TMPFILE) under the folder fails with
// EOPNOTSUPP, as on a file system without unnamed files, so the named-temporary paths run.
static int refuse_tmpfile(const char* path, int flags) {
  static int refuse = -1;
  if (refuse < 0) {
    const char* v = getenv("ENCLOSE_FAULT_NO_TMPFILE");
    refuse = v && strcmp(v, "1") == 0;
  }
  return refuse && (flags & O_TMPFILE) == O_TMPFILE && path_counts(path);
}

/// open and open64 alike: `which` 0 or 1 names the real function to call.
static int open_as(int which, const char* path, int flags, mode_t mode) {
  static int (*real[2])(const char*, int, ...);
  if (!real[which]) real[which] = (int (*)(const char*, int, ...))dlsym(RTLD_NEXT, which ? "open64" : "open");
  if (refuse_tmpfile(path, flags)) return errno = EOPNOTSUPP, -1;
  return real[which](path, flags, mode);
}

// The mode argument is there only with O_CREAT or O_TMPFILE.
#define OPEN_WRAPPER(name, which)                  \
  int name(const char* path, int flags, ...) {     \
    mode_t mode = 0;                               \
    if (flags & (O_CREAT | O_TMPFILE)) {           \
      va_list args;                                \
      va_start(args, flags);                       \
      mode = va_arg(args, mode_t);                 \
      va_end(args);                                \
    }                                              \
    return open_as(which, path, flags, mode);      \
  }
OPEN_WRAPPER(open, 0)
OPEN_WRAPPER(open64, 1)

int close(int fd) {
  REAL("close", int, (int));
  if (fd_counts(fd) && should_fail(kClose)) {
    real(fd);  // the descriptor is gone whatever close says (POSIX leaves it unspecified; Linux frees it)
    return errno = EIO, -1;
  }
  return real(fd);
}

int fclose(FILE* f) {
  REAL("fclose", int, (FILE*));
  if (f && fd_counts(fileno(f)) && should_fail(kClose)) {
    real(f);
    return errno = EIO, -1;
  }
  return real(f);
}

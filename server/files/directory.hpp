// A directory the server keeps files in (sessions, the configuration's backups), opened once and
// then used only relative to itself: every file in it is opened with openat(2) and O_NOFOLLOW, so
// a symbolic link planted inside (a.csv -> /etc/passwd) is never followed, created files are
// created exclusively (O_CREAT | O_EXCL: never through an existing name), renames and removals are
// renameat/unlinkat on the same directory. Reading a file is bounded and never blocks: it must be a
// regular file (a FIFO or device is refused before any read) of at most a given size.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace otolith::server::files {

class Directory {
 public:
  Directory() = default;
  /// Opens `path` (O_DIRECTORY | O_NOFOLLOW: a symbolic link as its last component is refused).
  /// "" on success, else why not ("no such directory", "is a symbolic link", "is not a directory",
  /// "cannot be opened: ...").
  std::string open(const std::string& path);
  ~Directory();
  Directory(Directory&& other) noexcept;
  Directory& operator=(Directory&& other) noexcept;
  Directory(const Directory&) = delete;
  Directory& operator=(const Directory&) = delete;

  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  const std::string& path() const { return path_; }
  std::string path_of(const std::string& name) const { return path_ + "/" + name; }

  /// "" when the directory is the service's own: owned by the effective user and writable by
  /// nobody else (no group or other write bit), else the reason, naming the owner or the mode.
  std::string private_problem() const;

  struct Entry {
    std::string name;
    bool regular = false;  ///< a regular file (lstat: a symbolic link is not)
    bool symlink = false;
    std::uint64_t size = 0;
  };
  /// The entries (without . and ..), as lstat sees them. Never follows a link.
  std::vector<Entry> list() const;
  /// lstat of `name`: true for a regular file (its size in *size); false for anything else.
  bool regular_file(const std::string& name, std::uint64_t* size = nullptr) const;
  bool exists(const std::string& name) const;  ///< any entry, a dangling link included

  /// openat(fd, name, flags | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY, mode): -1 and errno on failure
  /// (ELOOP for a symbolic link).
  int open_file(const std::string& name, int flags, mode_t mode = 0) const;
  /// A new file, created exclusively (an existing name, a link included, fails with EEXIST).
  int create_file(const std::string& name, mode_t mode) const;
  /// Opens a regular file for reading without blocking: -1 with errno (ELOOP: a link, ENXIO or
  /// EINVAL: not a regular file).
  int open_regular(const std::string& name, int flags = 0) const;
  int remove(const std::string& name) const;                         ///< unlinkat: 0 or -1 with errno
  int rename(const std::string& from, const std::string& to) const;  ///< renameat within it
  void sync() const;  ///< fsync of the directory (its entries are durable)

  /// Reads `name` (a regular file, never a link) of at most `max_bytes` into `out`: "" or why not.
  std::string read(const std::string& name, std::uint64_t max_bytes, std::string& out) const;

  /// `text` to `name`: a temporary `name + tmp_suffix` created exclusively (a name left there, a
  /// link planted there, is removed first, never written through), mode `mode` (set explicitly, so
  /// the umask does not change it), fsync, renameat over `name`, fsync of the directory. "" on
  /// success, else strerror of what failed; the temporary is removed on failure.
  std::string write_atomically(const std::string& name, const std::string& text, mode_t mode,
                               const std::string& tmp_suffix) const;

 private:
  int fd_ = -1;
  std::string path_;
};

/// Reads the regular file at `path` of at most `max_bytes` into `out`, opened non-blocking (a FIFO,
/// socket or device is refused before any read; a symbolic link is followed to its target, which
/// must be a regular file). "" or why not: "no such file", "is a directory, not a file", "is not a
/// regular file (a FIFO, socket or device)", "larger than N bytes" (or "N MiB"), "cannot be read: …".
std::string read_regular_file(const std::string& path, std::uint64_t max_bytes, std::string& out);

/// "N MiB" for a whole number of MiB, else "N bytes".
std::string size_text(std::uint64_t bytes);

}  // namespace otolith::server::files

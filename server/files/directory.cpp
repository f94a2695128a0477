#include "server/files/directory.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "server/files/atomic_file.hpp"

namespace otolith::server::files {
namespace {

constexpr int kOpenFlags = O_NOFOLLOW | O_CLOEXEC | O_NOCTTY;

// Reads an open descriptor of a regular file, at most max_bytes. "" or why not.
std::string read_fd(int fd, std::uint64_t max_bytes, std::string& out) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return std::string("cannot be read: ") + std::strerror(errno);
  if (S_ISDIR(st.st_mode)) return "is a directory, not a file";
  if (!S_ISREG(st.st_mode)) return "is not a regular file (a FIFO, socket or device)";
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) return "larger than " + size_text(max_bytes);
  // Regular: reads do not block (O_NONBLOCK does not apply to them); back to blocking anyway.
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  out.clear();
  out.reserve(static_cast<std::size_t>(st.st_size));
  char buffer[64 * 1024];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return std::string("cannot be read: ") + std::strerror(errno);
    if (n == 0) break;
    if (out.size() + static_cast<std::size_t>(n) > max_bytes) return "larger than " + size_text(max_bytes);  // it grew
    out.append(buffer, static_cast<std::size_t>(n));
  }
  return "";
}

std::string open_error(int error) {
  switch (error) {
    case ENOENT:
      return "no such file";
    case ELOOP:
      return "is a symbolic link";
    case EACCES:
      return "cannot be read: permission denied";
    case ENXIO:
      return "is not a regular file (a FIFO, socket or device)";
    default:
      return std::string("cannot be read: ") + std::strerror(error);
  }
}

}  // namespace

std::string size_text(std::uint64_t bytes) {
  if (bytes >= (1u << 20) && bytes % (1u << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

std::string Directory::open(const std::string& path) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  path_ = path;
  while (path_.size() > 1 && path_.back() == '/') path_.pop_back();
  const int fd = ::open(path_.c_str(), O_RDONLY | O_DIRECTORY | kOpenFlags);
  if (fd < 0) {
    const int e = errno;
    struct stat st {};
    const bool exists = ::lstat(path_.c_str(), &st) == 0;
    if (exists && S_ISLNK(st.st_mode)) return "is a symbolic link: give the directory itself";
    if (e == ENOENT) return "no such directory";
    // ENOTDIR: the path itself is a file, or one of its parents is (then it cannot be created).
    if (e == ENOTDIR) return exists ? "is not a directory" : "cannot be created: a parent of it is not a directory";
    return std::string("cannot be opened: ") + std::strerror(e);
  }
  fd_ = fd;
  return "";
}

Directory::~Directory() {
  if (fd_ >= 0) ::close(fd_);
}

Directory::Directory(Directory&& other) noexcept : fd_(other.fd_), path_(std::move(other.path_)) {
  other.fd_ = -1;
}

Directory& Directory::operator=(Directory&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

std::string Directory::private_problem() const {
  struct stat st {};
  if (::fstat(fd_, &st) != 0) return std::string("cannot be examined: ") + std::strerror(errno);
  if (st.st_uid != ::geteuid())
    return "is owned by uid " + std::to_string(st.st_uid) + ", not by the server's user (uid " +
           std::to_string(::geteuid()) + "): another user could plant files or links in it";
  if ((st.st_mode & (S_IWGRP | S_IWOTH)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return std::string("is writable by ") + ((st.st_mode & S_IWOTH) ? "others" : "its group") + " (mode " + mode +
           "): another user could plant files or links in it (chmod go-w)";
  }
  return "";
}

std::vector<Directory::Entry> Directory::list() const {
  std::vector<Entry> out;
  const int copy = ::openat(fd_, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (copy < 0) return out;
  DIR* d = ::fdopendir(copy);
  if (d == nullptr) {
    ::close(copy);
    return out;
  }
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name == "." || name == "..") continue;
    Entry entry;
    entry.name = name;
    struct stat st {};
    if (::fstatat(fd_, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0) {
      entry.regular = S_ISREG(st.st_mode);
      entry.symlink = S_ISLNK(st.st_mode);
      entry.size = entry.regular ? static_cast<std::uint64_t>(st.st_size) : 0;
    }
    out.push_back(std::move(entry));
  }
  ::closedir(d);
  return out;
}

bool Directory::regular_file(const std::string& name, std::uint64_t* size) const {
  struct stat st {};
  if (::fstatat(fd_, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0 || !S_ISREG(st.st_mode)) return false;
  if (size != nullptr) *size = static_cast<std::uint64_t>(st.st_size);
  return true;
}

bool Directory::exists(const std::string& name) const {
  struct stat st {};
  return ::fstatat(fd_, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0;
}

int Directory::open_file(const std::string& name, int flags, mode_t mode) const {
  if (name.empty() || name.find('/') != std::string::npos) {
    errno = EINVAL;
    return -1;
  }
  return ::openat(fd_, name.c_str(), flags | kOpenFlags, mode);
}

int Directory::create_file(const std::string& name, mode_t mode) const {
  return open_file(name, O_WRONLY | O_CREAT | O_EXCL, mode);
}

int Directory::open_regular(const std::string& name, int flags) const {
  const int fd = open_file(name, flags | O_NONBLOCK);
  if (fd < 0) return -1;
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    errno = ENXIO;
    return -1;
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

int Directory::remove(const std::string& name) const {
  return ::unlinkat(fd_, name.c_str(), 0);
}

int Directory::rename(const std::string& from, const std::string& to) const {
  return ::renameat(fd_, from.c_str(), fd_, to.c_str());
}

void Directory::sync() const {
  ::fsync(fd_);
}

std::string Directory::read(const std::string& name, std::uint64_t max_bytes, std::string& out) const {
  const int fd = open_file(name, O_RDONLY | O_NONBLOCK);
  if (fd < 0) return open_error(errno);
  const std::string why = read_fd(fd, max_bytes, out);
  ::close(fd);
  return why;
}

std::string Directory::write_atomically(const std::string& name, const std::string& text, mode_t mode,
                                        const std::string& tmp_suffix) const {
  return write_atomically_at(fd_, name, text, mode, tmp_suffix);
}

std::string read_regular_file(const std::string& path, std::uint64_t max_bytes, std::string& out) {
  if (path.empty()) return "no file name given";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return open_error(errno);
  const std::string why = read_fd(fd, max_bytes, out);
  ::close(fd);
  return why;
}

}  // namespace otolith::server::files

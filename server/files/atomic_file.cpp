#include "server/files/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace otolith::server::files {

bool write_all(int fd, const char* data, std::size_t size, int& error) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

std::string write_atomically_at(int dir_fd, const std::string& name, const std::string& text, mode_t mode,
                                const std::string& tmp_suffix) {
  const std::string tmp = name + tmp_suffix;
  ::unlinkat(dir_fd, tmp.c_str(), 0);  // a crash's temporary, or a link planted there: gone
  const int fd = ::openat(dir_fd, tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY, mode);
  if (fd < 0) return std::strerror(errno);
  int e = 0;
  bool ok = ::fchmod(fd, mode) == 0 || (e = errno, false);
  if (ok && !write_all(fd, text.data(), text.size(), e)) ok = false;
  if (ok && ::fsync(fd) != 0) ok = false, e = errno;
  if (::close(fd) != 0 && ok) ok = false, e = errno;
  if (ok && ::renameat(dir_fd, tmp.c_str(), dir_fd, name.c_str()) != 0) ok = false, e = errno;
  if (!ok) {
    ::unlinkat(dir_fd, tmp.c_str(), 0);
    return std::strerror(e);
  }
  ::fsync(dir_fd);
  return "";
}

std::string write_atomically(const std::string& path, const std::string& text, mode_t mode,
                             const std::string& tmp_suffix) {
  const std::filesystem::path p(path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : ".";
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) return std::strerror(errno);
  const std::string error = write_atomically_at(dir_fd, p.filename().string(), text, mode, tmp_suffix);
  ::close(dir_fd);
  return error;
}

}  // namespace otolith::server::files

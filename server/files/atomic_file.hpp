// Durable file writing shared by the session recorder (sidecars) and the configuration saver:
// a file is either as it was or has its new text, whatever crashes in between.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <string>

namespace otolith::server::files {

/// write(2) until done, retrying EINTR. On failure `error` is errno and false is returned.
bool write_all(int fd, const char* data, std::size_t size, int& error);

/// `text` to `name` in the directory open as `dir_fd`: a temporary `name + tmp_suffix` created
/// exclusively with O_NOFOLLOW (whatever was left under that name — a crash's temporary, a planted
/// symbolic link — is removed first, never written through), mode `mode` (set explicitly so the
/// umask does not change it), fsync, renameat over `name`, fsync of the directory. Returns "" on
/// success, else strerror of what failed; the temporary is removed on failure.
std::string write_atomically_at(int dir_fd, const std::string& name, const std::string& text, mode_t mode,
                                const std::string& tmp_suffix);

/// The same for `path` (its directory opened for the duration).
std::string write_atomically(const std::string& path, const std::string& text, mode_t mode,
                             const std::string& tmp_suffix);

}  // namespace otolith::server::files

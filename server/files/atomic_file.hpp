// Durable file writing shared by the session recorder (sidecars) and the configuration saver:
// a file is either as it was or has its new text, whatever crashes in between.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <string>

namespace otolith::server::files {

/// write(2) until done, retrying EINTR. On failure `error` is errno and false is returned.
bool write_all(int fd, const char* data, std::size_t size, int& error);

/// `text` to `path`: a temporary `path + tmp_suffix` in the same directory (mode `mode`, set
/// explicitly so the umask does not change it), fsync, rename over `path`, fsync of the directory.
/// Returns "" on success, else strerror of what failed; the temporary is removed on failure.
std::string write_atomically(const std::string& path, const std::string& text, mode_t mode,
                             const std::string& tmp_suffix);

}  // namespace otolith::server::files

// Helpers for text that comes from outside (files, arguments) and goes into error lines.
#pragma once

#include <string>
#include <string_view>

namespace otolith {

/// `text` with every control byte, DEL and byte that is not part of valid UTF-8 written as \xNN,
/// so an error line that echoes user input cannot drive the terminal.
std::string printable(std::string_view text);

/// nullptr when `path` is a regular file that can be opened for reading, else why not ("no such
/// file", "is a directory", "is not a regular file", "cannot be read: ..."). Never blocks (a FIFO
/// is opened non-blocking and refused).
const char* unreadable_file_reason(const std::string& path);

}  // namespace otolith

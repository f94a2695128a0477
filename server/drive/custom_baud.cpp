// termios2 with BOTHER: Linux's way to set a rate that has no Bxxx constant (250000 for the
// Motion4Sim board). <asm/termbits.h> redefines struct termios, so it lives alone in this file.
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <sys/ioctl.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace otolith::server::drive {

bool set_custom_baud(int fd, int baud, std::string& error) {
  struct termios2 tio {};
  if (ioctl(fd, TCGETS2, &tio) != 0) {
    error = std::string("TCGETS2: ") + std::strerror(errno);
    return false;
  }
  tio.c_cflag &= ~static_cast<tcflag_t>(CBAUD | (CBAUD << IBSHIFT));
  tio.c_cflag |= BOTHER | (BOTHER << IBSHIFT);
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  if (ioctl(fd, TCSETS2, &tio) != 0) {
    error = std::string("TCSETS2 ") + std::to_string(baud) + " baud: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace otolith::server::drive

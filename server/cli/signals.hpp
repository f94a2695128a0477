// The termination signals of every long-running command, taken by a sigwait() loop of its own.
#pragma once

#include <pthread.h>
#include <csignal>

namespace otolith::server {

/// Blocks SIGINT, SIGTERM and SIGHUP in the calling thread, and so in every thread started after
/// it; returns the set for sigwait()/sigtimedwait().
inline sigset_t block_termination_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

}  // namespace otolith::server
